//! Configuration of the walking controller: one TOML file, every key optional (defaults below).
//!
//! | key | unit | default | meaning |
//! |---|---|---|---|
//! | `control_period` | s | 0.001 | controller period (= simulator timestep in lockstep) |
//! | `urdf` | path | none | iCub URDF; none: `icub_model::locate_icub_urdf(None)` |
//! | `lcm.url` | LCM URL | `udpm://239.255.76.67:7667?ttl=0` | network of the node |
//! | `lcm.prefix` | – | "" | channel prefix |
//! | `gait.step_length` | m | 0.12 | centre-line advance per step (stride = 2×) |
//! | `gait.step_width` | m | 0.15 | lateral distance of the feet |
//! | `gait.step_duration` | s | 0.8 | single + double support of one step |
//! | `gait.double_support_share` | – | 0.3 | T_ds / step_duration |
//! | `gait.step_height` | m | 0.025 | swing apex height |
//! | `gait.initial_transfer_duration` | s | 1.0 | first double support |
//! | `gait.final_transfer_duration` | s | 1.0 | last double support (to rest) |
//! | `gait.zmp_heel_x`, `gait.zmp_toe_x` | m | −0.01, 0.04 | single-support ZMP path (sole frame x) |
//! | `gait.path` | – | `{ type = "straight" }` | or `{ type = "circle", radius = 1.0, turn_left = true }` |
//! | `gait.num_steps` | – | 12 | steps of the path (the planner adds a closing step) |
//! | `adaptation.enabled` | – | true | step adaptation on/off |
//! | `adaptation.weight_footstep` | 1/m² | 1.0 | α1 (eq. 10) |
//! | `adaptation.weight_dcm_offset` | 1/m² | 100 | α2 |
//! | `adaptation.weight_sigma` | – | 0.035 | α3 |
//! | `adaptation.timing_tolerance` | s | 0.12 | allowed change of the landing time |
//! | `adaptation.min_remaining_time` | s | 0.1 | no adaptation closer to touch-down |
//! | `adaptation.push_threshold` | m | 0.02 | DCM error (x or y) that counts as a push |
//! | `adaptation.push_detection_cycles` | – | 5 | consecutive cycles above the threshold |
//! | `adaptation.region_front`, `_back`, `_outward`, `_inward` | m | 0.08, 0.05, 0.10, 0.01 | step region around the nominal landing foot (stance yaw frame) |
//! | `gains.k_dcm` | – | 1.6 | DCM feedback gain (> 1) |
//! | `gains.k_zmp` | 1/s | 3.0 | integral ZMP feedback |
//! | `gains.k_com` | – | 0.3 | CoM error to ZMP |
//! | `gains.zmp_offset_limit` | m | 0.02 | clamp of the learnt ZMP offset |
//! | `gains.com_kp_z`, `gains.com_kd_z` | 1/s², 1/s | 100, 20 | CoM height PD |
//! | `gains.com_kp_xy`, `gains.com_kd_xy` | 1/s², 1/s | 0, 0 | extra CoM xy PD in the QP |
//! | `gains.swing_kp`, `gains.swing_kd` | 1/s², 1/s | 400, 40 | swing foot PD |
//! | `gains.torso_kp`, `gains.torso_kd` | 1/s², 1/s | 50, 14 | pelvis orientation PD |
//! | `gains.posture_kp`, `gains.posture_kd` | 1/s², 1/s | 10, 6.3 | joint posture PD |
//! | `wbc.mu` | – | 0.33 | friction coefficient of the contact cone |
//! | `wbc.cop_margin` | m | 0.01 | margin inside the sole rectangle |
//! | `wbc.torsional_friction` | m | 0.01 | yaw torque bound |τ_z| ≤ γ f_z |
//! | `wbc.max_normal_force` | N | 800 | normal force bound of a fully loaded foot |
//! | `wbc.com_weight` | – | 100 | CoM task weight |
//! | `wbc.swing_weight` | – | 100 | swing foot task weight (linear and angular) |
//! | `wbc.torso_weight` | – | 10 | pelvis orientation weight |
//! | `wbc.posture_weight` | – | 0.1 | joint posture weight |
//! | `wbc.torque_weight` | 1/(N·m)² | 1e-4 | torque regularisation |
//! | `wbc.wrench_weight` | 1/N² | 1e-5 | wrench regularisation |
//! | `wbc.contact_velocity_gain` | 1/s | 2 | Baumgarte gain of the rigid contacts |
//! | `wbc.fallback_damping` | N·m·s/rad | 2 | joint damping of the QP fallback |
//! | `wbc.fallback_blend_time` | s | 0.2 | blend from the last torques to damping |
//! | `wbc.solver_max_iterations` | – | 50 | clarabel iteration limit |
//! | `wbc.solver` | – | `active_set` | QP solver: `active_set` (dense Goldfarb–Idnani) or `clarabel` (reference) |
//! | `posture.com_height` | m | 0.53 | CoM height above the ground of the initial posture (solved by IK) |
//! | `posture.com_x_in_sole` | m | 0.0265 | CoM ahead of the sole frame (support centre) |
//! | `posture.shoulder_pitch`, `shoulder_roll`, `elbow` | rad | 0.0, 0.25, 0.5 | arm posture (both arms) |
//! | `fault.min_normal_force` | N | 20 | total normal force below which the measured ZMP is invalid |

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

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
    /// A value is out of range.
    #[error("{0}")]
    Invalid(String),
}

