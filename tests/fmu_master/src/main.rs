//! `fmu-master FMU [--stop T] [--step H] [--set NAME=VALUE]... [--output NAME]... [--csv OUT]`
//!
//! Runs an FMI 2.0 Co-Simulation FMU (e.g. target/fmu/WalkingController.fmu) like
//! `fmpy simulate`, checking every call's status; prints or writes the recorded outputs as CSV.

use std::process::ExitCode;

use fmu_master::{simulate, BaseType, Experiment, Fmu, Value};

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let fmu_path = args.next().ok_or("usage: fmu-master FMU [--stop T] [--step H] [--set NAME=VALUE]... [--output NAME]... [--csv OUT]")?;
    // SAFETY: the user names an FMU to run; running it means trusting it (as any importer).
    let fmu = unsafe { Fmu::open(fmu_path.as_ref()) }.map_err(|e| e.to_string())?;
    let mut experiment = Experiment {
        stop_time: 1.0,
        step_size: 0.01,
        start_values: Vec::new(),
        outputs: Vec::new(),
    };
    let mut csv = None;
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--stop" => {
                experiment.stop_time = value()?.parse().map_err(|e| format!("--stop: {e}"))?
            }
            "--step" => {
                experiment.step_size = value()?.parse().map_err(|e| format!("--step: {e}"))?
            }
            "--output" => experiment.outputs.push(value()?),
            "--csv" => csv = Some(value()?),
            "--set" => {
                let v = value()?;
                let (name, text) = v
                    .split_once('=')
                    .ok_or(format!("--set {v}: expected NAME=VALUE"))?;
                let var = fmu.model.variable(name).map_err(|e| e.to_string())?;
                let bad = |e: String| format!("--set {name}: {e}");
                let parsed = match var.base_type {
                    BaseType::Real => Value::Real(
                        text.parse()
                            .map_err(|e: std::num::ParseFloatError| bad(e.to_string()))?,
                    ),
                    BaseType::Integer | BaseType::Enumeration => Value::Integer(
                        text.parse()
                            .map_err(|e: std::num::ParseIntError| bad(e.to_string()))?,
                    ),
                    BaseType::Boolean => Value::Boolean(matches!(text, "true" | "1")),
                    BaseType::String => Value::String(text.to_owned()),
                };
                experiment.start_values.push((name.to_owned(), parsed));
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if experiment.outputs.is_empty() {
        experiment.outputs = fmu
            .model
            .outputs
            .iter()
            .filter_map(|&i| fmu.model.variables.get(i - 1))
            .filter(|v| v.base_type != BaseType::String && v.variability != "constant")
            .map(|v| v.name.clone())
            .collect();
    }
    let table = simulate(&fmu, &experiment).map_err(|e| e.to_string())?;
    for e in &table.log {
        eprintln!("[{}] {}", e.status, e.message);
    }
    match csv {
        Some(path) => std::fs::write(&path, table.to_csv()).map_err(|e| format!("{path}: {e}"))?,
        None => print!("{}", table.to_csv()),
    }
    if let Some(t) = table.terminated_at {
        eprintln!("fmu-master: the FMU terminated the run at t = {t}");
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fmu-master: {e}");
            ExitCode::FAILURE
        }
    }
}
