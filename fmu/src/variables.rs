//! The one declaration of the FMU's variables.
//!
//! Every parameter is an entry of the parameter table `walking_parameters` (name, unit, start =
//! the shipped default, min/max, description): its declared min/max are the table's range, the
//! exact set [`Check::check_real`] (at exitInitializationMode) and the controller's validation
//! accept. An exclusive bound is declared as the nearest representable value inside it (FMI
//! min/max are inclusive) and the description says "exclusive".
//!
//! [`VARIABLES`] is read by the FMI layer (value references, types, causality, what may be set
//! when, range checks at initialisation, where each output comes from) and by
//! [`crate::model_description`] that writes `modelDescription.xml` from it: the XML is never
//! edited by hand. The value reference of a variable is its index in [`VARIABLES`].

use walking_parameters::{self as table, Range};

use crate::backend::Outputs;

/// FMI value reference (`fmi2ValueReference`).
pub type ValueReference = u32;

/// FMI 2.0 causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
}

/// FMI 2.0 variability.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Discrete,
}

/// Validity rule of a parameter, checked at `fmi2ExitInitializationMode` (NaN fails every
/// real rule). Written to the XML as min/max.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Check {
    /// Anything.
    Any,
    /// Real in the range of its table entry (XML: declared min/max of the range).
    Real(Range),
    /// Integer in `[min, max]` (XML: min, max).
    Integer { min: i32, max: i32 },
    /// Non-empty string.
    NonEmpty,
}

impl Check {
    /// The rule on a real; Err is the reason.
    pub fn check_real(&self, value: f64) -> Result<(), String> {
        match self {
            Check::Any => Ok(()),
            Check::Real(r) if r.contains(value) => Ok(()),
            Check::Real(r) => Err(format!("{value} is not in {r}")),
            _ => Err(format!("rule {self:?} does not apply to a Real")),
        }
    }

    /// The rule on an integer; Err is the reason.
    pub fn check_integer(&self, value: i32) -> Result<(), String> {
        match *self {
            Check::Any => Ok(()),
            Check::Integer { min, max } if (min..=max).contains(&value) => Ok(()),
            Check::Integer { min, max } => Err(format!("{value} is not in {min}..={max}")),
            _ => Err(format!("rule {self:?} does not apply to an Integer")),
        }
    }

    /// Declared (inclusive) (min, max) as XML attribute values.
    pub fn declared_bounds(&self) -> (Option<String>, Option<String>) {
        match self {
            Check::Real(r) => (
                r.declared_min().map(|v| format!("{v}")),
                r.declared_max().map(|v| format!("{v}")),
            ),
            Check::Integer { min, max } => (Some(format!("{min}")), Some(format!("{max}"))),
            Check::Any | Check::NonEmpty => (None, None),
        }
    }
}

/// Type, start value and role of a variable.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// Parameter (variability fixed), start value, rule, and its key in the controller's TOML
    /// configuration (`None`: used by the FMI layer or composed by the backend).
    RealParameter {
        start: f64,
        check: Check,
        config_key: Option<&'static str>,
    },
    IntegerParameter {
        start: i32,
        check: Check,
        config_key: Option<&'static str>,
    },
    BooleanParameter {
        start: bool,
        config_key: Option<&'static str>,
    },
    StringParameter {
        start: &'static str,
        check: Check,
        config_key: Option<&'static str>,
    },
    /// Enumeration parameter of the declared [`Enumeration`] type `ty`.
    EnumParameter {
        ty: &'static Enumeration,
        start: i32,
    },
    /// Boolean input (variability discrete) and its start value.
    BooleanInput {
        start: bool,
    },
    /// Outputs (variability discrete, initial calculated) and where their value comes from.
    RealOutput(fn(&Outputs) -> f64),
    IntegerOutput(fn(&Outputs) -> i32),
    BooleanOutput(fn(&Outputs) -> bool),
    EnumOutput {
        ty: &'static Enumeration,
        get: fn(&Outputs) -> i32,
    },
    /// Integer output of constant variability.
    IntegerConstant(i32),
}

