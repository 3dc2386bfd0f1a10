//! An independent importer, rust-fmi (`fmi` crate, its own schema parser and bindgen bindings of
//! the standard headers), reads the modelDescription and instantiates the FMU.
//! Needs feature `independent-importer` (fmi-sys runs bindgen: Debian libclang-dev):
//! `cargo test --release -p fmu_master --features independent-importer --test independent_importer`.
#![cfg(feature = "independent-importer")]

mod common;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::Common;
use fmi::traits::FmiImport;

#[test]
fn rust_fmi_reads_the_model_description_and_instantiates() {
    let import: Fmi2Import = fmi::import::from_path(common::fmu_path()).expect("rust-fmi import");
    let md = import.model_description();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, "WalkingController");
    let ours = common::open_fmu();
    assert_eq!(md.guid, ours.model.guid);
    let cs = md.co_simulation.as_ref().expect("CoSimulation");
    assert_eq!(cs.model_identifier, "WalkingController");
    let names: Vec<String> = md
        .model_variables
        .variables
        .iter()
        .map(|v| v.name.clone())
        .collect();
    let our_names: Vec<String> = ours
        .model
        .variables
        .iter()
        .map(|v| v.name.clone())
        .collect();
    assert_eq!(names, our_names);

    let mut inst = import
        .instantiate_cs("independent", false, true)
        .expect("fmi2Instantiate");
    assert_eq!(inst.get_version(), "2.0");
    inst.setup_experiment(None, 0.0, Some(1.0))
        .expect("fmi2SetupExperiment");
    inst.enter_initialization_mode()
        .expect("fmi2EnterInitializationMode");
    let v = ours.model.variable("gait.step_length").unwrap();
    let mut x = [f64::NAN];
    inst.get_real(&[v.value_reference], &mut x)
        .expect("fmi2GetReal");
    assert_eq!(
        Some(x[0]),
        v.start.as_deref().and_then(|s| s.parse().ok()),
        "start value of the model description"
    );
}
