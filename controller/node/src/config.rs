//! Configuration of the walking controller: one TOML file, every key optional.
//!
//! Every key, its unit, default (the shipped value), range and meaning are in the one parameter
//! table, [`walking_parameters::PARAMETERS`] (crate `controller/parameters`): `Default` takes
//! its values from there, [`ControllerConfig::validate`] its ranges, `config/default.toml` and
//! the table of `controller/node/README.md` are generated from it (both checked by tests).
//! The ranges are chosen so that each parameter is valid anywhere in its range with the others
//! anywhere in theirs: validation is the table, with no rule across parameters.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;
use walking_parameters::{
    adaptation as pa, fault as pf, gains as pk, gait as pg, lcm as pl, posture as pp, top,
    wbc as pw, Boolean, Choice, Integer, Invalid, Real, Text,
};

/// Errors of configuration loading and validation; each names the key or file.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file '{path}': {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// TOML syntax or unknown/mistyped key.
    #[error("invalid controller config: {0}")]
    Parse(String),
    /// A value is out of its table range (names the parameter).
    #[error(transparent)]
    Invalid(#[from] Invalid),
    /// [`ControllerConfig::set`]: no such parameter, or a value of another type.
    #[error("parameter `{name}`: {reason}")]
    Set { name: String, reason: String },
}

/// A typed parameter value ([`ControllerConfig::set`]).
#[derive(Debug, Clone, PartialEq)]
pub enum ParameterValue {
    Real(f64),
    Integer(i64),
    Boolean(bool),
    /// Text, a path, or the item name of a choice (`gait.path = "circle"`).
    Text(String),
}

/// LCM network settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LcmConfig {
    /// `lcm.url`.
    pub url: String,
    /// `lcm.prefix`.
    pub prefix: String,
    /// `lcm.resend_interval` [s, wall].
    pub resend_interval: f64,
    /// `lcm.telemetry_interval` [ticks].
    pub telemetry_interval: usize,
}

impl Default for LcmConfig {
    fn default() -> Self {
        Self {
            url: pl::URL.default.unwrap_or_default().to_owned(),
            prefix: pl::PREFIX.default.unwrap_or_default().to_owned(),
            resend_interval: pl::RESEND_INTERVAL.default,
            telemetry_interval: pl::TELEMETRY_INTERVAL.default.unsigned_abs() as usize,
        }
    }
}

/// `gait.path`: the walking path (items of `walking_parameters::gait::PATH`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PathType {
    /// Straight ahead (the initial heading).
    Straight,
    /// Circle of radius `gait.circle_radius`, turning as `gait.turn_left`.
    Circle,
}

/// A configuration enum whose values are the items of a table [`Choice`], in its order.
pub trait ChoiceValue: Copy + Sized + 'static {
    /// Every value, in the order of the table entry's items.
    const ALL: &'static [Self];
    /// The table entry.
    const ENTRY: &'static Choice;

    /// The item name (e.g. `straight`).
    fn name(self) -> &'static str {
        let i = Self::ALL
            .iter()
            .position(|v| v.same(self))
            .unwrap_or_default();
        Self::ENTRY.items.get(i).map_or("", |item| item.0)
    }

    /// The value of the item named `s`.
    fn from_name(s: &str) -> Option<Self> {
        let i = Self::ENTRY.items.iter().position(|item| item.0 == s)?;
        Self::ALL.get(i).copied()
    }

    /// The table default.
    fn table_default() -> Self {
        Self::ALL[Self::ENTRY.default.min(Self::ALL.len() - 1)]
    }

    /// Same value (enums here derive `PartialEq`).
    fn same(self, other: Self) -> bool;
}

impl ChoiceValue for PathType {
    const ALL: &'static [Self] = &[PathType::Straight, PathType::Circle];
    const ENTRY: &'static Choice = &pg::PATH;
    fn same(self, other: Self) -> bool {
        self == other
    }
}

/// A choice field seen through its item names ([`Field::Choice`]).
pub trait ChoiceField {
    /// The current item name.
    fn item(&self) -> &'static str;
    /// Sets the value to item `s`; false when `s` is not an item.
    fn set_item(&mut self, s: &str) -> bool;
}

