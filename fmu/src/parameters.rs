//! The FMU's own parameters (how it reaches a simulator node), written with the same machinery
//! as the controller's and the simulator's tables, and the composition of the three: every FMU
//! parameter is an entry of exactly one of them.

use walking_parameters::parameter_table;
pub use walking_parameters::{Choice, Parameter};

parameter_table! {
    /// The FMU's own parameters.
    pub static PARAMETERS;
    /// Parameters of the FMU only (not in the controller's configuration nor the simulator's).
    mod fmu {
        ["walking_controller_fmu"] SIMULATOR_TIMEOUT: Real = real(
            "simulator_timeout",
            "s",
            5.0,
            closed(0.001, 3600.0),
            "Longest wait for the simulator node's answer (per tick and for the reset); then the step is discarded and the simulation terminated",
        );
        ["walking_controller_fmu::simulator_launch"] LAUNCH: Choice = choice(
            "simulator.launch",
            "SimulatorLaunch",
            2,
            &[
                (
                    "external",
                    "A node started by someone else on lcm.url / lcm.prefix",
                ),
                (
                    "bundled",
                    "The node in the FMU's resources/, started and stopped by the FMU (own free port, ttl=0, unique prefix)",
                ),
                (
                    "auto",
                    "The node on lcm.url / lcm.prefix if one answers within 1.2 s, else the bundled one",
                ),
            ],
            "Simulator node: external (started by someone else on lcm.url / lcm.prefix), bundled (resources/icub-dynamics, started and stopped by the FMU on its own free port and prefix), auto (external if one answers within 1.2 s, else bundled)",
        );
    }
}

/// The three tables the FMU composes: the controller's, the simulator's, the FMU's own.
pub const TABLES: [&[Parameter]; 3] = [
    walking_parameters::PARAMETERS,
    simulator_parameters::PARAMETERS,
    PARAMETERS,
];

/// The entry called `name` in any of the [`TABLES`].
pub fn find(name: &str) -> Option<Parameter> {
    TABLES
        .iter()
        .find_map(|t| walking_parameters::find_in(t, name))
}

/// Whether `name` is a key of the controller's configuration (its table).
pub fn is_controller_parameter(name: &str) -> bool {
    walking_parameters::find(name).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn the_tables_do_not_share_a_name() {
        let mut seen = HashSet::new();
        for p in TABLES.iter().flat_map(|t| t.iter()) {
            assert!(seen.insert(p.name()), "{} is in two tables", p.name());
        }
        assert!(find("simulator.friction").is_some());
        assert!(find("gait.step_duration").is_some());
        assert!(find("simulator_timeout").is_some());
    }
}
