//! Shared by the integration tests and the benchmark: deterministic random configurations and
//! the pinocchio reference script runner.
#![allow(dead_code)]

use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

use icub_model::Model;
use nalgebra::{DVector, UnitQuaternion, Vector3};

/// splitmix64: a tiny deterministic generator so the tests need no extra crate.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Random configuration: base position in [-1, 1]³ m, uniformly random orientation, joints
/// uniform within their URDF limits (±π when unlimited).
pub fn random_q(model: &Model, rng: &mut Rng) -> DVector<f64> {
    let mut q = DVector::zeros(model.nq());
    for i in 0..3 {
        q[i] = rng.uniform(-1.0, 1.0);
    }
    let axis = Vector3::new(
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
    );
    let r = UnitQuaternion::from_scaled_axis(axis * 3.0);
    q.fixed_rows_mut::<4>(3).copy_from(&r.coords);
    for (k, lim) in model.joint_limits().iter().enumerate() {
        let lo = if lim.lower.is_finite() {
            lim.lower
        } else {
            -std::f64::consts::PI
        };
        let hi = if lim.upper.is_finite() {
            lim.upper
        } else {
            std::f64::consts::PI
        };
        q[7 + k] = rng.uniform(lo, hi);
    }
    q
}

/// Random velocity: base linear [-1, 1] m/s, base angular [-2, 2] rad/s, joints [-3, 3] rad/s.
pub fn random_v(model: &Model, rng: &mut Rng) -> DVector<f64> {
    let mut v = DVector::zeros(model.nv());
    for i in 0..model.nv() {
        let s = match i {
            0..=2 => 1.0,
            3..=5 => 2.0,
            _ => 3.0,
        };
        v[i] = rng.uniform(-s, s);
    }
    v
}

pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The project's Python (`$PYTHON`, else `<workspace>/.venv/bin/python`).
pub fn python() -> PathBuf {
    std::env::var_os("PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join(".venv/bin/python"))
}

fn json_list(x: impl IntoIterator<Item = f64>) -> String {
    let items: Vec<String> = x.into_iter().map(|v| format!("{v:?}")).collect();
    format!("[{}]", items.join(","))
}

fn json_strings<'a>(x: impl IntoIterator<Item = &'a str>) -> String {
    let items: Vec<String> = x.into_iter().map(|s| format!("\"{s}\"")).collect();
    format!("[{}]", items.join(","))
}

/// Builds the JSON request of scripts/pinocchio_reference.py / pinocchio_timing.py.
pub fn request(
    urdf: &std::path::Path,
    joints: &[String],
    locked: &[(String, f64)],
    frames: &[&str],
    configs: &[(DVector<f64>, DVector<f64>)],
) -> String {
    request_with_frames(urdf, joints, locked, frames, configs, &[])
}

/// JSON of the frames `model` added on other frames (`Model::add_frame`), for the reference script.
pub fn added_frames(model: &Model) -> Vec<String> {
    model
        .frames()
        .iter()
        .filter_map(|f| {
            let parent = &model.frames()[f.parent_frame?.index()];
            let r = f.parent_T_frame.rotation.matrix();
            Some(format!(
                "{{\"name\":\"{}\",\"parent\":\"{}\",\"translation\":{},\"rotation\":{}}}",
                f.name,
                parent.name,
                json_list(f.parent_T_frame.translation.vector.iter().copied()),
                json_list(r.transpose().iter().copied())
            ))
        })
        .collect()
}

/// [`request`] with frames added on the reduced model (JSON objects from [`added_frames`]).
pub fn request_with_frames(
    urdf: &std::path::Path,
    joints: &[String],
    locked: &[(String, f64)],
    frames: &[&str],
    configs: &[(DVector<f64>, DVector<f64>)],
    added: &[String],
) -> String {
    let locked: Vec<String> = locked
        .iter()
        .map(|(n, v)| format!("[\"{n}\",{v:?}]"))
        .collect();
    let cfgs: Vec<String> = configs
        .iter()
        .map(|(q, v)| {
            format!(
                "{{\"q\":{},\"v\":{}}}",
                json_list(q.iter().copied()),
                json_list(v.iter().copied())
            )
        })
        .collect();
    format!(
        "{{\"urdf\":\"{}\",\"joints\":{},\"locked\":[{}],\"frames\":{},\"configs\":[{}],\"added_frames\":[{}]}}",
        urdf.display(),
        json_strings(joints.iter().map(|s| s.as_str())),
        locked.join(","),
        json_strings(frames.iter().copied()),
        cfgs.join(","),
        added.join(",")
    )
}

/// Runs a script of scripts/ with `request` on stdin; returns its stdout.
pub fn run_script(script: &str, request: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scripts")
        .join(script);
    let mut child = Command::new(python())
        .arg(&path)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| {
            panic!(
                "cannot run {} {}: {e} (run `make venv`)",
                python().display(),
                path.display()
            )
        });
    child
        .stdin
        .take()
        .unwrap()
        .write_all(request.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{} failed: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Named numeric arrays of one block of script output.
pub type Block = HashMap<String, Vec<f64>>;

/// Parses "key v1 v2 ..." lines; "config <i>" starts a new block. Returns (header, blocks).
pub fn parse_blocks(text: &str) -> (Block, Vec<Block>) {
    let mut header = HashMap::new();
    let mut blocks: Vec<Block> = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        let Some(key) = it.next() else { continue };
        if key == "config" {
            blocks.push(HashMap::new());
            continue;
        }
        let values: Vec<f64> = it.map(|s| s.parse().unwrap()).collect();
        match blocks.last_mut() {
            Some(b) => b.insert(key.to_string(), values),
            None => header.insert(key.to_string(), values),
        };
    }
    (header, blocks)
}