/// LCM network settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LcmConfig {
    /// LCM URL (`udpm://239.255.76.67:PORT?ttl=0` or `memq://`).
    pub url: String,
    /// Channel prefix.
    pub prefix: String,
}

impl Default for LcmConfig {
    fn default() -> Self {
        Self {
            url: "udpm://239.255.76.67:7667?ttl=0".to_string(),
            prefix: String::new(),
        }
    }
}

/// Path followed by the walk.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum PathConfig {
    /// Straight ahead (the initial heading).
    Straight,
    /// Circle of `radius` [m] (centre line).
    Circle { radius: f64, turn_left: bool },
}

/// Gait parameters (module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaitConfig {
    pub step_length: f64,
    pub step_width: f64,
    pub step_duration: f64,
    pub double_support_share: f64,
    pub step_height: f64,
    pub initial_transfer_duration: f64,
    pub final_transfer_duration: f64,
    pub zmp_heel_x: f64,
    pub zmp_toe_x: f64,
    pub path: PathConfig,
    pub num_steps: usize,
}

impl Default for GaitConfig {
    fn default() -> Self {
        Self {
            step_length: 0.12,
            step_width: 0.15,
            step_duration: 0.8,
            double_support_share: 0.3,
            step_height: 0.025,
            initial_transfer_duration: 1.0,
            final_transfer_duration: 1.0,
            zmp_heel_x: -0.01,
            zmp_toe_x: 0.04,
            path: PathConfig::Straight,
            num_steps: 12,
        }
    }
}

/// Step adaptation and push detection (module table).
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
    /// Step region around the nominal landing foot, stance yaw frame [m]: forward, backward,
    /// outward (away from the stance foot), inward.
    pub region_front: f64,
    pub region_back: f64,
    pub region_outward: f64,
    pub region_inward: f64,
}

impl Default for AdaptationConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            weight_footstep: 1.0,
            weight_dcm_offset: 100.0,
            weight_sigma: 0.035,
            timing_tolerance: 0.12,
            min_remaining_time: 0.1,
            push_threshold: 0.02,
            push_detection_cycles: 5,
            region_front: 0.08,
            region_back: 0.05,
            region_outward: 0.10,
            region_inward: 0.01,
        }
    }
}