impl<T: ChoiceValue> ChoiceField for T {
    fn item(&self) -> &'static str {
        self.name()
    }
    fn set_item(&mut self, s: &str) -> bool {
        T::from_name(s).map(|v| *self = v).is_some()
    }
}

/// `[gait]` (table entries `gait.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaitConfig {
    pub step_length: f64,
    pub step_width: f64,
    pub step_duration: f64,
    pub double_support_share: f64,
    pub step_height: f64,
    pub swing_landing_velocity: f64,
    pub initial_transfer_duration: f64,
    pub final_transfer_duration: f64,
    pub zmp_heel_x: f64,
    pub zmp_toe_x: f64,
    pub num_steps: usize,
    pub path: PathType,
    pub circle_radius: f64,
    pub turn_left: bool,
}

impl Default for GaitConfig {
    fn default() -> Self {
        Self {
            step_length: pg::STEP_LENGTH.default,
            step_width: pg::STEP_WIDTH.default,
            step_duration: pg::STEP_DURATION.default,
            double_support_share: pg::DOUBLE_SUPPORT_SHARE.default,
            step_height: pg::STEP_HEIGHT.default,
            swing_landing_velocity: pg::SWING_LANDING_VELOCITY.default,
            initial_transfer_duration: pg::INITIAL_TRANSFER_DURATION.default,
            final_transfer_duration: pg::FINAL_TRANSFER_DURATION.default,
            zmp_heel_x: pg::ZMP_HEEL_X.default,
            zmp_toe_x: pg::ZMP_TOE_X.default,
            num_steps: pg::NUM_STEPS.default.unsigned_abs() as usize,
            path: PathType::table_default(),
            circle_radius: pg::CIRCLE_RADIUS.default,
            turn_left: pg::TURN_LEFT.default,
        }
    }
}

/// `[adaptation]`: step adaptation and push detection (table entries `adaptation.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdaptationConfig {
    pub enabled: bool,
    pub weight_footstep: f64,
    pub weight_dcm_offset: f64,
    pub weight_sigma: f64,
    pub timing_tolerance: f64,
    pub min_remaining_time: f64,
    pub push_threshold: f64,
    pub push_detection_cycles: u32,
    pub dcm_replan_max_zmp_shift: f64,
    pub region_front: f64,
    pub region_back: f64,
    pub region_outward: f64,
    pub region_inward: f64,
    pub min_double_support: f64,
    pub support_half_width: f64,
    pub max_swing_speed: f64,
}

impl Default for AdaptationConfig {
    fn default() -> Self {
        Self {
            enabled: pa::ENABLED.default,
            weight_footstep: pa::WEIGHT_FOOTSTEP.default,
            weight_dcm_offset: pa::WEIGHT_DCM_OFFSET.default,
            weight_sigma: pa::WEIGHT_SIGMA.default,
            timing_tolerance: pa::TIMING_TOLERANCE.default,
            min_remaining_time: pa::MIN_REMAINING_TIME.default,
            push_threshold: pa::PUSH_THRESHOLD.default,
            push_detection_cycles: pa::PUSH_DETECTION_CYCLES.default.unsigned_abs(),
            dcm_replan_max_zmp_shift: pa::DCM_REPLAN_MAX_ZMP_SHIFT.default,
            region_front: pa::REGION_FRONT.default,
            region_back: pa::REGION_BACK.default,
            region_outward: pa::REGION_OUTWARD.default,
            region_inward: pa::REGION_INWARD.default,
            min_double_support: pa::MIN_DOUBLE_SUPPORT.default,
            support_half_width: pa::SUPPORT_HALF_WIDTH.default,
            max_swing_speed: pa::MAX_SWING_SPEED.default,
        }
    }
}

