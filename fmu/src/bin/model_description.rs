//! Writes the FMU's `modelDescription.xml` (generated from `walking_controller_fmu::variables`).
//!
//! Usage: `fmu-model-description OUT.xml` (or `-` for stdout), `--fmi3 OUT.xml` for the FMI 3.0
//! description (generationDateAndTime from `SOURCE_DATE_EPOCH`, else now); `--urdf` prints the path of the
//! iCub URDF to ship in `resources/` (robot_description::locate_icub_urdf).

use std::process::ExitCode;

/// generationDateAndTime: `SOURCE_DATE_EPOCH` or now.
fn date() -> String {
    walking_controller_fmu::model_description::generation_date_and_time()
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.as_slice() {
        [flag] if flag == "--urdf" => match robot_description::locate_icub_urdf(None) {
            Ok(p) => {
                println!("{}", p.display());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("fmu-model-description: cannot locate the iCub URDF: {e}");
                ExitCode::FAILURE
            }
        },
        [flag, out] if flag == "--fmi3" => match std::fs::write(
            out,
            walking_controller_fmu::model_description::model_description_xml_fmi3(&date()),
        ) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("fmu-model-description: cannot write {out}: {e}");
                ExitCode::FAILURE
            }
        },
        [out] if out == "-" => {
            print!(
                "{}",
                walking_controller_fmu::model_description::model_description_xml(&date())
            );
            ExitCode::SUCCESS
        }
        [out] => match std::fs::write(
            out,
            walking_controller_fmu::model_description::model_description_xml(&date()),
        ) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("fmu-model-description: cannot write {out}: {e}");
                ExitCode::FAILURE
            }
        },
        _ => {
            eprintln!("usage: fmu-model-description OUT.xml | - | --fmi3 OUT.xml | --urdf");
            ExitCode::FAILURE
        }
    }
}
