//! Prints the robot description (URDF path, walking joints, frames, sole and contact geometry)
//! as JSON on stdout, for the Python orchestration and other tools.
//!
//! Usage: `robot-description [--urdf PATH]` (default: `$ICUB_URDF`, then the project's `.venv`).

use anyhow::{bail, Context, Result};
use robot_description::RobotDescription;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let urdf = match args.as_slice() {
        [] => None,
        [flag, path] if flag == "--urdf" => Some(std::path::PathBuf::from(path)),
        [flag] if flag == "--help" || flag == "-h" => {
            println!("usage: robot-description [--urdf PATH]   (JSON on stdout)");
            return Ok(());
        }
        other => bail!("unexpected arguments {other:?}; usage: robot-description [--urdf PATH]"),
    };
    let d = RobotDescription::load(urdf.as_deref()).context("robot description")?;
    let json = serde_json::to_string_pretty(&d.summary()).context("JSON")?;
    println!("{json}");
    Ok(())
}