/// `[gains]`: simplified-model and whole-body gains (table entries `gains.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GainsConfig {
    pub k_dcm: f64,
    pub k_zmp: f64,
    pub k_com: f64,
    pub zmp_offset_limit: f64,
    pub com_kp_z: f64,
    pub com_kd_z: f64,
    pub com_kp_xy: f64,
    pub com_kd_xy: f64,
    pub swing_kp: f64,
    pub swing_kd: f64,
    pub torso_kp: f64,
    pub torso_kd: f64,
    pub posture_kp: f64,
    pub posture_kd: f64,
}

impl Default for GainsConfig {
    fn default() -> Self {
        Self {
            k_dcm: pk::K_DCM.default,
            k_zmp: pk::K_ZMP.default,
            k_com: pk::K_COM.default,
            zmp_offset_limit: pk::ZMP_OFFSET_LIMIT.default,
            com_kp_z: pk::COM_KP_Z.default,
            com_kd_z: pk::COM_KD_Z.default,
            com_kp_xy: pk::COM_KP_XY.default,
            com_kd_xy: pk::COM_KD_XY.default,
            swing_kp: pk::SWING_KP.default,
            swing_kd: pk::SWING_KD.default,
            torso_kp: pk::TORSO_KP.default,
            torso_kd: pk::TORSO_KD.default,
            posture_kp: pk::POSTURE_KP.default,
            posture_kd: pk::POSTURE_KD.default,
        }
    }
}

/// `[wbc]`: whole-body QP settings (table entries `wbc.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WbcConfig {
    pub mu: f64,
    pub cop_margin: f64,
    pub torsional_friction: f64,
    pub max_normal_force: f64,
    pub landing_load_share: f64,
    pub com_weight: f64,
    pub swing_weight: f64,
    pub torso_weight: f64,
    pub posture_weight: f64,
    pub torque_weight: f64,
    pub wrench_weight: f64,
    pub contact_velocity_gain: f64,
    pub fallback_damping: f64,
    pub fallback_blend_time: f64,
    pub solver_max_iterations: u32,
    pub solver: WbcSolverChoice,
}

/// `wbc.solver`: the whole-body QP solver (items of `walking_parameters::wbc::SOLVER`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WbcSolverChoice {
    /// Dense Goldfarb–Idnani active set, warm-started (the shipped solver).
    ActiveSet,
    /// clarabel interior point (the reference).
    Clarabel,
}

impl ChoiceValue for WbcSolverChoice {
    const ALL: &'static [Self] = &[WbcSolverChoice::ActiveSet, WbcSolverChoice::Clarabel];
    const ENTRY: &'static Choice = &pw::SOLVER;
    fn same(self, other: Self) -> bool {
        self == other
    }
}

impl Default for WbcConfig {
    fn default() -> Self {
        Self {
            mu: pw::MU.default,
            cop_margin: pw::COP_MARGIN.default,
            torsional_friction: pw::TORSIONAL_FRICTION.default,
            max_normal_force: pw::MAX_NORMAL_FORCE.default,
            landing_load_share: pw::LANDING_LOAD_SHARE.default,
            com_weight: pw::COM_WEIGHT.default,
            swing_weight: pw::SWING_WEIGHT.default,
            torso_weight: pw::TORSO_WEIGHT.default,
            posture_weight: pw::POSTURE_WEIGHT.default,
            torque_weight: pw::TORQUE_WEIGHT.default,
            wrench_weight: pw::WRENCH_WEIGHT.default,
            contact_velocity_gain: pw::CONTACT_VELOCITY_GAIN.default,
            fallback_damping: pw::FALLBACK_DAMPING.default,
            fallback_blend_time: pw::FALLBACK_BLEND_TIME.default,
            solver_max_iterations: pw::SOLVER_MAX_ITERATIONS.default.unsigned_abs(),
            solver: WbcSolverChoice::table_default(),
        }
    }
}

/// `[posture]`: the initial (crouched) posture, solved by IK at start-up (table `posture.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PostureConfig {
    pub com_height: f64,
    pub com_x_in_sole: f64,
    pub shoulder_pitch: f64,
    pub shoulder_roll: f64,
    pub elbow: f64,
}