/// FMI base type of a variable (what Get/Set function reaches it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseType {
    Real,
    /// Integer and Enumeration variables (fmi2Get/SetInteger).
    Integer,
    Boolean,
    String,
}

/// A declared enumeration type (FMI `TypeDefinitions/SimpleType/Enumeration`).
#[derive(Debug)]
pub struct Enumeration {
    pub name: &'static str,
    pub description: &'static str,
    /// (item name, value, description).
    pub items: &'static [(&'static str, i32, &'static str)],
}

impl Enumeration {
    /// Whether `value` is one of the items.
    pub fn contains(&self, value: i32) -> bool {
        self.items.iter().any(|&(_, v, _)| v == value)
    }
}

/// One model variable.
#[derive(Clone, Copy, Debug)]
pub struct Variable {
    /// Structured FMI name (`gait.step_length`).
    pub name: &'static str,
    /// Unit (declared in `UnitDefinitions`); Real variables only, `""` for none.
    pub unit: &'static str,
    pub description: &'static str,
    pub kind: Kind,
}

impl Variable {
    pub fn causality(&self) -> Causality {
        match self.kind {
            Kind::RealParameter { .. }
            | Kind::IntegerParameter { .. }
            | Kind::BooleanParameter { .. }
            | Kind::StringParameter { .. }
            | Kind::EnumParameter { .. } => Causality::Parameter,
            Kind::BooleanInput { .. } => Causality::Input,
            Kind::RealOutput(_)
            | Kind::IntegerOutput(_)
            | Kind::BooleanOutput(_)
            | Kind::EnumOutput { .. }
            | Kind::IntegerConstant(_) => Causality::Output,
        }
    }

    pub fn variability(&self) -> Variability {
        match self.causality() {
            Causality::Parameter => Variability::Fixed,
            _ if matches!(self.kind, Kind::IntegerConstant(_)) => Variability::Constant,
            _ => Variability::Discrete,
        }
    }

    pub fn base_type(&self) -> BaseType {
        match self.kind {
            Kind::RealParameter { .. } | Kind::RealOutput(_) => BaseType::Real,
            Kind::IntegerParameter { .. }
            | Kind::EnumParameter { .. }
            | Kind::IntegerOutput(_)
            | Kind::EnumOutput { .. }
            | Kind::IntegerConstant(_) => BaseType::Integer,
            Kind::BooleanParameter { .. } | Kind::BooleanInput { .. } | Kind::BooleanOutput(_) => {
                BaseType::Boolean
            }
            Kind::StringParameter { .. } => BaseType::String,
        }
    }
}

/// Item values of [`PATH_TYPE`].
pub const PATH_STRAIGHT: i32 = 1;
pub const PATH_CIRCLE: i32 = 2;

/// `gait.path`.
pub static PATH_TYPE: Enumeration = Enumeration {
    name: "PathType",
    description: "Walking path",
    items: &[
        (
            "straight",
            PATH_STRAIGHT,
            "Straight ahead along the initial heading",
        ),
        ("circle", PATH_CIRCLE, "Circle of radius gait.circle_radius"),
    ],
};

/// Foot of a footstep (`walking.footstep_t.LEFT/RIGHT`).
pub static FOOT: Enumeration = Enumeration {
    name: "Foot",
    description: "Foot of a footstep",
    items: &[("left", 0, "Left foot"), ("right", 1, "Right foot")],
};

/// Item values of [`SIMULATOR_LAUNCH`].
pub const LAUNCH_EXTERNAL: i32 = 1;
pub const LAUNCH_BUNDLED: i32 = 2;
pub const LAUNCH_AUTO: i32 = 3;

/// `simulator.launch`.
pub static SIMULATOR_LAUNCH: Enumeration = Enumeration {
    name: "SimulatorLaunch",
    description: "Which simulator node the FMU talks to",
    items: &[
        (
            "external",
            LAUNCH_EXTERNAL,
            "A node started by someone else on lcm.url / lcm.prefix",
        ),
        (
            "bundled",
            LAUNCH_BUNDLED,
            "The node in the FMU's resources/, started and stopped by the FMU (own free port, ttl=0, unique prefix)",
        ),
        (
            "auto",
            LAUNCH_AUTO,
            "The node on lcm.url / lcm.prefix if one answers within 1.2 s, else the bundled one",
        ),
    ],
};

