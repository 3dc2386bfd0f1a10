//! The command line of `icub-dynamics`: `--help`, `--version`, and the simulator's table doors
//! (`--set`, `--mode`) refusing with the table's text.

use std::process::Command;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_icub-dynamics"))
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
fn help_version_and_the_table_text() {
    let (code, out, _) = run(&["--help"]);
    assert_eq!(code, 0);
    for flag in [
        "--config",
        "--set",
        "--url",
        "--prefix",
        "--mode",
        "--timeout",
        "--controller-timeout",
        "--republish",
        "--status-interval",
        "--damping",
        "--realtime-factor",
        "--fall-height",
        "--urdf",
        "--posture",
        "--push",
        "--max-ticks",
        "--print-mjcf",
        "--print-config",
    ] {
        assert!(out.contains(flag), "{flag} missing from --help:\n{out}");
    }
    let (code, out, _) = run(&["--version"]);
    assert_eq!((code, out.trim()), (0, "icub_dynamics 0.1.0"));
    let (code, _, err) = run(&["--set", "simulator.friction=20", "--print-config"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("simulator.friction must be in [0.01, 10] (got 20)"),
        "{err}"
    );
    let (code, _, err) = run(&["--mode", "fast", "--print-config"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("simulator.mode must be one of lockstep (1), realtime (2) (got 'fast')"),
        "{err}"
    );
    let (code, out, err) = run(&[
        "--set",
        "simulator.friction=0.8",
        "--set",
        "simulator.mode=realtime",
        "--posture",
        "l_knee=-0.5",
        "--print-config",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("friction = 0.8") && out.contains("mode = \"realtime\""),
        "{out}"
    );
    assert!(out.contains("l_knee = -0.5"), "{out}");
}