impl Default for PostureConfig {
    fn default() -> Self {
        Self {
            com_height: pp::COM_HEIGHT.default,
            com_x_in_sole: pp::COM_X_IN_SOLE.default,
            shoulder_pitch: pp::SHOULDER_PITCH.default,
            shoulder_roll: pp::SHOULDER_ROLL.default,
            elbow: pp::ELBOW.default,
        }
    }
}

/// `[fault]`: fault handling thresholds (table `fault.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FaultConfig {
    pub min_normal_force: f64,
}

impl Default for FaultConfig {
    fn default() -> Self {
        Self {
            min_normal_force: pf::MIN_NORMAL_FORCE.default,
        }
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    pub control_period: f64,
    pub urdf: Option<PathBuf>,
    pub lcm: LcmConfig,
    pub gait: GaitConfig,
    pub adaptation: AdaptationConfig,
    pub gains: GainsConfig,
    pub wbc: WbcConfig,
    pub posture: PostureConfig,
    pub fault: FaultConfig,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            control_period: top::CONTROL_PERIOD.default,
            urdf: top::URDF.default.map(PathBuf::from),
            lcm: LcmConfig::default(),
            gait: GaitConfig::default(),
            adaptation: AdaptationConfig::default(),
            gains: GainsConfig::default(),
            wbc: WbcConfig::default(),
            posture: PostureConfig::default(),
            fault: FaultConfig::default(),
        }
    }
}

/// A configuration field with its table entry.
pub enum Field<'a> {
    Real(&'a mut f64, &'static Real),
    Count(&'a mut u32, &'static Integer),
    Size(&'a mut usize, &'static Integer),
    Boolean(&'a mut bool, &'static Boolean),
    Text(&'a mut String, &'static Text),
    Path(&'a mut Option<PathBuf>, &'static Text),
    Choice(&'a mut dyn ChoiceField, &'static Choice),
}

impl Field<'_> {
    /// Name of the table entry.
    pub fn name(&self) -> &'static str {
        match self {
            Field::Real(_, p) => p.name,
            Field::Count(_, p) | Field::Size(_, p) => p.name,
            Field::Boolean(_, p) => p.name,
            Field::Text(_, p) | Field::Path(_, p) => p.name,
            Field::Choice(_, p) => p.name,
        }
    }

    /// Checks the field's value against its table entry.
    fn check(&self) -> Result<(), Invalid> {
        match self {
            Field::Real(v, p) => p.check(**v),
            Field::Count(v, p) => p.check(i64::from(**v)),
            Field::Size(v, p) => p.check(i64::try_from(**v).unwrap_or(i64::MAX)),
            Field::Text(v, p) => p.check(v),
            Field::Boolean(..) | Field::Path(..) | Field::Choice(..) => Ok(()),
        }
    }

    /// Assigns `value` (type checked; the range is checked by `validate`).
    fn assign(self, value: ParameterValue) -> Result<(), String> {
        use ParameterValue as V;
        match (self, value) {
            (Field::Real(f, _), V::Real(x)) => *f = x,
            (Field::Real(f, _), V::Integer(i)) => *f = i as f64,
            (Field::Count(f, p), V::Integer(i)) => {
                *f = u32::try_from(i).map_err(|_| format!("{i} is not in {}..={}", p.min, p.max))?
            }
            (Field::Size(f, p), V::Integer(i)) => {
                *f = usize::try_from(i)
                    .map_err(|_| format!("{i} is not in {}..={}", p.min, p.max))?
            }
            (Field::Boolean(f, _), V::Boolean(b)) => *f = b,
            (Field::Text(f, _), V::Text(s)) => *f = s,
            (Field::Path(f, _), V::Text(s)) => *f = (!s.is_empty()).then(|| PathBuf::from(s)),
            (Field::Choice(f, p), V::Text(s)) => {
                if !f.set_item(&s) {
                    let items: Vec<&str> = p.items.iter().map(|i| i.0).collect();
                    return Err(format!("'{s}' is not one of {}", items.join(", ")));
                }
            }
            (_, v) => return Err(format!("a value of another type ({v:?})")),
        }
        Ok(())
    }
}