/// Gains of the simplified-model and whole-body layers (module table).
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
            k_dcm: 1.6,
            k_zmp: 3.0,
            k_com: 0.3,
            zmp_offset_limit: 0.02,
            com_kp_z: 100.0,
            com_kd_z: 20.0,
            com_kp_xy: 0.0,
            com_kd_xy: 0.0,
            swing_kp: 400.0,
            swing_kd: 40.0,
            torso_kp: 50.0,
            torso_kd: 14.0,
            posture_kp: 10.0,
            posture_kd: 6.3,
        }
    }
}

/// Whole-body QP settings (module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WbcConfig {
    pub mu: f64,
    pub cop_margin: f64,
    pub torsional_friction: f64,
    pub max_normal_force: f64,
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

/// `wbc.solver`: the whole-body QP solver (`walking_control::WbcSolver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WbcSolverChoice {
    /// Dense Goldfarb–Idnani active set (default).
    #[default]
    ActiveSet,
    /// clarabel interior point (the reference).
    Clarabel,
}

impl Default for WbcConfig {
    fn default() -> Self {
        Self {
            mu: 0.33,
            cop_margin: 0.01,
            torsional_friction: 0.01,
            max_normal_force: 800.0,
            com_weight: 100.0,
            swing_weight: 100.0,
            torso_weight: 10.0,
            posture_weight: 0.1,
            torque_weight: 1e-4,
            wrench_weight: 1e-5,
            contact_velocity_gain: 2.0,
            fallback_damping: 2.0,
            fallback_blend_time: 0.2,
            solver_max_iterations: 50,
            solver: WbcSolverChoice::ActiveSet,
        }
    }
}

/// Initial (crouched) posture: solved by IK at start-up (module table).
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
            com_height: 0.53,
            com_x_in_sole: 0.0265,
            shoulder_pitch: 0.0,
            shoulder_roll: 0.25,
            elbow: 0.5,
        }
    }
}

/// Fault handling thresholds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FaultConfig {
    pub min_normal_force: f64,
}

impl Default for FaultConfig {
    fn default() -> Self {
        Self {
            min_normal_force: 20.0,
        }
    }
}

/// The whole configuration (module table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    pub lcm: LcmConfig,
    pub control_period: f64,
    pub urdf: Option<PathBuf>,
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
            lcm: LcmConfig::default(),
            control_period: 0.001,
            urdf: None,
            gait: GaitConfig::default(),
            adaptation: AdaptationConfig::default(),
            gains: GainsConfig::default(),
            wbc: WbcConfig::default(),
            posture: PostureConfig::default(),
            fault: FaultConfig::default(),
        }
    }
}

fn check(name: &str, value: f64, ok: bool, what: &str) -> Result<(), ConfigError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ConfigError::Invalid(format!(
            "{name} must be {what} (got {value})"
        )))
    }
}

impl ControllerConfig {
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

