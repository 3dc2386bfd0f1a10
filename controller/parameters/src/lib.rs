//! The one table of the walking controller's parameters.
//!
//! Every tunable quantity of the controller has exactly one entry here: its name (the dotted TOML
//! key of `walking_controller::ControllerConfig`, which is also the FMU variable name), unit,
//! default (the shipped value), accepted range and description. From this table:
//! - `walking_controller::ControllerConfig::default()` takes its values and `validate()` its
//!   ranges (and its error messages);
//! - `controller/node/config/default.toml` is generated ([`default_toml`], checked by a test);
//! - the FMU declares its parameters' start, min and max (`fmu/src/variables.rs`);
//! - the README parameter tables are generated ([`markdown_table`], checked by a test);
//! - the components' (planner, adaptation, controllers) `Default`s take the shipped values.
//!
//! Bounds: [`Bound::Inclusive`] or [`Bound::Exclusive`]. FMI min/max are inclusive, so an
//! exclusive bound is declared as the nearest representable `f64` inside the range
//! ([`Range::declared_min`]: `k_dcm` > 1 is declared min = 1.0000000000000002), which is exactly
//! the smallest value validation accepts, and the description says "exclusive". Non-finite
//! values are refused by every real range.
//!
//! `cargo run -p walking_parameters --bin walking-parameters -- toml|markdown|check` prints
//! the generated file and tables (`check` compares them with the files of the repository).

use std::fmt::Write as _;

/// One end of a [`Range`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// No bound on this side.
    Unbounded,
    /// The value itself is accepted.
    Inclusive(f64),
    /// The value itself is refused.
    Exclusive(f64),
}

/// Accepted values of a real parameter: finite and within both bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub min: Bound,
    pub max: Bound,
}

/// `[min, max]`.
pub const fn closed(min: f64, max: f64) -> Range {
    Range {
        min: Bound::Inclusive(min),
        max: Bound::Inclusive(max),
    }
}

/// Nearest `f64` above `x` (finite `x`).
fn next_up(x: f64) -> f64 {
    if x == 0.0 {
        f64::from_bits(1)
    } else if x > 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        f64::from_bits(x.to_bits() - 1)
    }
}

impl Range {
    /// Whether `v` is finite and within both bounds.
    pub fn contains(&self, v: f64) -> bool {
        let lo = match self.min {
            Bound::Unbounded => true,
            Bound::Inclusive(m) => v >= m,
            Bound::Exclusive(m) => v > m,
        };
        let hi = match self.max {
            Bound::Unbounded => true,
            Bound::Inclusive(m) => v <= m,
            Bound::Exclusive(m) => v < m,
        };
        v.is_finite() && lo && hi
    }

    /// The smallest accepted value, as FMI `min` (inclusive); None: unbounded.
    pub fn declared_min(&self) -> Option<f64> {
        match self.min {
            Bound::Unbounded => None,
            Bound::Inclusive(m) => Some(m),
            Bound::Exclusive(m) => Some(next_up(m)),
        }
    }

    /// The largest accepted value, as FMI `max` (inclusive); None: unbounded.
    pub fn declared_max(&self) -> Option<f64> {
        match self.max {
            Bound::Unbounded => None,
            Bound::Inclusive(m) => Some(m),
            Bound::Exclusive(m) => Some(-next_up(-m)),
        }
    }

    /// Whether a bound is exclusive.
    pub fn has_exclusive_bound(&self) -> bool {
        matches!(self.min, Bound::Exclusive(_)) || matches!(self.max, Bound::Exclusive(_))
    }
}

impl std::fmt::Display for Range {
    /// `[0, 0.16]`, `(1, 10]`, `>= 0`, `< 1`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.min, self.max) {
            (Bound::Unbounded, Bound::Unbounded) => write!(f, "any finite value"),
            (Bound::Inclusive(a), Bound::Unbounded) => write!(f, ">= {a}"),
            (Bound::Exclusive(a), Bound::Unbounded) => write!(f, "> {a}"),
            (Bound::Unbounded, Bound::Inclusive(b)) => write!(f, "<= {b}"),
            (Bound::Unbounded, Bound::Exclusive(b)) => write!(f, "< {b}"),
            (lo, hi) => {
                let (l, a) = match lo {
                    Bound::Inclusive(a) => ('[', a),
                    Bound::Exclusive(a) => ('(', a),
                    Bound::Unbounded => ('(', f64::NEG_INFINITY),
                };
                let (h, b) = match hi {
                    Bound::Inclusive(b) => (']', b),
                    Bound::Exclusive(b) => (')', b),
                    Bound::Unbounded => (')', f64::INFINITY),
                };
                write!(f, "{l}{a}, {b}{h}")
            }
        }
    }
}

/// A value refused by its table entry; the message names the parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{parameter} must be {expected} (got {got})")]
pub struct Invalid {
    /// Dotted parameter name, e.g. `gait.step_duration`.
    pub parameter: &'static str,
    /// What is accepted, e.g. `in [0.4, 10] s`.
    pub expected: String,
    /// The refused value, as text.
    pub got: String,
}

/// A real parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Real {
    pub name: &'static str,
    /// Unit, FMI style (`m`, `s`, `1/s2`, `1` for dimensionless).
    pub unit: &'static str,
    pub default: f64,
    pub range: Range,
    pub description: &'static str,
}

impl Real {
    /// `Ok` when `v` is in the range; else the error names the parameter, range and unit.
    pub fn check(&self, v: f64) -> Result<(), Invalid> {
        if self.range.contains(v) {
            return Ok(());
        }
        let unit = match self.unit {
            "1" | "" => String::new(),
            u => format!(" {u}"),
        };
        let expected = match (self.range.min, self.range.max) {
            (Bound::Unbounded, _) | (_, Bound::Unbounded) => format!("{}{unit}", self.range),
            _ => format!("in {}{unit}", self.range),
        };
        Err(Invalid {
            parameter: self.name,
            expected,
            got: format!("{v}"),
        })
    }
}

