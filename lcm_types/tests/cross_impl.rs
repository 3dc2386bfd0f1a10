//! Checks against lcm-gen itself: fingerprints computed by lcm-gen's Python back end, and
//! known bytes in both directions (lcm-gen Python encodes -> Rust decodes field for field;
//! Rust encodes -> lcm-gen Python decodes, compares field for field and re-encodes identically).
//! Needs `lcm-gen` (Debian liblcm-bin) and Python 3 (the workspace .venv if present).
mod common;

use common::samples::for_each_sample;
use common::{all_lcm_files, cross_py, hex, lcm_gen_python, unhex};
use lcm_types::LcmMessage;
use std::collections::BTreeMap;

#[test]
fn fingerprints_equal_lcm_gen() {
    let dir = lcm_gen_python("fp", &all_lcm_files());
    let (ok, out) = cross_py(&dir, &["hashes", dir.to_str().unwrap()], "");
    assert!(ok, "hash listing failed: {out}");
    let py: BTreeMap<String, u64> = out
        .lines()
        .map(|l| {
            let (n, h) = l.split_once(' ').unwrap();
            (n.to_string(), u64::from_str_radix(h, 16).unwrap())
        })
        .collect();
    let mut rust: BTreeMap<String, u64> = BTreeMap::new();
    for (n, h) in lcm_types::MESSAGE_TYPES
        .iter()
        .chain(common::synthetic::MESSAGE_TYPES)
    {
        rust.insert(n.to_string(), *h);
    }
    assert_eq!(rust.len(), 13, "9 walking + 4 synthetic types expected");
    for (n, h) in &rust {
        println!(
            "{n}: rust {h:#018x} lcm-gen {:#018x}",
            py.get(n).copied().unwrap_or(0)
        );
    }
    assert_eq!(rust, py, "fingerprints differ from lcm-gen's");
}

#[test]
fn fingerprint_constants_match_the_type_table() {
    // The table and the trait constant come from the same generator; the test above checks
    // the table against lcm-gen, this one ties the per-type constants to it.
    macro_rules! check {
        ($t:ty, $s:expr) => {{
            let all: Vec<_> = lcm_types::MESSAGE_TYPES
                .iter()
                .chain(common::synthetic::MESSAGE_TYPES)
                .collect();
            let row = all
                .iter()
                .find(|(n, _)| *n == <$t>::TYPE_NAME)
                .expect("type in table");
            assert_eq!(row.1, <$t>::FINGERPRINT);
            let bytes = $s.encode().unwrap();
            assert_eq!(
                lcm_types::wire::peek_fingerprint(&bytes),
                Some(<$t>::FINGERPRINT)
            );
        }};
    }
    for_each_sample!(check);
}

#[test]
fn python_bytes_decode_in_rust_field_for_field() {
    let dir = lcm_gen_python("py2rs", &all_lcm_files());
    let mut names = Vec::new();
    macro_rules! name {
        ($t:ty, $s:expr) => {
            names.push(<$t>::TYPE_NAME);
        };
    }
    for_each_sample!(name);
    let mut args = vec!["encode"];
    args.extend(names.iter().copied());
    let (ok, out) = cross_py(&dir, &args, "");
    assert!(ok, "python encode failed: {out}");
    let py: BTreeMap<&str, Vec<u8>> = out
        .lines()
        .map(|l| {
            let (n, h) = l.split_once(' ').unwrap();
            (n, unhex(h))
        })
        .collect();
    assert_eq!(py.len(), names.len());
    macro_rules! check {
        ($t:ty, $s:expr) => {{
            let expected: $t = $s;
            let bytes = &py[<$t>::TYPE_NAME];
            let decoded =
                <$t>::decode(bytes).unwrap_or_else(|e| panic!("{}: {e}", <$t>::TYPE_NAME));
            assert_eq!(
                decoded,
                expected,
                "{} decoded from lcm-gen Python bytes",
                <$t>::TYPE_NAME
            );
            // Byte-exact: Rust encodes the same sample to the same bytes (incl. -0.0, subnormals).
            assert_eq!(
                hex(&expected.encode().unwrap()),
                hex(bytes),
                "{} encoding",
                <$t>::TYPE_NAME
            );
            assert_eq!(expected.encoded_size(), bytes.len());
        }};
    }
    for_each_sample!(check);
}

#[test]
fn rust_bytes_decode_in_python_field_for_field() {
    let dir = lcm_gen_python("rs2py", &all_lcm_files());
    let mut input = String::new();
    let mut count = 0;
    macro_rules! enc {
        ($t:ty, $s:expr) => {{
            let m: $t = $s;
            input.push_str(&format!(
                "{} {}\n",
                <$t>::TYPE_NAME,
                hex(&m.encode().unwrap())
            ));
            count += 1;
        }};
    }
    for_each_sample!(enc);
    let (ok, out) = cross_py(&dir, &["check"], &input);
    print!("{out}");
    assert!(ok, "lcm-gen Python rejected Rust encodings:\n{out}");
    assert_eq!(out.lines().filter(|l| l.starts_with("OK ")).count(), count);
}

#[test]
fn python_check_detects_a_wrong_value() {
    // The Python side must be able to fail: a changed field is reported.
    let dir = lcm_gen_python("neg", &all_lcm_files());
    let mut m = common::samples::robot_state();
    m.joint_velocities[5] += 1.0;
    let input = format!(
        "{} {}\n",
        lcm_types::walking::RobotState::TYPE_NAME,
        hex(&m.encode().unwrap())
    );
    let (ok, out) = cross_py(&dir, &["check"], &input);
    assert!(!ok && out.contains("FAIL"), "{out}");
}