/// Item values of [`SIMULATOR_MODE`].
pub const MODE_LOCKSTEP: i32 = 1;
pub const MODE_REALTIME: i32 = 2;

/// `simulator.mode`.
pub static SIMULATOR_MODE: Enumeration = Enumeration {
    name: "SimulatorMode",
    description: "Stepping of the bundled simulator node",
    items: &[
        (
            "lockstep",
            MODE_LOCKSTEP,
            "One physics step per controller answer (deterministic, as fast as both run)",
        ),
        (
            "realtime",
            MODE_REALTIME,
            "One physics step per millisecond of wall time, the newest command held (states the controller misses are skipped)",
        ),
    ],
};

/// Every declared enumeration type.
pub static ENUMERATIONS: [&Enumeration; 4] =
    [&PATH_TYPE, &FOOT, &SIMULATOR_LAUNCH, &SIMULATOR_MODE];

/// Number of pushes of the bundled node's schedule (`simulator.push1` ...).
pub const NUM_PUSHES: usize = 3;

/// Start of the paper's experiment 1 push [s]: touch-down of step 4 (3.961 s, default gait) + 0.4 s
/// (phase 0.5), as `make experiments` (orchestration: --push-step 4 --push-phase 0.5).
pub const EXPERIMENT1_PUSH_START: f64 = table::simulator::EXPERIMENT1_PUSH_START;

/// Names of the push parameters of push `i` (0-based): link, force x/y/z, start, duration.
pub const PUSH_NAMES: [[&str; 6]; NUM_PUSHES] = [push_names!(1), push_names!(2), push_names!(3)];

macro_rules! push_names {
    ($i:literal) => {
        [
            concat!("simulator.push", $i, ".link"),
            concat!("simulator.push", $i, ".force_x"),
            concat!("simulator.push", $i, ".force_y"),
            concat!("simulator.push", $i, ".force_z"),
            concat!("simulator.push", $i, ".start"),
            concat!("simulator.push", $i, ".duration"),
        ]
    };
}
use push_names;

/// Names the FMI layer and the backend look variables up by.
pub mod names {
    pub const LCM_URL: &str = "lcm.url";
    pub const LCM_PREFIX: &str = "lcm.prefix";
    pub const SIMULATOR_TIMEOUT: &str = "simulator_timeout";
    pub const CONTROL_PERIOD: &str = "control_period";
    pub const PATH: &str = "gait.path";
    pub const CIRCLE_RADIUS: &str = "gait.circle_radius";
    pub const TURN_LEFT: &str = "gait.turn_left";
    pub const WALK: &str = "walk";
    pub const ADAPTATION_ENABLE: &str = "adaptation_enable";
    pub const SIMULATOR_LAUNCH: &str = "simulator.launch";
    pub const SIMULATOR_FRICTION: &str = "simulator.friction";
    pub const SIMULATOR_MODE: &str = "simulator.mode";
}

const fn var(
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    kind: Kind,
) -> Variable {
    Variable {
        name,
        unit,
        description,
        kind,
    }
}

/// The real parameter of table entry `p`; `config`: it is a key of the controller's
/// configuration (else the FMI layer or the backend uses it).
const fn real_param(p: &'static table::Real, config: bool) -> Variable {
    var(
        p.name,
        p.unit,
        p.description,
        Kind::RealParameter {
            start: p.default,
            check: Check::Real(p.range),
            config_key: if config { Some(p.name) } else { None },
        },
    )
}

const fn int_param(p: &'static table::Integer) -> Variable {
    var(
        p.name,
        "",
        p.description,
        Kind::IntegerParameter {
            start: p.default,
            check: Check::Integer {
                min: p.min,
                max: p.max,
            },
            config_key: Some(p.name),
        },
    )
}

const fn bool_param(p: &'static table::Boolean, config: bool) -> Variable {
    var(
        p.name,
        "",
        p.description,
        Kind::BooleanParameter {
            start: p.default,
            config_key: if config { Some(p.name) } else { None },
        },
    )
}