/// An integer parameter, range `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Integer {
    pub name: &'static str,
    pub default: i32,
    pub min: i32,
    pub max: i32,
    pub description: &'static str,
}

impl Integer {
    /// `Ok` when `v` is in `[min, max]`; else the error names the parameter.
    pub fn check(&self, v: i64) -> Result<(), Invalid> {
        if v >= i64::from(self.min) && v <= i64::from(self.max) {
            return Ok(());
        }
        Err(Invalid {
            parameter: self.name,
            expected: format!("in {}..={}", self.min, self.max),
            got: format!("{v}"),
        })
    }
}

/// A boolean parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Boolean {
    pub name: &'static str,
    pub default: bool,
    pub description: &'static str,
}

/// What a text parameter accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextRule {
    /// Any text.
    Any,
    /// Starts with one of these prefixes.
    Prefix(&'static [&'static str]),
}

/// A text parameter (`default` None: unset, e.g. the URDF path).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Text {
    pub name: &'static str,
    pub default: Option<&'static str>,
    pub rule: TextRule,
    pub description: &'static str,
}

impl Text {
    /// `Ok` when `v` satisfies the rule; else the error names the parameter.
    pub fn check(&self, v: &str) -> Result<(), Invalid> {
        match self.rule {
            TextRule::Any => Ok(()),
            TextRule::Prefix(p) if p.iter().any(|p| v.starts_with(p)) => Ok(()),
            TextRule::Prefix(p) => Err(Invalid {
                parameter: self.name,
                expected: format!("text starting with {}", p.join(" or ")),
                got: format!("'{v}'"),
            }),
        }
    }
}

/// A choice among named items (TOML string, FMU enumeration).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Choice {
    pub name: &'static str,
    /// Index into `items`.
    pub default: usize,
    /// (item name, description).
    pub items: &'static [(&'static str, &'static str)],
    pub description: &'static str,
}

/// One entry of [`PARAMETERS`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Parameter {
    Real(&'static Real),
    Integer(&'static Integer),
    Boolean(&'static Boolean),
    Text(&'static Text),
    Choice(&'static Choice),
}

/// Where a parameter is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    /// A key of the controller's configuration (`default.toml`, `ControllerConfig`).
    Config,
    /// The FMU only (how it talks to the simulator node).
    Fmu,
}

impl Parameter {
    pub fn name(&self) -> &'static str {
        match self {
            Parameter::Real(p) => p.name,
            Parameter::Integer(p) => p.name,
            Parameter::Boolean(p) => p.name,
            Parameter::Text(p) => p.name,
            Parameter::Choice(p) => p.name,
        }
    }

    pub fn description(&self) -> &'static str {
        match self {
            Parameter::Real(p) => p.description,
            Parameter::Integer(p) => p.description,
            Parameter::Boolean(p) => p.description,
            Parameter::Text(p) => p.description,
            Parameter::Choice(p) => p.description,
        }
    }

    /// Unit (`""` for non-real parameters).
    pub fn unit(&self) -> &'static str {
        match self {
            Parameter::Real(p) => p.unit,
            _ => "",
        }
    }

    pub fn scope(&self) -> Scope {
        if self.name() == fmu::SIMULATOR_TIMEOUT.name || self.name().starts_with("simulator.") {
            Scope::Fmu
        } else {
            Scope::Config
        }
    }

    /// The default as a TOML value (None: unset).
    pub fn default_toml(&self) -> Option<String> {
        Some(match self {
            Parameter::Real(p) => format!("{:?}", p.default),
            Parameter::Integer(p) => format!("{}", p.default),
            Parameter::Boolean(p) => format!("{}", p.default),
            Parameter::Text(p) => format!("\"{}\"", p.default?),
            Parameter::Choice(p) => format!("\"{}\"", p.items.get(p.default)?.0),
        })
    }

    /// The accepted values, as text (`[0, 0.16]`, `1..=1000`, `straight, circle`).
    pub fn range_text(&self) -> String {
        match self {
            Parameter::Real(p) => format!("{}", p.range),
            Parameter::Integer(p) => format!("{}..={}", p.min, p.max),
            Parameter::Boolean(_) => "true, false".to_owned(),
            Parameter::Text(p) => match p.rule {
                TextRule::Any => "any".to_owned(),
                TextRule::Prefix(v) => format!("{}…", v.join("…, ")),
            },
            Parameter::Choice(p) => p.items.iter().map(|i| i.0).collect::<Vec<_>>().join(", "),
        }
    }
}

/// The entry called `name`.
pub fn find(name: &str) -> Option<Parameter> {
    PARAMETERS.iter().copied().find(|p| p.name() == name)
}

const fn real(
    name: &'static str,
    unit: &'static str,
    default: f64,
    range: Range,
    description: &'static str,
) -> Real {
    Real {
        name,
        unit,
        default,
        range,
        description,
    }
}

/// Top-level keys.
pub mod top {
    use super::*;
    pub const CONTROL_PERIOD: Real = real(
        "control_period",
        "s",
        0.001,
        closed(0.0001, 0.02),
        "Controller period (= simulator timestep in lockstep); one tick per period",
    );
    pub const URDF: Text = Text {
        name: "urdf",
        default: None,
        rule: TextRule::Any,
        description: "iCub URDF path; unset: $ICUB_URDF, then .venv/share/iCub/robots/iCubGazeboV2_5/model.urdf (the FMU uses its resources/model.urdf)",
    };
}