impl ControllerConfig {
    /// Every field with its table entry, in table order.
    pub fn fields(&mut self) -> Vec<Field<'_>> {
        let (g, a, k, w, p) = (
            &mut self.gait,
            &mut self.adaptation,
            &mut self.gains,
            &mut self.wbc,
            &mut self.posture,
        );
        vec![
            Field::Real(&mut self.control_period, &top::CONTROL_PERIOD),
            Field::Path(&mut self.urdf, &top::URDF),
            Field::Text(&mut self.lcm.url, &pl::URL),
            Field::Text(&mut self.lcm.prefix, &pl::PREFIX),
            Field::Real(&mut self.lcm.resend_interval, &pl::RESEND_INTERVAL),
            Field::Size(&mut self.lcm.telemetry_interval, &pl::TELEMETRY_INTERVAL),
            Field::Real(&mut g.step_length, &pg::STEP_LENGTH),
            Field::Real(&mut g.step_width, &pg::STEP_WIDTH),
            Field::Real(&mut g.step_duration, &pg::STEP_DURATION),
            Field::Real(&mut g.double_support_share, &pg::DOUBLE_SUPPORT_SHARE),
            Field::Real(&mut g.step_height, &pg::STEP_HEIGHT),
            Field::Real(&mut g.swing_landing_velocity, &pg::SWING_LANDING_VELOCITY),
            Field::Real(
                &mut g.initial_transfer_duration,
                &pg::INITIAL_TRANSFER_DURATION,
            ),
            Field::Real(&mut g.final_transfer_duration, &pg::FINAL_TRANSFER_DURATION),
            Field::Real(&mut g.zmp_heel_x, &pg::ZMP_HEEL_X),
            Field::Real(&mut g.zmp_toe_x, &pg::ZMP_TOE_X),
            Field::Size(&mut g.num_steps, &pg::NUM_STEPS),
            Field::Choice(&mut g.path, &pg::PATH),
            Field::Real(&mut g.circle_radius, &pg::CIRCLE_RADIUS),
            Field::Boolean(&mut g.turn_left, &pg::TURN_LEFT),
            Field::Boolean(&mut a.enabled, &pa::ENABLED),
            Field::Real(&mut a.weight_footstep, &pa::WEIGHT_FOOTSTEP),
            Field::Real(&mut a.weight_dcm_offset, &pa::WEIGHT_DCM_OFFSET),
            Field::Real(&mut a.weight_sigma, &pa::WEIGHT_SIGMA),
            Field::Real(&mut a.timing_tolerance, &pa::TIMING_TOLERANCE),
            Field::Real(&mut a.min_remaining_time, &pa::MIN_REMAINING_TIME),
            Field::Real(&mut a.push_threshold, &pa::PUSH_THRESHOLD),
            Field::Count(&mut a.push_detection_cycles, &pa::PUSH_DETECTION_CYCLES),
            Field::Real(
                &mut a.dcm_replan_max_zmp_shift,
                &pa::DCM_REPLAN_MAX_ZMP_SHIFT,
            ),
            Field::Real(&mut a.region_front, &pa::REGION_FRONT),
            Field::Real(&mut a.region_back, &pa::REGION_BACK),
            Field::Real(&mut a.region_outward, &pa::REGION_OUTWARD),
            Field::Real(&mut a.region_inward, &pa::REGION_INWARD),
            Field::Real(&mut a.min_double_support, &pa::MIN_DOUBLE_SUPPORT),
            Field::Real(&mut a.support_half_width, &pa::SUPPORT_HALF_WIDTH),
            Field::Real(&mut a.max_swing_speed, &pa::MAX_SWING_SPEED),
            Field::Real(&mut k.k_dcm, &pk::K_DCM),
            Field::Real(&mut k.k_zmp, &pk::K_ZMP),
            Field::Real(&mut k.k_com, &pk::K_COM),
            Field::Real(&mut k.zmp_offset_limit, &pk::ZMP_OFFSET_LIMIT),
            Field::Real(&mut k.com_kp_z, &pk::COM_KP_Z),
            Field::Real(&mut k.com_kd_z, &pk::COM_KD_Z),
            Field::Real(&mut k.com_kp_xy, &pk::COM_KP_XY),
            Field::Real(&mut k.com_kd_xy, &pk::COM_KD_XY),
            Field::Real(&mut k.swing_kp, &pk::SWING_KP),
            Field::Real(&mut k.swing_kd, &pk::SWING_KD),
            Field::Real(&mut k.torso_kp, &pk::TORSO_KP),
            Field::Real(&mut k.torso_kd, &pk::TORSO_KD),
            Field::Real(&mut k.posture_kp, &pk::POSTURE_KP),
            Field::Real(&mut k.posture_kd, &pk::POSTURE_KD),
            Field::Real(&mut w.mu, &pw::MU),
            Field::Real(&mut w.cop_margin, &pw::COP_MARGIN),
            Field::Real(&mut w.torsional_friction, &pw::TORSIONAL_FRICTION),
            Field::Real(&mut w.max_normal_force, &pw::MAX_NORMAL_FORCE),
            Field::Real(&mut w.landing_load_share, &pw::LANDING_LOAD_SHARE),
            Field::Real(&mut w.com_weight, &pw::COM_WEIGHT),
            Field::Real(&mut w.swing_weight, &pw::SWING_WEIGHT),
            Field::Real(&mut w.torso_weight, &pw::TORSO_WEIGHT),
            Field::Real(&mut w.posture_weight, &pw::POSTURE_WEIGHT),
            Field::Real(&mut w.torque_weight, &pw::TORQUE_WEIGHT),
            Field::Real(&mut w.wrench_weight, &pw::WRENCH_WEIGHT),
            Field::Real(&mut w.contact_velocity_gain, &pw::CONTACT_VELOCITY_GAIN),
            Field::Real(&mut w.fallback_damping, &pw::FALLBACK_DAMPING),
            Field::Real(&mut w.fallback_blend_time, &pw::FALLBACK_BLEND_TIME),
            Field::Count(&mut w.solver_max_iterations, &pw::SOLVER_MAX_ITERATIONS),
            Field::Choice(&mut w.solver, &pw::SOLVER),
            Field::Real(&mut p.com_height, &pp::COM_HEIGHT),
            Field::Real(&mut p.com_x_in_sole, &pp::COM_X_IN_SOLE),
            Field::Real(&mut p.shoulder_pitch, &pp::SHOULDER_PITCH),
            Field::Real(&mut p.shoulder_roll, &pp::SHOULDER_ROLL),
            Field::Real(&mut p.elbow, &pp::ELBOW),
            Field::Real(&mut self.fault.min_normal_force, &pf::MIN_NORMAL_FORCE),
        ]
    }

    /// Sets the parameter `name` (its table name, e.g. `gait.step_length`) to `value`, typed:
    /// the way the FMU builds its configuration. The range is checked by [`Self::validate`].
    pub fn set(&mut self, name: &str, value: ParameterValue) -> Result<(), ConfigError> {
        let field = self
            .fields()
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| ConfigError::Set {
                name: name.to_owned(),
                reason: "not a configuration parameter".to_owned(),
            })?;
        field.assign(value).map_err(|reason| ConfigError::Set {
            name: name.to_owned(),
            reason,
        })
    }

    /// Parses and validates a TOML document.
    pub fn from_toml_str(s: &str) -> Result<Self, ConfigError> {
        let c: Self = toml::from_str(s).map_err(|e| ConfigError::Parse(e.to_string()))?;
        c.validate()?;
        Ok(c)
    }

    /// Reads, parses and validates a TOML file.
    pub fn from_toml_file(p: &Path) -> Result<Self, ConfigError> {
        let s = std::fs::read_to_string(p).map_err(|source| ConfigError::Read {
            path: p.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&s).map_err(|e| match e {
            ConfigError::Parse(m) => ConfigError::Parse(format!("{}: {m}", p.display())),
            other => other,
        })
    }

    /// The configuration as TOML.
    pub fn to_toml_string(&self) -> Result<String, ConfigError> {
        toml::to_string(self).map_err(|e| ConfigError::Parse(e.to_string()))
    }

    /// Every value against its table range; the error names the first bad parameter, e.g.
    /// "gait.step_duration must be in [0.4, 10] s (got -1)".
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = self.clone();
        for f in c.fields() {
            f.check()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use walking_parameters::{Parameter, Scope, PARAMETERS};

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = ControllerConfig::default();
        c.validate().unwrap();
        let s = c.to_toml_string().unwrap();
        assert_eq!(ControllerConfig::from_toml_str(&s).unwrap(), c);
    }

    /// The fields are the table's configuration entries, one each, in table order, and hold
    /// the table's defaults.
    #[test]
    fn fields_are_the_table_and_defaults_are_its_defaults() {
        let mut c = ControllerConfig::default();
        let fields = c.fields();
        let names: Vec<&str> = fields.iter().map(|f| f.name()).collect();
        let table: Vec<&str> = PARAMETERS
            .iter()
            .filter(|p| p.scope() == Scope::Config)
            .map(|p| p.name())
            .collect();
        assert_eq!(names, table);
        for f in fields {
            let entry = walking_parameters::find(f.name()).unwrap();
            let same = match (&f, entry) {
                (Field::Real(v, _), Parameter::Real(p)) => **v == p.default,
                (Field::Count(v, _), Parameter::Integer(p)) => {
                    i64::from(**v) == i64::from(p.default)
                }
                (Field::Size(v, _), Parameter::Integer(p)) => **v as i64 == i64::from(p.default),
                (Field::Boolean(v, _), Parameter::Boolean(p)) => **v == p.default,
                (Field::Text(v, _), Parameter::Text(p)) => Some(v.as_str()) == p.default,
                (Field::Path(v, _), Parameter::Text(p)) => v.is_none() && p.default.is_none(),
                (Field::Choice(v, _), Parameter::Choice(p)) => v.item() == p.items[p.default].0,
                _ => false,
            };
            assert!(same, "{}: default differs from the table", entry.name());
        }
    }

    #[test]
    fn errors_name_the_parameter() {
        let e = ControllerConfig::from_toml_str("[gait]\nstep_duration = -1.0\n").unwrap_err();
        assert!(e.to_string().contains("gait.step_duration must be"), "{e}");
        let e = ControllerConfig::from_toml_str("[gains]\nk_dcm = 0.5\n").unwrap_err();
        assert!(e.to_string().contains("gains.k_dcm"), "{e}");
        let e = ControllerConfig::from_toml_str("[gait]\nstep_lenght = 0.1\n").unwrap_err();
        assert!(e.to_string().contains("step_lenght"), "{e}");
        let e = ControllerConfig::from_toml_str("lcm = { url = \"tcp://x\" }\n").unwrap_err();
        assert!(e.to_string().contains("lcm.url"), "{e}");
    }

    #[test]
    fn set_is_typed_and_names_the_parameter() {
        let mut c = ControllerConfig::default();
        c.set("gait.step_length", ParameterValue::Real(0.07))
            .unwrap();
        c.set("gait.num_steps", ParameterValue::Integer(4)).unwrap();
        c.set("gait.path", ParameterValue::Text("circle".into()))
            .unwrap();
        c.set("urdf", ParameterValue::Text("/x/model.urdf".into()))
            .unwrap();
        assert_eq!(
            (c.gait.step_length, c.gait.num_steps, c.gait.path),
            (0.07, 4, PathType::Circle)
        );
        assert_eq!(c.urdf.as_deref(), Some(Path::new("/x/model.urdf")));
        for (name, v) in [
            ("gait.no_such", ParameterValue::Real(1.0)),
            ("gait.num_steps", ParameterValue::Integer(-1)),
            ("gait.path", ParameterValue::Text("zigzag".into())),
            ("adaptation.enabled", ParameterValue::Real(1.0)),
        ] {
            let e = c.set(name, v).unwrap_err();
            assert!(e.to_string().contains(name), "{e}");
        }
    }

    /// Generated from the table (`walking-parameters toml`); `WC_WRITE_GENERATED=1` rewrites it.
    #[test]
    fn shipped_config_file_is_generated_from_the_table() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/config/default.toml");
        let generated = walking_parameters::default_toml();
        if std::env::var_os("WC_WRITE_GENERATED").is_some() {
            std::fs::write(path, &generated).unwrap();
        }
        let shipped = std::fs::read_to_string(path).unwrap();
        assert!(shipped == generated, "{path} is not the generated one (WC_WRITE_GENERATED=1 cargo test -p walking_controller --lib rewrites it):\n{generated}");
        assert_eq!(
            ControllerConfig::from_toml_str(&shipped).unwrap(),
            ControllerConfig::default()
        );
    }

    /// The README's parameter table is the generated one; `WC_WRITE_GENERATED=1` rewrites it.
    #[test]
    fn readme_table_is_generated_from_the_table() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/README.md");
        let readme = std::fs::read_to_string(path).unwrap();
        assert!(
            readme.contains(walking_parameters::README_BEGIN),
            "no generated table in {path}"
        );
        let table = |_: &str| walking_parameters::markdown_table(&|p| p.scope() == Scope::Config);
        let generated = walking_parameters::fill_readme(&readme, &table).unwrap();
        if std::env::var_os("WC_WRITE_GENERATED").is_some() {
            std::fs::write(path, &generated).unwrap();
        }
        let readme = std::fs::read_to_string(path).unwrap();
        assert!(readme == generated, "{path}: the parameter table is not the generated one (WC_WRITE_GENERATED=1 cargo test -p walking_controller --lib rewrites it)");
    }

    /// Issue 14 item 4 through the TOML path: every numeric parameter at its declared (FMI)
    /// min and max is accepted; just beyond, refused with a message naming the parameter.
    #[test]
    fn declared_bounds_are_what_validation_accepts() {
        let toml_of = |name: &str, v: &str| {
            let (sec, key) = name.rsplit_once('.').unwrap_or(("", name));
            if sec.is_empty() {
                format!("{key} = {v}\n")
            } else {
                format!("[{sec}]\n{key} = {v}\n")
            }
        };
        let next = |x: f64, up: bool| {
            if x == 0.0 {
                f64::from_bits(1) * if up { 1.0 } else { -1.0 }
            } else if (x > 0.0) == up {
                f64::from_bits(x.to_bits() + 1)
            } else {
                f64::from_bits(x.to_bits() - 1)
            }
        };
        let mut n = 0;
        for p in PARAMETERS.iter().filter(|p| p.scope() == Scope::Config) {
            let cases: Vec<(String, String)> = match p {
                Parameter::Real(r) => {
                    let (lo, hi) = (
                        r.range.declared_min().unwrap(),
                        r.range.declared_max().unwrap(),
                    );
                    vec![
                        (format!("{lo:?}"), format!("{:?}", next(lo, false))),
                        (format!("{hi:?}"), format!("{:?}", next(hi, true))),
                    ]
                }
                Parameter::Integer(i) => vec![
                    (format!("{}", i.min), format!("{}", i64::from(i.min) - 1)),
                    (format!("{}", i.max), format!("{}", i64::from(i.max) + 1)),
                ],
                _ => continue,
            };
            for (ok, beyond) in cases {
                ControllerConfig::from_toml_str(&toml_of(p.name(), &ok))
                    .unwrap_or_else(|e| panic!("{} = {ok}: {e}", p.name()));
                let e = ControllerConfig::from_toml_str(&toml_of(p.name(), &beyond))
                    .expect_err(&format!("{} = {beyond} accepted", p.name()));
                let leaf = p.name().rsplit('.').next().unwrap_or_default();
                assert!(e.to_string().contains(leaf), "{} = {beyond}: {e}", p.name());
            }
            n += 1;
        }
        assert!(n > 50, "{n}");
    }

    #[test]
    fn circle_path_parses() {
        let c = ControllerConfig::from_toml_str(
            "[gait]\npath = \"circle\"\ncircle_radius = 1.5\nturn_left = false\n",
        )
        .unwrap();
        assert_eq!(
            (c.gait.path, c.gait.circle_radius, c.gait.turn_left),
            (PathType::Circle, 1.5, false)
        );
    }
}