const fn text_param(p: &'static table::Text, check: Check) -> Variable {
    var(
        p.name,
        "",
        p.description,
        Kind::StringParameter {
            start: match p.default {
                Some(s) => s,
                None => "",
            },
            check,
            config_key: Some(p.name),
        },
    )
}

const fn real_out(
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    get: fn(&Outputs) -> f64,
) -> Variable {
    var(name, unit, description, Kind::RealOutput(get))
}

/// The declared variables, in value-reference order. Parameters: entries of the parameter table
/// `walking_parameters` (start = shipped default, range, unit, description).
pub static VARIABLES: [Variable; 89] = [
    // --- parameters: FMU / LCM ---
    text_param(&table::lcm::URL, Check::NonEmpty),
    text_param(&table::lcm::PREFIX, Check::Any),
    real_param(&table::fmu::SIMULATOR_TIMEOUT, false),
    real_param(&table::top::CONTROL_PERIOD, true),
    // --- parameters: nominal gait ---
    real_param(&table::gait::STEP_LENGTH, true),
    real_param(&table::gait::STEP_WIDTH, true),
    real_param(&table::gait::STEP_DURATION, true),
    real_param(&table::gait::DOUBLE_SUPPORT_SHARE, true),
    var(names::PATH, "", table::gait::PATH.description, Kind::EnumParameter { ty: &PATH_TYPE, start: PATH_STRAIGHT }),
    real_param(&table::gait::CIRCLE_RADIUS, false),
    bool_param(&table::gait::TURN_LEFT, false),
    int_param(&table::gait::NUM_STEPS),
    // --- parameters: step adaptation ---
    var(table::adaptation::ENABLED.name, "", "Build the step adaptation (footstep position and timing QP); the input adaptation_enable switches it at run time",
        Kind::BooleanParameter { start: table::adaptation::ENABLED.default, config_key: Some(table::adaptation::ENABLED.name) }),
    real_param(&table::adaptation::WEIGHT_FOOTSTEP, true),
    real_param(&table::adaptation::WEIGHT_DCM_OFFSET, true),
    real_param(&table::adaptation::WEIGHT_SIGMA, true),
    real_param(&table::adaptation::TIMING_TOLERANCE, true),
    real_param(&table::adaptation::MIN_REMAINING_TIME, true),
    real_param(&table::adaptation::REGION_FRONT, true),
    real_param(&table::adaptation::REGION_BACK, true),
    real_param(&table::adaptation::REGION_OUTWARD, true),
    real_param(&table::adaptation::REGION_INWARD, true),
    real_param(&table::adaptation::MIN_DOUBLE_SUPPORT, true),
    real_param(&table::adaptation::SUPPORT_HALF_WIDTH, true),
    real_param(&table::adaptation::MAX_SWING_SPEED, true),
    real_param(&table::adaptation::DCM_REPLAN_MAX_ZMP_SHIFT, true),
    // --- parameters: gains ---
    real_param(&table::gains::K_DCM, true),
    real_param(&table::gains::K_ZMP, true),
    real_param(&table::gains::K_COM, true),
    // --- parameters: the bundled simulator node (simulator.launch = bundled, or auto without a node) ---
    var(names::SIMULATOR_LAUNCH, "", "Simulator node: external (started by someone else on lcm.url / lcm.prefix), bundled (resources/icub-dynamics, started and stopped by the FMU on its own free port and prefix), auto (external if one answers within 1.2 s, else bundled)",
        Kind::EnumParameter { ty: &SIMULATOR_LAUNCH, start: LAUNCH_AUTO }),
    var(names::SIMULATOR_MODE, "", "Bundled simulator: lockstep (one step per controller answer) or realtime (one step per millisecond of wall time; the FMU's time counts controller ticks, sim_time is the simulator's)",
        Kind::EnumParameter { ty: &SIMULATOR_MODE, start: MODE_LOCKSTEP }),
    real_param(&table::simulator::FRICTION, false),
    var(table::simulator::PUSH1_LINK.name, "", table::simulator::PUSH1_LINK.description,
        Kind::StringParameter { start: "root_link", check: Check::NonEmpty, config_key: None }),
    real_param(&table::simulator::PUSH1_FORCE_X, false),
    real_param(&table::simulator::PUSH1_FORCE_Y, false),
    real_param(&table::simulator::PUSH1_FORCE_Z, false),
    real_param(&table::simulator::PUSH1_START, false),
    real_param(&table::simulator::PUSH1_DURATION, false),
    var(table::simulator::PUSH2_LINK.name, "", table::simulator::PUSH2_LINK.description,
        Kind::StringParameter { start: "root_link", check: Check::NonEmpty, config_key: None }),
    real_param(&table::simulator::PUSH2_FORCE_X, false),
    real_param(&table::simulator::PUSH2_FORCE_Y, false),
    real_param(&table::simulator::PUSH2_FORCE_Z, false),
    real_param(&table::simulator::PUSH2_START, false),
    real_param(&table::simulator::PUSH2_DURATION, false),
    var(table::simulator::PUSH3_LINK.name, "", table::simulator::PUSH3_LINK.description,
        Kind::StringParameter { start: "root_link", check: Check::NonEmpty, config_key: None }),
    real_param(&table::simulator::PUSH3_FORCE_X, false),
    real_param(&table::simulator::PUSH3_FORCE_Y, false),
    real_param(&table::simulator::PUSH3_FORCE_Z, false),
    real_param(&table::simulator::PUSH3_START, false),
    real_param(&table::simulator::PUSH3_DURATION, false),
    // --- inputs ---
    var(names::WALK, "", "Walk (true) or stop and stand (false)", Kind::BooleanInput { start: true }),
    var(names::ADAPTATION_ENABLE, "", "Step adaptation allowed at run time (needs adaptation.enabled)",
        Kind::BooleanInput { start: true }),
    // --- outputs ---
    real_out("sim_time", "s", "Simulation time of the robot state answered by the last tick (the FMU time minus one control period)", |o| o.time),
    var("tick", "", "Simulator tick of the robot state answered by the last tick", Kind::IntegerOutput(|o| o.tick.clamp(i32::MIN.into(), i32::MAX.into()) as i32)),
    real_out("dcm.measured.x", "m", "Measured DCM x, world frame", |o| o.xi_W_measured[0]),
    real_out("dcm.measured.y", "m", "Measured DCM y, world frame", |o| o.xi_W_measured[1]),
    real_out("dcm.desired.x", "m", "Desired DCM x, world frame", |o| o.xi_W_desired[0]),
    real_out("dcm.desired.y", "m", "Desired DCM y, world frame", |o| o.xi_W_desired[1]),
    real_out("zmp.desired.x", "m", "Desired ZMP x (DCM controller output), world frame", |o| o.p_W_zmp_desired[0]),
    real_out("zmp.desired.y", "m", "Desired ZMP y (DCM controller output), world frame", |o| o.p_W_zmp_desired[1]),
    real_out("zmp.measured.x", "m", "ZMP x from the measured sole wrenches, world frame", |o| o.p_W_zmp_measured[0]),
    real_out("zmp.measured.y", "m", "ZMP y from the measured sole wrenches, world frame", |o| o.p_W_zmp_measured[1]),
    real_out("com.measured.x", "m", "Measured CoM x, world frame", |o| o.p_W_com_measured[0]),
    real_out("com.measured.y", "m", "Measured CoM y, world frame", |o| o.p_W_com_measured[1]),
    real_out("com.measured.z", "m", "Measured CoM z, world frame", |o| o.p_W_com_measured[2]),
    real_out("com.desired.x", "m", "Desired CoM x, world frame", |o| o.p_W_com_desired[0]),
    real_out("com.desired.y", "m", "Desired CoM y, world frame", |o| o.p_W_com_desired[1]),
    real_out("com.desired.z", "m", "Desired CoM z, world frame", |o| o.p_W_com_desired[2]),
    var("footstep.current.foot", "", "Stance foot (in double support: the last one landed)",
        Kind::EnumOutput { ty: &FOOT, get: |o| o.current_footstep.foot }),
    real_out("footstep.current.x", "m", "Current footstep sole origin x, world frame", |o| o.current_footstep.p_W_sole[0]),
    real_out("footstep.current.y", "m", "Current footstep sole origin y, world frame", |o| o.current_footstep.p_W_sole[1]),
    real_out("footstep.current.yaw", "rad", "Current footstep yaw about world z", |o| o.current_footstep.yaw),
    real_out("footstep.next_nominal.x", "m", "Next footstep as planned before adaptation, x, world frame", |o| o.next_footstep_nominal.p_W_sole[0]),
    real_out("footstep.next_nominal.y", "m", "Next footstep as planned before adaptation, y, world frame", |o| o.next_footstep_nominal.p_W_sole[1]),
    real_out("footstep.next_nominal.yaw", "rad", "Next footstep as planned before adaptation, yaw", |o| o.next_footstep_nominal.yaw),
    real_out("footstep.next_nominal.impact_time", "s", "Planned touch-down time of the next footstep, nominal", |o| o.next_footstep_nominal.impact_time),
    real_out("footstep.next_adapted.x", "m", "Next footstep as adapted, x, world frame", |o| o.next_footstep_adapted.p_W_sole[0]),
    real_out("footstep.next_adapted.y", "m", "Next footstep as adapted, y, world frame", |o| o.next_footstep_adapted.p_W_sole[1]),
    real_out("footstep.next_adapted.yaw", "rad", "Next footstep as adapted, yaw", |o| o.next_footstep_adapted.yaw),
    real_out("footstep.next_adapted.impact_time", "s", "Touch-down time of the next footstep, adapted", |o| o.next_footstep_adapted.impact_time),
    real_out("step_duration.nominal", "s", "Single-support duration of the current step, nominal", |o| o.step_duration_nominal),
    real_out("step_duration.adapted", "s", "Single-support duration of the current step, adapted (= nominal when adaptation is inactive)", |o| o.step_duration_adapted),
    var("adaptation_active", "", "The adapted plan replaces the nominal one", Kind::BooleanOutput(|o| o.adaptation_active)),
    var("walking", "", "The controller is walking (false while standing)", Kind::BooleanOutput(|o| o.walking)),
    var("fallen", "", "The simulator node reports a fall (latched until reset)", Kind::BooleanOutput(|o| o.fallen)),
    real_out("qp_solve_time", "s", "Wall-clock time of the last whole-body QP solve", |o| o.qp_solve_time),
    var("fault_count", "", "Faults the controller has seen since the start", Kind::IntegerOutput(|o| o.fault_count)),
    var("num_joints", "", "Actuated joints of the reduced iCub model (robot_description::WALKING_JOINTS)",
        Kind::IntegerConstant(NUM_JOINTS)),
    // --- parameters added later (at the end: the value references above stay) ---
    int_param(&table::lcm::TELEMETRY_INTERVAL),
];