/// `[lcm]`.
pub mod lcm {
    use super::*;
    pub const URL: Text = Text {
        name: "lcm.url",
        default: Some("udpm://239.255.76.67:7667?ttl=0"),
        rule: TextRule::Prefix(&["udpm://", "memq://"]),
        description: "LCM URL shared with the simulator node (udpm://239.255.76.67:PORT?ttl=0: this machine only, or memq://)",
    };
    pub const PREFIX: Text = Text {
        name: "lcm.prefix",
        default: Some(""),
        rule: TextRule::Any,
        description: "LCM channel prefix of this run (same as the simulator node's --prefix)",
    };
    pub const RESEND_INTERVAL: Real = real(
        "lcm.resend_interval",
        "s",
        0.004,
        closed(0.001, 1.0),
        "Lockstep loss recovery: wall time without a new state after which the last command is re-sent (RESET every 25 intervals)",
    );
    pub const TELEMETRY_INTERVAL: Integer = Integer {
        name: "lcm.telemetry_interval",
        default: 1,
        min: 1,
        max: 1000,
        description: "TELEMETRY on LCM every this many ticks (and for every rejected state); each message wakes every LCM receiver of the URL",
    };
}

/// `[gait]`: the nominal walk.
pub mod gait {
    use super::*;
    pub const STEP_LENGTH: Real = real(
        "gait.step_length",
        "m",
        0.12,
        closed(0.0, 0.16),
        "Centre-line advance per step (swing stride 2x); speed = step_length / step_duration",
    );
    pub const STEP_WIDTH: Real = real(
        "gait.step_width",
        "m",
        0.15,
        closed(0.13, 0.25),
        "Lateral distance between the feet",
    );
    pub const STEP_DURATION: Real = real(
        "gait.step_duration",
        "s",
        0.8,
        closed(0.4, 10.0),
        "Duration of one step: single + double support",
    );
    pub const DOUBLE_SUPPORT_SHARE: Real = real(
        "gait.double_support_share",
        "1",
        0.3,
        closed(0.05, 0.6),
        "Share of the step duration spent in double support: T_ds / step_duration",
    );
    pub const STEP_HEIGHT: Real = real(
        "gait.step_height",
        "m",
        0.025,
        closed(0.0, 0.1),
        "Swing foot apex height",
    );
    pub const SWING_LANDING_VELOCITY: Real = real(
        "gait.swing_landing_velocity",
        "m/s",
        0.2,
        closed(0.0, 1.0),
        "Downward speed of the swing foot reference at the planned touch-down (a lagging foot still lands on time)",
    );
    pub const INITIAL_TRANSFER_DURATION: Real = real(
        "gait.initial_transfer_duration",
        "s",
        1.0,
        closed(0.2, 10.0),
        "First double support (from standing to the first step)",
    );
    pub const FINAL_TRANSFER_DURATION: Real = real(
        "gait.final_transfer_duration",
        "s",
        1.0,
        closed(0.1, 10.0),
        "Last double support (to rest)",
    );
    pub const ZMP_HEEL_X: Real = real(
        "gait.zmp_heel_x",
        "m",
        -0.01,
        closed(-0.05, 0.02),
        "Single-support ZMP start, sole frame x",
    );
    pub const ZMP_TOE_X: Real = real(
        "gait.zmp_toe_x",
        "m",
        0.04,
        closed(0.03, 0.1),
        "Single-support ZMP end, sole frame x",
    );
    pub const NUM_STEPS: Integer = Integer {
        name: "gait.num_steps",
        default: 12,
        min: 1,
        max: 1000,
        description: "Steps of the path (the planner adds a closing step)",
    };
    pub const PATH: Choice = Choice {
        name: "gait.path",
        default: 0,
        items: &[
            ("straight", "Straight ahead along the initial heading"),
            ("circle", "Circle of radius gait.circle_radius"),
        ],
        description: "Walking path",
    };
    pub const CIRCLE_RADIUS: Real = real(
        "gait.circle_radius",
        "m",
        1.0,
        closed(0.5, 1000.0),
        "Radius of the circular path (gait.path = circle), sole midpoint",
    );
    pub const TURN_LEFT: Boolean = Boolean {
        name: "gait.turn_left",
        default: true,
        description: "The circular path turns left (true) or right (false)",
    };
}

