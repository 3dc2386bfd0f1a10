//! Writes the FMU's `modelDescription.xml` (generated from `walking_controller_fmu::variables`).
//!
//! `fmu-model-description OUT.xml` (or `-` for stdout), `--fmi3 OUT.xml` for the FMI 3.0
//! description (generationDateAndTime from `SOURCE_DATE_EPOCH`, else now); `--urdf` prints the
//! path of the iCub URDF to ship in `resources/` (robot_description::locate_icub_urdf).

use anyhow::{Context, Result};
use clap::{ArgGroup, Parser};
use walking_controller_fmu::model_description::{
    generation_date_and_time, model_description_xml, model_description_xml_fmi3,
};

/// Writes the FMU's modelDescription.xml (FMI 2.0, or FMI 3.0 with --fmi3), or prints the
/// URDF to ship.
#[derive(Parser)]
#[command(version, about)]
#[command(group(ArgGroup::new("what").required(true).args(["out", "fmi3", "urdf"])))]
struct Cli {
    /// Where to write the FMI 2.0 description (`-`: stdout).
    #[arg(value_name = "OUT.xml")]
    out: Option<String>,
    /// Write the FMI 3.0 description to this file instead.
    #[arg(long, value_name = "OUT.xml")]
    fmi3: Option<String>,
    /// Print the path of the iCub URDF to ship in resources/.
    #[arg(long)]
    urdf: bool,
}

fn write(out: &str, xml: &str) -> Result<()> {
    if out == "-" {
        print!("{xml}");
        Ok(())
    } else {
        std::fs::write(out, xml).with_context(|| format!("cannot write {out}"))
    }
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    if cli.urdf {
        let p = robot_description::locate_icub_urdf(None).context("cannot locate the iCub URDF")?;
        println!("{}", p.display());
        return Ok(());
    }
    let date = generation_date_and_time();
    match (&cli.fmi3, &cli.out) {
        (Some(out), _) => write(out, &model_description_xml_fmi3(&date)),
        (None, Some(out)) => write(out, &model_description_xml(&date)),
        (None, None) => Ok(()),
    }
}
