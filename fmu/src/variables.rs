//! The one declaration of the FMU's variables.
//!
//! [`VARIABLES`] is read by the FMI layer (value references, types, causality, what may be set
//! when, range checks at initialisation, where each output comes from) and by
//! [`crate::model_description`] that writes `modelDescription.xml` from it: the XML is never
//! edited by hand. The value reference of a variable is its index in [`VARIABLES`].

use std::sync::OnceLock;

use crate::backend::{ConfigValue, Outputs};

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
/// rule on reals). Written to the XML as min/max where FMI can express it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Check {
    /// Anything.
    Any,
    /// Real, finite and > 0 (XML: min = 0).
    Positive,
    /// Real, finite and >= 0 (XML: min = 0).
    NonNegative,
    /// Real in [0, 1) (XML: min = 0, max = 1).
    Fraction,
    /// Integer >= the bound (XML: min).
    AtLeast(i32),
    /// Non-empty string.
    NonEmpty,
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
pub const EXPERIMENT1_PUSH_START: f64 = 4.361;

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

const fn real_param(
    name: &'static str,
    unit: &'static str,
    start: f64,
    check: Check,
    description: &'static str,
) -> Variable {
    var(
        name,
        unit,
        description,
        Kind::RealParameter {
            start,
            check,
            config_key: Some(name),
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

/// The declared variables, in value-reference order. The FMU uses [`variables`]: the same table
/// with the start value of every parameter that has a config key replaced by
/// `walking_controller::ControllerConfig::default()`'s (feature `controller`), so the FMU's start
/// values are the controller's defaults by construction; the starts written here are the
/// fallback of builds without the controller.
pub static VARIABLES: [Variable; 84] = [
    // --- parameters: FMU / LCM ---
    var(names::LCM_URL, "", "LCM URL shared with the simulator node (udpm://239.255.76.67:PORT?ttl=0 or memq://)",
        Kind::StringParameter { start: "udpm://239.255.76.67:7667?ttl=0", check: Check::NonEmpty, config_key: Some("lcm.url") }),
    var(names::LCM_PREFIX, "", "LCM channel prefix of this run (same as the simulator node's --prefix)",
        Kind::StringParameter { start: "", check: Check::Any, config_key: Some("lcm.prefix") }),
    var(names::SIMULATOR_TIMEOUT, "s", "Longest wait for the simulator node's answer (per tick and for the reset); then the step ends with status Discard and the simulation terminates",
        Kind::RealParameter { start: 5.0, check: Check::Positive, config_key: None }),
    real_param(names::CONTROL_PERIOD, "s", 0.001, Check::Positive, "Controller period: one lockstep tick per period"),
    // --- parameters: nominal gait ---
    real_param("gait.step_length", "m", 0.12, Check::NonNegative, "Nominal step length: centre-line advance per step (stride = 2x), at most 0.16 m"),
    real_param("gait.step_width", "m", 0.15, Check::Positive, "Nominal lateral distance between the feet"),
    real_param("gait.step_duration", "s", 0.8, Check::Positive, "Nominal duration of one step (single + double support)"),
    real_param("gait.double_support_share", "1", 0.3, Check::Fraction, "Share of the step duration spent in double support"),
    var(names::PATH, "", "Walking path", Kind::EnumParameter { ty: &PATH_TYPE, start: PATH_STRAIGHT }),
    var(names::CIRCLE_RADIUS, "m", "Radius of the circular path (gait.path = circle), sole midpoint",
        Kind::RealParameter { start: 1.0, check: Check::Positive, config_key: None }),
    var(names::TURN_LEFT, "", "Circular path turns left (true) or right (false)",
        Kind::BooleanParameter { start: true, config_key: None }),
    var("gait.num_steps", "", "Number of steps of the path (the planner adds a closing step)",
        Kind::IntegerParameter { start: 12, check: Check::AtLeast(1), config_key: Some("gait.num_steps") }),
    // --- parameters: step adaptation ---
    var("adaptation.enabled", "", "Build the step adaptation (footstep position and timing QP); the input adaptation_enable switches it at run time",
        Kind::BooleanParameter { start: true, config_key: Some("adaptation.enabled") }),
    real_param("adaptation.weight_footstep", "1/m2", 1.0, Check::NonNegative, "Adaptation QP weight alpha1 on the footstep position deviation from nominal (paper eq. 10)"),
    real_param("adaptation.weight_dcm_offset", "1/m2", 100.0, Check::NonNegative, "Adaptation QP weight alpha2 on the DCM offset deviation from nominal"),
    real_param("adaptation.weight_sigma", "1", 0.035, Check::NonNegative, "Adaptation QP weight alpha3 on sigma = exp(omega T) deviation from nominal (step timing)"),
    real_param("adaptation.timing_tolerance", "s", 0.12, Check::NonNegative, "Largest change of the landing time the adaptation may make (earlier or later than nominal)"),
    real_param("adaptation.min_remaining_time", "s", 0.1, Check::Positive, "The adapted step cannot end sooner than this from now; no adaptation closer than this to touch-down"),
    real_param("adaptation.region_front", "m", 0.08, Check::NonNegative, "Step region: forward extent around the nominal landing foot, stance-foot yaw frame"),
    real_param("adaptation.region_back", "m", 0.05, Check::NonNegative, "Step region: backward extent around the nominal landing foot, stance-foot yaw frame"),
    real_param("adaptation.region_outward", "m", 0.10, Check::NonNegative, "Step region: lateral extent away from the stance foot, stance-foot yaw frame"),
    real_param("adaptation.region_inward", "m", 0.01, Check::NonNegative, "Step region: lateral extent towards the stance foot (a 0.13 m minimum step width also holds)"),
    // --- parameters: gains ---
    real_param("gains.k_dcm", "1", 1.6, Check::Positive, "DCM feedback gain (> 1)"),
    real_param("gains.k_zmp", "1/s", 3.0, Check::NonNegative, "ZMP-CoM controller: integral ZMP feedback gain"),
    real_param("gains.k_com", "1", 0.3, Check::NonNegative, "ZMP-CoM controller: CoM error to ZMP gain"),
    // --- parameters: the bundled simulator node (simulator.launch = bundled, or auto without a node) ---
    var(names::SIMULATOR_LAUNCH, "", "Simulator node: external (started by someone else on lcm.url / lcm.prefix), bundled (resources/icub-dynamics, started and stopped by the FMU on its own free port and prefix), auto (external if one answers within 1.2 s, else bundled)",
        Kind::EnumParameter { ty: &SIMULATOR_LAUNCH, start: LAUNCH_AUTO }),
    var(names::SIMULATOR_MODE, "", "Bundled simulator: lockstep (one step per controller answer) or realtime (one step per millisecond of wall time; the FMU's time counts controller ticks, sim_time is the simulator's)",
        Kind::EnumParameter { ty: &SIMULATOR_MODE, start: MODE_LOCKSTEP }),
    var(names::SIMULATOR_FRICTION, "1", "Bundled simulator: ground-sole sliding friction coefficient (the controller assumes 0.3)",
        Kind::RealParameter { start: 1.0, check: Check::Positive, config_key: None }),
    var(PUSH_NAMES[0][0], "", "Bundled simulator: link of push 1 (at its frame origin; root_link = pelvis)",
        Kind::StringParameter { start: "root_link", check: Check::NonEmpty, config_key: None }),
    var(PUSH_NAMES[0][1], "N", "Bundled simulator: push 1 force x, world frame",
        Kind::RealParameter { start: 0.0, check: Check::Any, config_key: None }),
    var(PUSH_NAMES[0][2], "N", "Bundled simulator: push 1 force y, world frame",
        Kind::RealParameter { start: 50.0, check: Check::Any, config_key: None }),
    var(PUSH_NAMES[0][3], "N", "Bundled simulator: push 1 force z, world frame",
        Kind::RealParameter { start: 0.0, check: Check::Any, config_key: None }),
    var(PUSH_NAMES[0][4], "s", "Bundled simulator: start of push 1, simulation time",
        Kind::RealParameter { start: EXPERIMENT1_PUSH_START, check: Check::NonNegative, config_key: None }),
    var(PUSH_NAMES[0][5], "s", "Bundled simulator: duration of push 1 (0 = no push)",
        Kind::RealParameter { start: 0.1, check: Check::NonNegative, config_key: None }),
    var(PUSH_NAMES[1][0], "", "Bundled simulator: link of push 2 (at its frame origin; root_link = pelvis)",
        Kind::StringParameter { start: "root_link", check: Check::NonEmpty, config_key: None }),
    var(PUSH_NAMES[1][1], "N", "Bundled simulator: push 2 force x, world frame",
        Kind::RealParameter { start: 0.0, check: Check::Any, config_key: None }),
    var(PUSH_NAMES[1][2], "N", "Bundled simulator: push 2 force y, world frame",
        Kind::RealParameter { start: 0.0, check: Check::Any, config_key: None }),
    var(PUSH_NAMES[1][3], "N", "Bundled simulator: push 2 force z, world frame",
        Kind::RealParameter { start: 0.0, check: Check::Any, config_key: None }),
    var(PUSH_NAMES[1][4], "s", "Bundled simulator: start of push 2, simulation time",
        Kind::RealParameter { start: 0.0, check: Check::NonNegative, config_key: None }),
    var(PUSH_NAMES[1][5], "s", "Bundled simulator: duration of push 2 (0 = no push)",
        Kind::RealParameter { start: 0.0, check: Check::NonNegative, config_key: None }),
    var(PUSH_NAMES[2][0], "", "Bundled simulator: link of push 3 (at its frame origin; root_link = pelvis)",
        Kind::StringParameter { start: "root_link", check: Check::NonEmpty, config_key: None }),
    var(PUSH_NAMES[2][1], "N", "Bundled simulator: push 3 force x, world frame",
        Kind::RealParameter { start: 0.0, check: Check::Any, config_key: None }),
    var(PUSH_NAMES[2][2], "N", "Bundled simulator: push 3 force y, world frame",
        Kind::RealParameter { start: 0.0, check: Check::Any, config_key: None }),
    var(PUSH_NAMES[2][3], "N", "Bundled simulator: push 3 force z, world frame",
        Kind::RealParameter { start: 0.0, check: Check::Any, config_key: None }),
    var(PUSH_NAMES[2][4], "s", "Bundled simulator: start of push 3, simulation time",
        Kind::RealParameter { start: 0.0, check: Check::NonNegative, config_key: None }),
    var(PUSH_NAMES[2][5], "s", "Bundled simulator: duration of push 3 (0 = no push)",
        Kind::RealParameter { start: 0.0, check: Check::NonNegative, config_key: None }),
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
];

/// Number of actuated joints (`robot_description::WALKING_JOINTS.len()`).
pub const NUM_JOINTS: i32 = robot_description::WALKING_JOINTS.len() as i32;

/// `v` with its start value taken from `lookup(config_key)` when that gives one of its type.
fn with_start_from(v: &Variable, lookup: &dyn Fn(&str) -> Option<ConfigValue>) -> Variable {
    let mut v = *v;
    match &mut v.kind {
        Kind::RealParameter {
            start,
            config_key: Some(k),
            ..
        } => match lookup(k) {
            Some(ConfigValue::Real(x)) => *start = x,
            Some(ConfigValue::Integer(i)) => *start = f64::from(i),
            _ => {}
        },
        Kind::IntegerParameter {
            start,
            config_key: Some(k),
            ..
        } => {
            if let Some(ConfigValue::Integer(i)) = lookup(k) {
                *start = i;
            }
        }
        Kind::BooleanParameter {
            start,
            config_key: Some(k),
        } => {
            if let Some(ConfigValue::Boolean(b)) = lookup(k) {
                *start = b;
            }
        }
        Kind::StringParameter {
            start,
            config_key: Some(k),
            ..
        } => {
            if let Some(ConfigValue::String(text)) = lookup(k) {
                if text != *start && !text.contains('\0') {
                    // Built once per process (OnceLock below): a bounded, one-time allocation.
                    *start = Box::leak(text.into_boxed_str());
                }
            }
        }
        _ => {}
    }
    v
}

/// The FMU's variables (see [`VARIABLES`]), in value-reference order.
pub fn variables() -> &'static [Variable] {
    static EFFECTIVE: OnceLock<Vec<Variable>> = OnceLock::new();
    EFFECTIVE.get_or_init(|| {
        VARIABLES
            .iter()
            .map(|v| with_start_from(v, &crate::controller_default))
            .collect()
    })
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
pub static UNITS: [(&str, &[(&str, i32)]); 7] = [
    ("m", &[("m", 1)]),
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
    fn start_values_come_from_the_lookup_by_config_key() {
        let lookup = |k: &str| match k {
            "gait.step_length" => Some(ConfigValue::Real(0.07)),
            "gait.num_steps" => Some(ConfigValue::Integer(4)),
            "lcm.prefix" => Some(ConfigValue::String("q/".into())),
            "adaptation.enabled" => Some(ConfigValue::Real(1.0)), // wrong type: ignored
            _ => None,
        };
        let start = |name: &str| {
            let v = VARIABLES
                .iter()
                .find(|v| v.name == name)
                .map(|v| with_start_from(v, &lookup));
            v.map(|v| match v.kind {
                Kind::RealParameter { start, .. } => format!("{start}"),
                Kind::IntegerParameter { start, .. } => format!("{start}"),
                Kind::BooleanParameter { start, .. } => format!("{start}"),
                Kind::StringParameter { start, .. } => start.to_owned(),
                _ => String::new(),
            })
        };
        assert_eq!(start("gait.step_length").as_deref(), Some("0.07"));
        assert_eq!(start("gait.num_steps").as_deref(), Some("4"));
        assert_eq!(start("lcm.prefix").as_deref(), Some("q/"));
        assert_eq!(start("adaptation.enabled").as_deref(), Some("true"));
        assert_eq!(
            start("gait.circle_radius").as_deref(),
            Some("1"),
            "no config key: table start"
        );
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
                    assert!(
                        crate::instance::check_real(start, check).is_ok(),
                        "{}",
                        v.name
                    )
                }
                Kind::IntegerParameter { start, check, .. } => {
                    assert!(
                        crate::instance::check_integer(start, check).is_ok(),
                        "{}",
                        v.name
                    )
                }
                Kind::EnumParameter { ty, start } => assert!(ty.contains(start), "{}", v.name),
                _ => {}
            }
        }
    }
}