/// `[adaptation]`: step adaptation and push detection.
pub mod adaptation {
    use super::*;
    pub const ENABLED: Boolean = Boolean {
        name: "adaptation.enabled",
        default: true,
        description: "Step adaptation (footstep position and timing QP, paper eq. 9-11) on/off",
    };
    pub const WEIGHT_FOOTSTEP: Real = real(
        "adaptation.weight_footstep",
        "1/m2",
        1.0,
        closed(1e-6, 1e6),
        "QP weight alpha1 on the footstep position deviation from nominal (paper eq. 10)",
    );
    pub const WEIGHT_DCM_OFFSET: Real = real(
        "adaptation.weight_dcm_offset",
        "1/m2",
        100.0,
        closed(1e-6, 1e6),
        "QP weight alpha2 on the DCM offset deviation from nominal",
    );
    pub const WEIGHT_SIGMA: Real = real(
        "adaptation.weight_sigma",
        "1",
        0.035,
        closed(1e-6, 1e6),
        "QP weight alpha3 on sigma = exp(omega T) deviation from nominal (step timing)",
    );
    pub const TIMING_TOLERANCE: Real = real(
        "adaptation.timing_tolerance",
        "s",
        0.12,
        closed(0.0, 0.5),
        "Largest change of the landing time, earlier or later than nominal (earliest single support 0.56 - 0.12 = 0.44 s; 0.18 s falls in the paper experiment 1, the swing foot lands late)",
    );
    pub const MIN_REMAINING_TIME: Real = real(
        "adaptation.min_remaining_time",
        "s",
        0.1,
        closed(0.001, 0.15),
        "The adapted step cannot end sooner than this from now; no adaptation closer than this to touch-down, except one that only delays the step for a push first detected there (timing on)",
    );
    pub const PUSH_THRESHOLD: Real = real(
        "adaptation.push_threshold",
        "m",
        0.02,
        closed(0.0, 0.5),
        "DCM error (x or y, world) counted as a push",
    );
    pub const PUSH_DETECTION_CYCLES: Integer = Integer {
        name: "adaptation.push_detection_cycles",
        default: 5,
        min: 0,
        max: 1000,
        description: "Consecutive control cycles above push_threshold before the adaptation acts",
    };
    pub const DCM_REPLAN_MAX_ZMP_SHIFT: Real = real(
        "adaptation.dcm_replan_max_zmp_shift",
        "m",
        0.25,
        closed(0.0, 1.0),
        "Double support after an adapted step: re-planned with its DCM from the measured one by a ZMP correction of at most this peak (0: no re-plan)",
    );
    pub const REGION_FRONT: Real = real(
        "adaptation.region_front",
        "m",
        0.20,
        closed(0.0, 0.4),
        "Step region: forward extent around the nominal landing foot, stance-foot yaw frame (leg reach: 0.417 m hip-to-sole legs, see trajectory::adaptation)",
    );
    pub const REGION_BACK: Real = real(
        "adaptation.region_back",
        "m",
        0.15,
        closed(0.0, 0.4),
        "Step region: backward extent around the nominal landing foot, stance-foot yaw frame",
    );
    pub const REGION_OUTWARD: Real = real(
        "adaptation.region_outward",
        "m",
        0.25,
        closed(0.0, 0.4),
        "Step region: lateral extent away from the stance foot, stance-foot yaw frame (leg reach: up to 0.40 m between the feet, see trajectory::adaptation)",
    );
    pub const REGION_INWARD: Real = real(
        "adaptation.region_inward",
        "m",
        0.01,
        closed(0.0, 0.2),
        "Step region: lateral extent towards the stance foot (a 0.13 m minimum step width also holds)",
    );
    pub const MIN_DOUBLE_SUPPORT: Real = real(
        "adaptation.min_double_support",
        "s",
        0.1,
        closed(0.02, 0.6),
        "Double support after an adapted step whose predicted touch-down DCM lies laterally outside both soles (push recovery: the next step starts and lands earlier); the nominal one if shorter",
    );
    pub const SUPPORT_HALF_WIDTH: Real = real(
        "adaptation.support_half_width",
        "m",
        0.03,
        closed(0.0, 0.1),
        "Lateral half width of a sole's ZMP region, for the double-support hull test of adaptation.min_double_support",
    );
    pub const MAX_SWING_SPEED: Real = real(
        "adaptation.max_swing_speed",
        "m/s",
        1.0,
        closed(0.05, 5.0),
        "Earliest adapted touch-down: the swing foot's horizontal distance to its target over this mean speed from now",
    );
}

/// `[gains]`.
pub mod gains {
    use super::*;
    const PD: Range = closed(0.0, 10000.0);
    pub const K_DCM: Real = real(
        "gains.k_dcm",
        "1",
        4.0,
        Range {
            min: Bound::Exclusive(1.0),
            max: Bound::Inclusive(10.0),
        },
        "DCM feedback gain; 1 is exclusive (the DCM error decays iff k_dcm > 1); 4.0 from the lateral capability map (README, Capability map; 2.5 before)",
    );
    pub const K_ZMP: Real = real(
        "gains.k_zmp",
        "1/s",
        3.0,
        closed(0.0, 40.0),
        "ZMP-CoM controller: integral ZMP feedback gain (k_zmp control_period < 1 holds in range)",
    );
    pub const K_COM: Real = real(
        "gains.k_com",
        "1",
        0.3,
        closed(0.0, 10.0),
        "ZMP-CoM controller: CoM error to ZMP gain",
    );
    pub const ZMP_OFFSET_LIMIT: Real = real(
        "gains.zmp_offset_limit",
        "m",
        0.02,
        closed(0.0, 0.1),
        "Clamp of the learnt ZMP offset",
    );
    pub const COM_KP_Z: Real = real("gains.com_kp_z", "1/s2", 100.0, PD, "CoM height stiffness");
    pub const COM_KD_Z: Real = real("gains.com_kd_z", "1/s", 20.0, PD, "CoM height damping");
    pub const COM_KP_XY: Real = real(
        "gains.com_kp_xy",
        "1/s2",
        0.0,
        PD,
        "Extra horizontal CoM stiffness in the whole-body QP (the ZMP-CoM layer does it)",
    );
    pub const COM_KD_XY: Real = real(
        "gains.com_kd_xy",
        "1/s",
        0.0,
        PD,
        "Extra horizontal CoM damping in the whole-body QP",
    );
    pub const SWING_KP: Real = real(
        "gains.swing_kp",
        "1/s2",
        900.0,
        PD,
        "Swing foot pose stiffness",
    );
    pub const SWING_KD: Real = real("gains.swing_kd", "1/s", 60.0, PD, "Swing foot pose damping");
    pub const TORSO_KP: Real = real(
        "gains.torso_kp",
        "1/s2",
        50.0,
        PD,
        "Pelvis orientation stiffness",
    );
    pub const TORSO_KD: Real = real(
        "gains.torso_kd",
        "1/s",
        14.0,
        PD,
        "Pelvis orientation damping",
    );
    pub const POSTURE_KP: Real = real(
        "gains.posture_kp",
        "1/s2",
        10.0,
        PD,
        "Joint posture stiffness",
    );
    pub const POSTURE_KD: Real = real("gains.posture_kd", "1/s", 6.3, PD, "Joint posture damping");
}

