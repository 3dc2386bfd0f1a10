//! Prints the robot description (URDF path, walking joints, frames, sole and contact geometry)
//! as JSON on stdout, for the Python orchestration and other tools.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;
use robot_description::RobotDescription;

/// Prints the iCub's robot description (URDF path, walking joints, frames, sole and contact
/// geometry) as JSON on stdout.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    /// iCub URDF (default: $ICUB_URDF, then the project's .venv).
    #[arg(long, value_name = "PATH")]
    urdf: Option<PathBuf>,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let d = RobotDescription::load(cli.urdf.as_deref()).context("robot description")?;
    let json = serde_json::to_string_pretty(&d.summary()).context("JSON")?;
    println!("{json}");
    Ok(())
}