/// Number of actuated joints (`robot_description::WALKING_JOINTS.len()`).
pub const NUM_JOINTS: i32 = robot_description::WALKING_JOINTS.len() as i32;

/// The FMU's variables (see [`VARIABLES`]), in value-reference order; starts are the table's
/// defaults by construction.
pub fn variables() -> &'static [Variable] {
    &VARIABLES
}

/// Index (= value reference) of the variable called `name`.
pub fn value_reference(name: &str) -> Option<ValueReference> {
    VARIABLES
        .iter()
        .position(|v| v.name == name)
        .map(|i| i as ValueReference)
}

/// The variable of value reference `vr`.
pub fn variable(vr: ValueReference) -> Option<&'static Variable> {
    variables().get(vr as usize)
}

/// Unit definitions: (name, SI base-unit exponents as (attribute, exponent)).
pub static UNITS: [(&str, &[(&str, i32)]); 8] = [
    ("m", &[("m", 1)]),
    ("m/s", &[("m", 1), ("s", -1)]),
    ("N", &[("kg", 1), ("m", 1), ("s", -2)]),
    ("s", &[("s", 1)]),
    ("rad", &[("rad", 1)]),
    ("1/s", &[("s", -1)]),
    ("1/m2", &[("m", -2)]),
    ("1", &[]),
];

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn names_are_unique_and_structured() {
        let mut seen = HashSet::new();
        for v in &VARIABLES {
            assert!(seen.insert(v.name), "duplicate {}", v.name);
            for part in v.name.split('.') {
                assert!(!part.is_empty(), "{}", v.name);
                assert!(
                    part.chars()
                        .next()
                        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_'),
                    "{}",
                    v.name
                );
                assert!(
                    part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
                    "{}",
                    v.name
                );
            }
            assert!(!v.description.is_empty(), "{} has no description", v.name);
        }
    }

    #[test]
    fn reals_have_declared_units_and_others_none() {
        let declared: HashSet<&str> = UNITS.iter().map(|u| u.0).collect();
        for v in &VARIABLES {
            if v.base_type() == BaseType::Real {
                assert!(
                    declared.contains(v.unit),
                    "{}: unit `{}` not declared",
                    v.name,
                    v.unit
                );
            } else {
                assert_eq!(v.unit, "", "{}: only Real variables carry a unit", v.name);
            }
        }
    }

    #[test]
    fn named_lookups_exist_with_the_right_types() {
        for (name, ty) in [
            (names::LCM_URL, BaseType::String),
            (names::LCM_PREFIX, BaseType::String),
            (names::SIMULATOR_TIMEOUT, BaseType::Real),
            (names::CONTROL_PERIOD, BaseType::Real),
            (names::PATH, BaseType::Integer),
            (names::CIRCLE_RADIUS, BaseType::Real),
            (names::TURN_LEFT, BaseType::Boolean),
            (names::WALK, BaseType::Boolean),
            (names::ADAPTATION_ENABLE, BaseType::Boolean),
        ] {
            let vr = value_reference(name).unwrap_or_else(|| panic!("{name} missing"));
            assert_eq!(variable(vr).map(|v| v.base_type()), Some(ty), "{name}");
        }
        assert_eq!(value_reference("no.such"), None);
    }

    #[test]
    fn start_values_pass_their_own_checks() {
        for v in variables().iter().chain(&VARIABLES) {
            match v.kind {
                Kind::RealParameter { start, check, .. } => {
                    assert!(check.check_real(start).is_ok(), "{}", v.name)
                }
                Kind::IntegerParameter { start, check, .. } => {
                    assert!(check.check_integer(start).is_ok(), "{}", v.name)
                }
                Kind::EnumParameter { ty, start } => assert!(ty.contains(start), "{}", v.name),
                _ => {}
            }
        }
    }

    /// Every parameter is a table entry; the README's table of the FMU parameters is the
    /// generated one (`WC_WRITE_GENERATED=1` rewrites it).
    #[test]
    fn parameters_are_table_entries_and_the_readme_table_is_generated() {
        let names: HashSet<&str> = VARIABLES
            .iter()
            .filter(|v| v.causality() == Causality::Parameter)
            .map(|v| v.name)
            .collect();
        for n in &names {
            let p = table::find(n).unwrap_or_else(|| panic!("{n} is not in the parameter table"));
            let v = VARIABLES.iter().find(|v| v.name == *n).unwrap();
            assert_eq!(v.unit, p.unit(), "{n}");
        }
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/README.md");
        let readme = std::fs::read_to_string(path).unwrap();
        assert!(
            readme.contains(table::README_BEGIN),
            "no generated table in {path}"
        );
        let md = |_: &str| table::markdown_table(&|p| names.contains(p.name()));
        let generated = table::fill_readme(&readme, &md).unwrap();
        if std::env::var_os("WC_WRITE_GENERATED").is_some() {
            std::fs::write(path, &generated).unwrap();
        }
        let readme = std::fs::read_to_string(path).unwrap();
        assert!(
            readme == generated,
            "{path}: the parameter table is not the generated one \
             (WC_WRITE_GENERATED=1 cargo test -p walking_controller_fmu --lib readme rewrites it)"
        );
    }
}