/// `[wbc]`: whole-body QP.
pub mod wbc {
    use super::*;
    const WEIGHT: Range = closed(0.0, 1e6);
    pub const MU: Real = real(
        "wbc.mu",
        "1",
        0.33,
        closed(0.01, 2.0),
        "Friction coefficient (pyramid mu/sqrt(2))",
    );
    pub const COP_MARGIN: Real = real(
        "wbc.cop_margin",
        "m",
        0.005,
        closed(0.0, 0.025),
        "Margin inside the sole rectangle",
    );
    pub const TORSIONAL_FRICTION: Real = real(
        "wbc.torsional_friction",
        "m",
        0.01,
        closed(0.0001, 0.1),
        "Yaw torque bound |tau_z| <= gamma f_z",
    );
    pub const MAX_NORMAL_FORCE: Real = real(
        "wbc.max_normal_force",
        "N",
        800.0,
        closed(1.0, 10000.0),
        "Normal force bound of a fully loaded foot",
    );
    pub const LANDING_LOAD_SHARE: Real = real(
        "wbc.landing_load_share",
        "1",
        1.0,
        closed(0.0, 1.0),
        "Least normal-force bound (share of max_normal_force) of the foot that has just landed, in double support: 1 lets the ZMP go onto it at touch-down, 0 follows the planned load schedule",
    );
    pub const COM_WEIGHT: Real = real("wbc.com_weight", "1", 100.0, WEIGHT, "CoM task weight");
    pub const SWING_WEIGHT: Real = real(
        "wbc.swing_weight",
        "1",
        1000.0,
        WEIGHT,
        "Swing foot task weight (linear and angular)",
    );
    pub const TORSO_WEIGHT: Real = real(
        "wbc.torso_weight",
        "1",
        10.0,
        WEIGHT,
        "Pelvis orientation weight",
    );
    pub const POSTURE_WEIGHT: Real = real(
        "wbc.posture_weight",
        "1",
        0.1,
        WEIGHT,
        "Joint posture weight",
    );
    pub const TORQUE_WEIGHT: Real = real(
        "wbc.torque_weight",
        "1/(N.m)2",
        1e-4,
        WEIGHT,
        "Torque regularisation",
    );
    pub const WRENCH_WEIGHT: Real = real(
        "wbc.wrench_weight",
        "1/N2",
        1e-5,
        WEIGHT,
        "Contact wrench regularisation",
    );
    pub const CONTACT_VELOCITY_GAIN: Real = real(
        "wbc.contact_velocity_gain",
        "1/s",
        2.0,
        closed(0.0, 100.0),
        "Baumgarte gain of the rigid contacts",
    );
    pub const FALLBACK_DAMPING: Real = real(
        "wbc.fallback_damping",
        "N.m.s/rad",
        2.0,
        closed(0.0, 100.0),
        "Joint damping of the QP fallback",
    );
    pub const FALLBACK_BLEND_TIME: Real = real(
        "wbc.fallback_blend_time",
        "s",
        0.2,
        closed(0.001, 10.0),
        "Blend from the last torques to damping",
    );
    pub const SOLVER_MAX_ITERATIONS: Integer = Integer {
        name: "wbc.solver_max_iterations",
        default: 50,
        min: 1,
        max: 1000,
        description: "Clarabel iteration limit",
    };
    pub const SOLVER: Choice = Choice {
        name: "wbc.solver",
        default: 0,
        items: &[
            (
                "active_set",
                "Dense Goldfarb-Idnani active set, warm-started from the previous tick",
            ),
            ("clarabel", "Clarabel interior point (the reference)"),
        ],
        description: "Whole-body QP solver",
    };
}

/// `[posture]`: the initial (crouched) posture, solved by IK at start-up.
pub mod posture {
    use super::*;
    const ARM: Range = closed(-2.0, 2.0);
    pub const COM_HEIGHT: Real = real(
        "posture.com_height",
        "m",
        0.53,
        closed(0.35, 0.62),
        "CoM height above the ground of the crouched posture (also the LIPM height)",
    );
    pub const COM_X_IN_SOLE: Real = real(
        "posture.com_x_in_sole",
        "m",
        0.0265,
        closed(-0.04, 0.04),
        "CoM ahead of the sole frame (support centre)",
    );
    pub const SHOULDER_PITCH: Real = real(
        "posture.shoulder_pitch",
        "rad",
        0.0,
        ARM,
        "Shoulder pitch, both arms",
    );
    pub const SHOULDER_ROLL: Real = real(
        "posture.shoulder_roll",
        "rad",
        0.25,
        ARM,
        "Shoulder roll, both arms",
    );
    pub const ELBOW: Real = real("posture.elbow", "rad", 0.5, ARM, "Elbow, both arms");
}

/// `[fault]`.
pub mod fault {
    use super::*;
    pub const MIN_NORMAL_FORCE: Real = real(
        "fault.min_normal_force",
        "N",
        20.0,
        closed(0.1, 1000.0),
        "Total normal force below which the measured ZMP is invalid",
    );
}

/// Parameters of the FMU only (not in the controller's configuration).
pub mod fmu {
    use super::*;
    pub const SIMULATOR_TIMEOUT: Real = real(
        "simulator_timeout",
        "s",
        5.0,
        closed(0.001, 3600.0),
        "Longest wait for the simulator node's answer (per tick and for the reset); then the step is discarded and the simulation terminated",
    );
}