    /// Range checks; the error names the bad parameter, e.g. "gait.step_duration must be > 0".
    /// The component parameters are checked again by each component.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.lcm.url.starts_with("udpm://") || self.lcm.url.starts_with("memq://")) {
            return Err(ConfigError::Invalid(format!(
                "lcm.url must start with udpm:// or memq:// (got '{}')",
                self.lcm.url
            )));
        }
        check(
            "control_period",
            self.control_period,
            self.control_period > 0.0 && self.control_period <= 0.02,
            "in (0, 0.02] s",
        )?;
        let g = &self.gait;
        check(
            "gait.step_length",
            g.step_length,
            g.step_length >= 0.0 && g.step_length <= 0.16,
            "in [0, 0.16] m",
        )?;
        check(
            "gait.step_width",
            g.step_width,
            g.step_width >= 0.13 && g.step_width <= 0.25,
            "in [0.13, 0.25] m",
        )?;
        check(
            "gait.step_duration",
            g.step_duration,
            g.step_duration > 0.0,
            "> 0",
        )?;
        check(
            "gait.double_support_share",
            g.double_support_share,
            g.double_support_share > 0.0 && g.double_support_share < 0.9,
            "in (0, 0.9)",
        )?;
        check(
            "gait.step_height",
            g.step_height,
            g.step_height >= 0.0 && g.step_height <= 0.1,
            "in [0, 0.1] m",
        )?;
        check(
            "gait.initial_transfer_duration",
            g.initial_transfer_duration,
            g.initial_transfer_duration >= 0.2,
            ">= 0.2 s",
        )?;
        check(
            "gait.final_transfer_duration",
            g.final_transfer_duration,
            g.final_transfer_duration >= 0.1,
            ">= 0.1 s",
        )?;
        check(
            "gait.zmp_heel_x",
            g.zmp_heel_x,
            g.zmp_heel_x > -0.05 && g.zmp_heel_x < 0.1,
            "in (-0.05, 0.1) m",
        )?;
        check(
            "gait.zmp_toe_x",
            g.zmp_toe_x,
            g.zmp_toe_x > g.zmp_heel_x && g.zmp_toe_x < 0.1,
            "in (zmp_heel_x, 0.1) m",
        )?;
        if let PathConfig::Circle { radius, .. } = g.path {
            check("gait.path.radius", radius, radius >= 0.3, ">= 0.3 m")?;
        }
        if g.num_steps == 0 || g.num_steps > 1000 {
            return Err(ConfigError::Invalid(format!(
                "gait.num_steps must be in 1..=1000 (got {})",
                g.num_steps
            )));
        }
        let a = &self.adaptation;
        check(
            "adaptation.weight_footstep",
            a.weight_footstep,
            a.weight_footstep > 0.0,
            "> 0",
        )?;
        check(
            "adaptation.weight_dcm_offset",
            a.weight_dcm_offset,
            a.weight_dcm_offset > 0.0,
            "> 0",
        )?;
        check(
            "adaptation.weight_sigma",
            a.weight_sigma,
            a.weight_sigma > 0.0,
            "> 0",
        )?;
        check(
            "adaptation.timing_tolerance",
            a.timing_tolerance,
            a.timing_tolerance >= 0.0 && a.timing_tolerance <= 2.0,
            "in [0, 2] s",
        )?;
        let t_ss = g.step_duration * (1.0 - g.double_support_share);
        check(
            "adaptation.min_remaining_time",
            a.min_remaining_time,
            a.min_remaining_time >= 0.001 && a.min_remaining_time < t_ss,
            "in [0.001 s, single-support duration)",
        )?;
        check(
            "adaptation.push_threshold",
            a.push_threshold,
            a.push_threshold >= 0.0 && a.push_threshold < 1.0,
            "in [0, 1) m",
        )?;
        for (n, v) in [
            ("adaptation.region_front", a.region_front),
            ("adaptation.region_back", a.region_back),
            ("adaptation.region_outward", a.region_outward),
            ("adaptation.region_inward", a.region_inward),
        ] {
            check(n, v, (0.0..=0.2).contains(&v), "in [0, 0.2] m")?;
        }
        let k = &self.gains;
        check("gains.k_dcm", k.k_dcm, k.k_dcm > 1.0, "> 1")?;
        check(
            "gains.k_zmp",
            k.k_zmp,
            k.k_zmp >= 0.0 && k.k_zmp * self.control_period < 1.0,
            ">= 0 with k_zmp * control_period < 1",
        )?;
        check(
            "gains.k_com",
            k.k_com,
            k.k_com > 1.0 - k.k_dcm,
            "> 1 - k_dcm",
        )?;
        check(
            "gains.zmp_offset_limit",
            k.zmp_offset_limit,
            k.zmp_offset_limit >= 0.0,
            ">= 0",
        )?;
        for (n, v) in [
            ("gains.com_kp_z", k.com_kp_z),
            ("gains.com_kd_z", k.com_kd_z),
            ("gains.com_kp_xy", k.com_kp_xy),
            ("gains.com_kd_xy", k.com_kd_xy),
            ("gains.swing_kp", k.swing_kp),
            ("gains.swing_kd", k.swing_kd),
            ("gains.torso_kp", k.torso_kp),
            ("gains.torso_kd", k.torso_kd),
            ("gains.posture_kp", k.posture_kp),
            ("gains.posture_kd", k.posture_kd),
        ] {
            check(n, v, v >= 0.0, ">= 0")?;
        }
        let w = &self.wbc;
        check("wbc.mu", w.mu, w.mu > 0.0, "> 0")?;
        check(
            "wbc.cop_margin",
            w.cop_margin,
            w.cop_margin >= 0.0 && w.cop_margin < 0.03,
            "in [0, 0.03) m",
        )?;
        check(
            "wbc.torsional_friction",
            w.torsional_friction,
            w.torsional_friction > 0.0,
            "> 0",
        )?;
        check(
            "wbc.max_normal_force",
            w.max_normal_force,
            w.max_normal_force > 0.0,
            "> 0",
        )?;
        for (n, v) in [
            ("wbc.com_weight", w.com_weight),
            ("wbc.swing_weight", w.swing_weight),
            ("wbc.torso_weight", w.torso_weight),
            ("wbc.posture_weight", w.posture_weight),
            ("wbc.torque_weight", w.torque_weight),
            ("wbc.wrench_weight", w.wrench_weight),
            ("wbc.contact_velocity_gain", w.contact_velocity_gain),
            ("wbc.fallback_damping", w.fallback_damping),
        ] {
            check(n, v, v >= 0.0, ">= 0")?;
        }
        check(
            "wbc.fallback_blend_time",
            w.fallback_blend_time,
            w.fallback_blend_time > 0.0,
            "> 0",
        )?;
        if w.solver_max_iterations == 0 {
            return Err(ConfigError::Invalid(
                "wbc.solver_max_iterations must be > 0 (got 0)".to_string(),
            ));
        }
        let p = &self.posture;
        check(
            "posture.com_height",
            p.com_height,
            p.com_height >= 0.35 && p.com_height <= 0.62,
            "in [0.35, 0.62] m",
        )?;
        check(
            "posture.com_x_in_sole",
            p.com_x_in_sole,
            p.com_x_in_sole.abs() < 0.05,
            "in (-0.05, 0.05) m",
        )?;
        for (n, v) in [
            ("posture.shoulder_pitch", p.shoulder_pitch),
            ("posture.shoulder_roll", p.shoulder_roll),
            ("posture.elbow", p.elbow),
        ] {
            check(n, v, v.abs() < 2.0, "in (-2, 2) rad")?;
        }
        check(
            "fault.min_normal_force",
            self.fault.min_normal_force,
            self.fault.min_normal_force > 0.0,
            "> 0",
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = ControllerConfig::default();
        c.validate().unwrap();
        let s = c.to_toml_string().unwrap();
        assert_eq!(ControllerConfig::from_toml_str(&s).unwrap(), c);
    }

    #[test]
    fn errors_name_the_parameter() {
        let e = ControllerConfig::from_toml_str("[gait]\nstep_duration = -1.0\n").unwrap_err();
        assert!(e.to_string().contains("gait.step_duration must be"), "{e}");
        let e = ControllerConfig::from_toml_str("[gains]\nk_dcm = 0.5\n").unwrap_err();
        assert!(e.to_string().contains("gains.k_dcm"), "{e}");
        let e = ControllerConfig::from_toml_str("[gait]\nstep_lenght = 0.1\n").unwrap_err();
        assert!(e.to_string().contains("step_lenght"), "{e}");
    }

    #[test]
    fn shipped_config_file_is_the_default() {
        let c = ControllerConfig::from_toml_str(include_str!("../config/default.toml")).unwrap();
        assert_eq!(c, ControllerConfig::default());
    }

    #[test]
    fn circle_path_parses() {
        let c = ControllerConfig::from_toml_str(
            "[gait]\npath = { type = \"circle\", radius = 1.0, turn_left = true }\n",
        )
        .unwrap();
        assert_eq!(
            c.gait.path,
            PathConfig::Circle {
                radius: 1.0,
                turn_left: true
            }
        );
    }
}
