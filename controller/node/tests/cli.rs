//! The command line of `walking-controller`: `--help`, `--version`, and a value out of its table
//! range refused with the table's text through each door (`--set`, `--config` TOML, `--resend`).

use std::process::Command;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_walking-controller"))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn help_and_version() {
    let (code, out, _) = run(&["--help"]);
    assert_eq!(code, 0);
    for flag in [
        "--config",
        "--set",
        "--url",
        "--prefix",
        "--walk",
        "--no-adaptation",
        "--duration",
        "--timeout",
        "--resend",
        "--no-reset",
        "--push",
        "--shutdown-sim",
        "--print-config",
    ] {
        assert!(out.contains(flag), "{flag} missing from --help:\n{out}");
    }
    let (code, out, _) = run(&["--version"]);
    assert_eq!((code, out.trim()), (0, "walking_controller 0.1.0"));
    let (code, _, err) = run(&["--no-such-flag"]);
    assert_eq!(code, 2);
    assert!(err.contains("--no-such-flag"), "{err}");
}

#[test]
fn out_of_range_values_get_the_table_text_through_every_door() {
    let text = "gait.step_duration must be in [0.4, 10] s (got 0.1)";
    let (code, _, err) = run(&["--set", "gait.step_duration=0.1", "--print-config"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(text), "{err}");
    let dir = std::env::temp_dir().join(format!("wc-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(&file, "[gait]\nstep_duration = 0.1\n").unwrap();
    let (code, _, err) = run(&["--config", file.to_str().unwrap(), "--print-config"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains(text), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
    let (code, _, err) = run(&["--resend", "5", "--print-config"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("lcm.resend_interval must be in [0.001, 1] s (got 5)"),
        "{err}"
    );
    let (code, out, err) = run(&["--set", "gait.step_duration=0.9", "--print-config"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("step_duration = 0.9"), "{out}");
}