/// The FMU's bundled simulator node (`simulator.launch`, fmu/README.md); FMU only.
pub mod simulator {
    use super::*;
    /// Range of a push force component [N].
    pub const FORCE_RANGE: Range = closed(-1000.0, 1000.0);
    /// Range of a push start or duration [s].
    pub const TIME_RANGE: Range = closed(0.0, 1.0e6);
    pub const LAUNCH: Choice = Choice {
        name: "simulator.launch",
        default: 2,
        items: &[
            (
                "external",
                "A node started by someone else on lcm.url / lcm.prefix",
            ),
            (
                "bundled",
                "The FMU's resources/icub-dynamics, started and stopped by the FMU",
            ),
            (
                "auto",
                "The node on lcm.url / lcm.prefix if one answers within 1.2 s, else bundled",
            ),
        ],
        description: "Simulator node: external, bundled (own free port and prefix) or auto",
    };
    pub const MODE: Choice = Choice {
        name: "simulator.mode",
        default: 0,
        items: &[
            ("lockstep", "One physics step per controller answer"),
            (
                "realtime",
                "One physics step per millisecond of wall time, newest command held",
            ),
        ],
        description: "Bundled simulator: lockstep or realtime",
    };
    pub const FRICTION: Real = real(
        "simulator.friction",
        "1",
        1.0,
        closed(0.01, 10.0),
        "Bundled simulator: ground-sole sliding friction coefficient (the controller assumes 0.3)",
    );
    /// Start of the paper's experiment 1 push [s]: touch-down of step 4 (3.961 s, default gait)
    /// + 0.4 s (phase 0.5), as `make experiments`.
    pub const EXPERIMENT1_PUSH_START: f64 = 4.361;
    pub const PUSH1_LINK: Text = Text {
        name: "simulator.push1.link",
        default: Some("root_link"),
        rule: TextRule::Any,
        description: "Bundled simulator: link of push 1 (at its frame origin; root_link = pelvis)",
    };
    pub const PUSH1_FORCE_X: Real = real(
        "simulator.push1.force_x",
        "N",
        0.0,
        FORCE_RANGE,
        "Bundled simulator: push 1 force x, world frame",
    );
    pub const PUSH1_FORCE_Y: Real = real(
        "simulator.push1.force_y",
        "N",
        50.0,
        FORCE_RANGE,
        "Bundled simulator: push 1 force y, world frame",
    );
    pub const PUSH1_FORCE_Z: Real = real(
        "simulator.push1.force_z",
        "N",
        0.0,
        FORCE_RANGE,
        "Bundled simulator: push 1 force z, world frame",
    );
    pub const PUSH1_START: Real = real(
        "simulator.push1.start",
        "s",
        EXPERIMENT1_PUSH_START,
        TIME_RANGE,
        "Bundled simulator: start of push 1, simulation time",
    );
    pub const PUSH1_DURATION: Real = real(
        "simulator.push1.duration",
        "s",
        0.1,
        TIME_RANGE,
        "Bundled simulator: duration of push 1 (0 = no push)",
    );
    pub const PUSH2_LINK: Text = Text {
        name: "simulator.push2.link",
        default: Some("root_link"),
        rule: TextRule::Any,
        description: "Bundled simulator: link of push 2 (at its frame origin; root_link = pelvis)",
    };
    pub const PUSH2_FORCE_X: Real = real(
        "simulator.push2.force_x",
        "N",
        0.0,
        FORCE_RANGE,
        "Bundled simulator: push 2 force x, world frame",
    );
    pub const PUSH2_FORCE_Y: Real = real(
        "simulator.push2.force_y",
        "N",
        0.0,
        FORCE_RANGE,
        "Bundled simulator: push 2 force y, world frame",
    );
    pub const PUSH2_FORCE_Z: Real = real(
        "simulator.push2.force_z",
        "N",
        0.0,
        FORCE_RANGE,
        "Bundled simulator: push 2 force z, world frame",
    );
    pub const PUSH2_START: Real = real(
        "simulator.push2.start",
        "s",
        0.0,
        TIME_RANGE,
        "Bundled simulator: start of push 2, simulation time",
    );
    pub const PUSH2_DURATION: Real = real(
        "simulator.push2.duration",
        "s",
        0.0,
        TIME_RANGE,
        "Bundled simulator: duration of push 2 (0 = no push)",
    );
    pub const PUSH3_LINK: Text = Text {
        name: "simulator.push3.link",
        default: Some("root_link"),
        rule: TextRule::Any,
        description: "Bundled simulator: link of push 3 (at its frame origin; root_link = pelvis)",
    };
    pub const PUSH3_FORCE_X: Real = real(
        "simulator.push3.force_x",
        "N",
        0.0,
        FORCE_RANGE,
        "Bundled simulator: push 3 force x, world frame",
    );
    pub const PUSH3_FORCE_Y: Real = real(
        "simulator.push3.force_y",
        "N",
        0.0,
        FORCE_RANGE,
        "Bundled simulator: push 3 force y, world frame",
    );
    pub const PUSH3_FORCE_Z: Real = real(
        "simulator.push3.force_z",
        "N",
        0.0,
        FORCE_RANGE,
        "Bundled simulator: push 3 force z, world frame",
    );
    pub const PUSH3_START: Real = real(
        "simulator.push3.start",
        "s",
        0.0,
        TIME_RANGE,
        "Bundled simulator: start of push 3, simulation time",
    );
    pub const PUSH3_DURATION: Real = real(
        "simulator.push3.duration",
        "s",
        0.0,
        TIME_RANGE,
        "Bundled simulator: duration of push 3 (0 = no push)",
    );
}

/// Every parameter, in the order of `default.toml` (sections in order, FMU-only ones last).
pub static PARAMETERS: &[Parameter] = &[
    Parameter::Real(&top::CONTROL_PERIOD),
    Parameter::Text(&top::URDF),
    Parameter::Text(&lcm::URL),
    Parameter::Text(&lcm::PREFIX),
    Parameter::Real(&lcm::RESEND_INTERVAL),
    Parameter::Integer(&lcm::TELEMETRY_INTERVAL),
    Parameter::Real(&gait::STEP_LENGTH),
    Parameter::Real(&gait::STEP_WIDTH),
    Parameter::Real(&gait::STEP_DURATION),
    Parameter::Real(&gait::DOUBLE_SUPPORT_SHARE),
    Parameter::Real(&gait::STEP_HEIGHT),
    Parameter::Real(&gait::SWING_LANDING_VELOCITY),
    Parameter::Real(&gait::INITIAL_TRANSFER_DURATION),
    Parameter::Real(&gait::FINAL_TRANSFER_DURATION),
    Parameter::Real(&gait::ZMP_HEEL_X),
    Parameter::Real(&gait::ZMP_TOE_X),
    Parameter::Integer(&gait::NUM_STEPS),
    Parameter::Choice(&gait::PATH),
    Parameter::Real(&gait::CIRCLE_RADIUS),
    Parameter::Boolean(&gait::TURN_LEFT),
    Parameter::Boolean(&adaptation::ENABLED),
    Parameter::Real(&adaptation::WEIGHT_FOOTSTEP),
    Parameter::Real(&adaptation::WEIGHT_DCM_OFFSET),
    Parameter::Real(&adaptation::WEIGHT_SIGMA),
    Parameter::Real(&adaptation::TIMING_TOLERANCE),
    Parameter::Real(&adaptation::MIN_REMAINING_TIME),
    Parameter::Real(&adaptation::PUSH_THRESHOLD),
    Parameter::Integer(&adaptation::PUSH_DETECTION_CYCLES),
    Parameter::Real(&adaptation::DCM_REPLAN_MAX_ZMP_SHIFT),
    Parameter::Real(&adaptation::REGION_FRONT),
    Parameter::Real(&adaptation::REGION_BACK),
    Parameter::Real(&adaptation::REGION_OUTWARD),
    Parameter::Real(&adaptation::REGION_INWARD),
    Parameter::Real(&adaptation::MIN_DOUBLE_SUPPORT),
    Parameter::Real(&adaptation::SUPPORT_HALF_WIDTH),
    Parameter::Real(&adaptation::MAX_SWING_SPEED),
    Parameter::Real(&gains::K_DCM),
    Parameter::Real(&gains::K_ZMP),
    Parameter::Real(&gains::K_COM),
    Parameter::Real(&gains::ZMP_OFFSET_LIMIT),
    Parameter::Real(&gains::COM_KP_Z),
    Parameter::Real(&gains::COM_KD_Z),
    Parameter::Real(&gains::COM_KP_XY),
    Parameter::Real(&gains::COM_KD_XY),
    Parameter::Real(&gains::SWING_KP),
    Parameter::Real(&gains::SWING_KD),
    Parameter::Real(&gains::TORSO_KP),
    Parameter::Real(&gains::TORSO_KD),
    Parameter::Real(&gains::POSTURE_KP),
    Parameter::Real(&gains::POSTURE_KD),
    Parameter::Real(&wbc::MU),
    Parameter::Real(&wbc::COP_MARGIN),
    Parameter::Real(&wbc::TORSIONAL_FRICTION),
    Parameter::Real(&wbc::MAX_NORMAL_FORCE),
    Parameter::Real(&wbc::LANDING_LOAD_SHARE),
    Parameter::Real(&wbc::COM_WEIGHT),
    Parameter::Real(&wbc::SWING_WEIGHT),
    Parameter::Real(&wbc::TORSO_WEIGHT),
    Parameter::Real(&wbc::POSTURE_WEIGHT),
    Parameter::Real(&wbc::TORQUE_WEIGHT),
    Parameter::Real(&wbc::WRENCH_WEIGHT),
    Parameter::Real(&wbc::CONTACT_VELOCITY_GAIN),
    Parameter::Real(&wbc::FALLBACK_DAMPING),
    Parameter::Real(&wbc::FALLBACK_BLEND_TIME),
    Parameter::Integer(&wbc::SOLVER_MAX_ITERATIONS),
    Parameter::Choice(&wbc::SOLVER),
    Parameter::Real(&posture::COM_HEIGHT),
    Parameter::Real(&posture::COM_X_IN_SOLE),
    Parameter::Real(&posture::SHOULDER_PITCH),
    Parameter::Real(&posture::SHOULDER_ROLL),
    Parameter::Real(&posture::ELBOW),
    Parameter::Real(&fault::MIN_NORMAL_FORCE),
    Parameter::Real(&fmu::SIMULATOR_TIMEOUT),
    Parameter::Choice(&simulator::LAUNCH),
    Parameter::Choice(&simulator::MODE),
    Parameter::Real(&simulator::FRICTION),
    Parameter::Text(&simulator::PUSH1_LINK),
    Parameter::Real(&simulator::PUSH1_FORCE_X),
    Parameter::Real(&simulator::PUSH1_FORCE_Y),
    Parameter::Real(&simulator::PUSH1_FORCE_Z),
    Parameter::Real(&simulator::PUSH1_START),
    Parameter::Real(&simulator::PUSH1_DURATION),
    Parameter::Text(&simulator::PUSH2_LINK),
    Parameter::Real(&simulator::PUSH2_FORCE_X),
    Parameter::Real(&simulator::PUSH2_FORCE_Y),
    Parameter::Real(&simulator::PUSH2_FORCE_Z),
    Parameter::Real(&simulator::PUSH2_START),
    Parameter::Real(&simulator::PUSH2_DURATION),
    Parameter::Text(&simulator::PUSH3_LINK),
    Parameter::Real(&simulator::PUSH3_FORCE_X),
    Parameter::Real(&simulator::PUSH3_FORCE_Y),
    Parameter::Real(&simulator::PUSH3_FORCE_Z),
    Parameter::Real(&simulator::PUSH3_START),
    Parameter::Real(&simulator::PUSH3_DURATION),
];

/// `controller/node/config/default.toml`: every configuration parameter at its default, with
/// unit, range and description as comments.
pub fn default_toml() -> String {
    let mut s = String::from(
        "# walking-controller configuration: the shipped defaults (every key optional).\n\
         # GENERATED from the parameter table controller/parameters/src/lib.rs: do not edit;\n\
         # `cargo run -p walking_parameters --bin walking-parameters -- toml` prints it.\n\
         # Each key: [unit] range; description.\n",
    );
    let mut section = "";
    for p in PARAMETERS.iter().filter(|p| p.scope() == Scope::Config) {
        let (sec, key) = p.name().rsplit_once('.').unwrap_or(("", p.name()));
        if sec != section {
            let _ = write!(s, "\n[{sec}]\n");
            section = sec;
        }
        let unit = match p.unit() {
            "" | "1" => "-".to_owned(),
            u => u.to_owned(),
        };
        let comment = format!("[{unit}] {}; {}", p.range_text(), p.description());
        match p.default_toml() {
            Some(v) => {
                let kv = format!("{key} = {v}");
                let _ = writeln!(s, "{kv:<40} # {comment}");
            }
            None => {
                let _ = writeln!(s, "# {key} = ...  {comment}");
            }
        }
    }
    s
}

/// A Markdown table (name | unit | default | range | description) of the parameters whose
/// name satisfies `select`.
pub fn markdown_table(select: &dyn Fn(&Parameter) -> bool) -> String {
    let mut s =
        String::from("| name | unit | default | range | description |\n|---|---|---|---|---|\n");
    for p in PARAMETERS.iter().filter(|p| select(p)) {
        let default = p.default_toml().unwrap_or_else(|| "unset".to_owned());
        let unit = match p.unit() {
            "" | "1" => "–",
            u => u,
        };
        let _ = writeln!(
            s,
            "| `{}` | {unit} | {} | {} | {} |",
            p.name(),
            default.trim_matches('"'),
            p.range_text().replace('|', "\\|"),
            p.description().replace('|', "\\|")
        );
    }
    s
}

/// Begin/end markers of a generated table in a README; `BEGIN` is followed by a tag.
pub const README_BEGIN: &str = "<!-- parameter table (generated from controller/parameters): ";
pub const README_END: &str = "<!-- end of parameter table -->";

/// Replaces the generated tables of `readme` (between [`README_BEGIN`]`TAG -->` and
/// [`README_END`]) with `table(TAG)`. Err: a marker without its end.
pub fn fill_readme(readme: &str, table: &dyn Fn(&str) -> String) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = readme;
    while let Some(i) = rest.find(README_BEGIN) {
        let after = &rest[i + README_BEGIN.len()..];
        let tag_end = after
            .find("-->")
            .ok_or("a parameter-table marker has no closing -->")?;
        let tag = after[..tag_end].trim();
        let body = &after[tag_end + 3..];
        let end = body
            .find(README_END)
            .ok_or_else(|| format!("parameter table `{tag}` has no end marker"))?;
        out.push_str(&rest[..i + README_BEGIN.len() + tag_end + 3]);
        out.push('\n');
        out.push_str(&table(tag));
        rest = &body[end..];
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn names_unique_defaults_in_range_and_descriptions_present() {
        let mut seen = HashSet::new();
        for p in PARAMETERS {
            assert!(seen.insert(p.name()), "duplicate {}", p.name());
            assert!(!p.description().is_empty(), "{}", p.name());
            match p {
                Parameter::Real(r) => {
                    r.check(r.default).unwrap();
                    assert!(
                        r.range.declared_min().is_some() && r.range.declared_max().is_some(),
                        "{}: bounded",
                        r.name
                    );
                    if r.range.has_exclusive_bound() {
                        assert!(
                            r.description.contains("exclusive"),
                            "{}: say exclusive",
                            r.name
                        );
                    }
                }
                Parameter::Integer(i) => i.check(i64::from(i.default)).unwrap(),
                Parameter::Text(t) => {
                    if let Some(d) = t.default {
                        t.check(d).unwrap()
                    }
                }
                Parameter::Choice(c) => assert!(c.default < c.items.len()),
                Parameter::Boolean(_) => {}
            }
        }
    }

    #[test]
    fn declared_bounds_are_the_extreme_accepted_values() {
        for p in PARAMETERS {
            if let Parameter::Real(r) = p {
                let (lo, hi) = (
                    r.range.declared_min().unwrap(),
                    r.range.declared_max().unwrap(),
                );
                assert!(r.check(lo).is_ok() && r.check(hi).is_ok(), "{}", r.name);
                let below = -next_up(-lo);
                let above = next_up(hi);
                assert!(
                    r.check(below).is_err() && r.check(above).is_err(),
                    "{}",
                    r.name
                );
            }
        }
        assert_eq!(gains::K_DCM.range.declared_min(), Some(1.0000000000000002));
        assert!(gains::K_DCM
            .check(1.0)
            .unwrap_err()
            .to_string()
            .starts_with("gains.k_dcm must be in (1, 10]"));
        assert!(top::CONTROL_PERIOD.check(f64::NAN).is_err());
    }

    #[test]
    fn readme_tables_are_replaced() {
        let doc = format!("a\n{README_BEGIN}x -->\nold\n{README_END}\nb\n");
        let new = fill_readme(&doc, &|tag| format!("T({tag})\n")).unwrap();
        assert_eq!(
            new,
            format!("a\n{README_BEGIN}x -->\nT(x)\n{README_END}\nb\n")
        );
        assert!(fill_readme(&format!("{README_BEGIN}x -->\n"), &|_| String::new()).is_err());
    }
}
