//! Parameters of the whole-body QP: [`WbcParameters`] (table with units and defaults in the
//! [module documentation](super)) and the formulation choice [`QpFormulation`].

use nalgebra::Vector3;

use super::NUM_FEET;
use crate::error::{each, non_negative, positive, ControlError};

/// CoP limits of one foot in its contact frame [m]; must contain the frame origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CopRectangle {
    pub x_min: f64,
    pub x_max: f64,
    pub y_min: f64,
    pub y_max: f64,
}

impl CopRectangle {
    /// The default rectangle of both feet: x (−0.05, 0.10), y (−0.03, 0.03) m.
    pub const DEFAULT: CopRectangle = CopRectangle {
        x_min: -0.05,
        x_max: 0.10,
        y_min: -0.03,
        y_max: 0.03,
    };
}

/// Parameters of [`WholeBodyQp`]; table with units and defaults in the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct WbcParameters {
    /// Symmetric joint torque limits τ_max [N·m], length n (URDF `effort`).
    pub torque_limits: Vec<f64>,
    /// Control period [s].
    pub dt: f64,
    /// Wrench variable scale [N]: w = force_scale · ŵ.
    pub force_scale: f64,
    /// Friction coefficient μ; the pyramid uses μ/√2 (inscribed in the cone).
    pub friction_coefficient: f64,
    /// CoP rectangle of each foot in its contact frame [m], `[LEFT, RIGHT]` (the soles are not
    /// symmetric about their frames: each foot has its own).
    pub cop: [CopRectangle; NUM_FEET],
    /// Yaw torque bound |τ_z| ≤ γ f_z [m].
    pub torsional_friction: f64,
    /// Normal force bound at contact weight 1 [N].
    pub max_normal_force: f64,
    /// Contact weight above which a foot is rigidly constrained [–].
    pub contact_on_threshold: f64,
    /// Baumgarte gain on the contact velocity [1/s].
    pub contact_velocity_gain: f64,
    /// CoM task weight.
    pub com_weight: f64,
    /// CoM position gains per world axis [1/s²].
    pub com_kp: Vector3<f64>,
    /// CoM velocity gains per world axis [1/s].
    pub com_kd: Vector3<f64>,
    /// Swing-foot linear task weight.
    pub swing_weight_linear: f64,
    /// Swing-foot angular task weight.
    pub swing_weight_angular: f64,
    /// Swing-foot pose gain [1/s²] (linear and angular).
    pub swing_kp: f64,
    /// Swing-foot velocity gain [1/s].
    pub swing_kd: f64,
    /// Torso orientation task weight.
    pub torso_weight: f64,
    /// Torso orientation gain [1/s²].
    pub torso_kp: f64,
    /// Torso angular velocity gain [1/s].
    pub torso_kd: f64,
    /// Joint posture task weight.
    pub posture_weight: f64,
    /// Posture position gain [1/s²].
    pub posture_kp: f64,
    /// Posture velocity gain [1/s].
    pub posture_kd: f64,
    /// Torque regularisation weight [1/(N·m)²].
    pub torque_weight: f64,
    /// Wrench regularisation weight [1/N²] (applied to forces and moments).
    pub wrench_weight: f64,
    /// Generalised acceleration regularisation weight.
    pub acceleration_weight: f64,
    /// Joint damping of the fallback [N·m·s/rad].
    pub fallback_damping: f64,
    /// Blend time from the last torques to pure damping [s].
    pub fallback_blend_time: f64,
    /// Interior-point iteration limit.
    pub solver_max_iterations: u32,
    /// Solver feasibility and gap tolerance.
    pub solver_tolerance: f64,
    /// How the QP is handed to clarabel (same optimum, different speed).
    pub formulation: QpFormulation,
    /// `NullSpace` only: first solve without the 2n torque-limit rows; if the resulting torques
    /// are within the limits they are the optimum of the full QP, otherwise solve again with them.
    pub lazy_torque_limits: bool,
    /// QP solver: the dense active-set method (default) or clarabel (the reference).
    pub solver: WbcSolver,
}

/// Which solver solves the whole-body QP. Both give the same optimum (to solver tolerance).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WbcSolver {
    /// Dense Goldfarb–Idnani dual active-set method ([`crate::dense_qp`]) on the null-space
    /// problem, warm-started from the previous tick's active set; needs
    /// [`QpFormulation::NullSpace`]. Exact optimum of its active set. Default (faster).
    #[default]
    ActiveSet,
    /// clarabel's interior-point method (tolerance `solver_tolerance`, `solver_max_iterations`),
    /// with `formulation` and `lazy_torque_limits`.
    Clarabel,
}

/// How the equality constraints reach clarabel. Both give the same optimum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum QpFormulation {
    /// Equalities eliminated before the solve: x = x_p + Z y with Z an orthonormal basis of the
    /// null space of the 18 equality rows (Householder QR of Eᵀ) and x_p = Eᵀ(EEᵀ)⁻¹b; clarabel sees
    /// nx − 18 variables and only the inequalities (23 × 70 at iCub size). Default (faster).
    #[default]
    NullSpace,
    /// Variables x and all rows (equalities in a zero cone) passed to clarabel (41 × 88 at iCub size).
    Full,
}

impl WbcParameters {
    /// Default parameters for a robot with the given torque limits (n = `torque_limits.len()`).
    pub fn with_torque_limits(torque_limits: Vec<f64>) -> Self {
        Self {
            torque_limits,
            dt: 0.001,
            force_scale: 100.0,
            friction_coefficient: 0.33,
            cop: [CopRectangle::DEFAULT; NUM_FEET],
            torsional_friction: 0.01,
            max_normal_force: 800.0,
            contact_on_threshold: 1e-4,
            contact_velocity_gain: 2.0,
            com_weight: 100.0,
            com_kp: Vector3::new(0.0, 0.0, 100.0),
            com_kd: Vector3::new(0.0, 0.0, 20.0),
            swing_weight_linear: 100.0,
            swing_weight_angular: 100.0,
            swing_kp: 400.0,
            swing_kd: 40.0,
            torso_weight: 10.0,
            torso_kp: 50.0,
            torso_kd: 14.0,
            posture_weight: 0.1,
            posture_kp: 10.0,
            posture_kd: 6.3,
            torque_weight: 1e-4,
            wrench_weight: 1e-5,
            acceleration_weight: 1e-6,
            fallback_damping: 2.0,
            fallback_blend_time: 0.2,
            solver_max_iterations: 50,
            solver_tolerance: 1e-7,
            formulation: QpFormulation::NullSpace,
            lazy_torque_limits: true,
            solver: WbcSolver::ActiveSet,
        }
    }

    /// Number of actuated joints n.
    pub fn num_joints(&self) -> usize {
        self.torque_limits.len()
    }

    /// Validates every parameter; the error names the offending one.
    pub fn validate(&self) -> Result<(), ControlError> {
        if self.torque_limits.is_empty() {
            return Err(ControlError::Dimension {
                name: "torque_limits",
                expected: 1,
                actual: 0,
            });
        }
        each("torque_limits", &self.torque_limits, positive)?;
        positive("dt", self.dt)?;
        positive("force_scale", self.force_scale)?;
        positive("friction_coefficient", self.friction_coefficient)?;
        for c in &self.cop {
            for (name, v) in [
                ("cop.x_min", c.x_min),
                ("cop.x_max", c.x_max),
                ("cop.y_min", c.y_min),
                ("cop.y_max", c.y_max),
            ] {
                if !v.is_finite() {
                    return Err(ControlError::InvalidParameter {
                        name,
                        value: v,
                        reason: "must be finite",
                    });
                }
            }
            let origin_outside = [
                ("cop.x_min", c.x_min, c.x_min >= 0.0),
                ("cop.x_max", c.x_max, c.x_max <= 0.0),
                ("cop.y_min", c.y_min, c.y_min >= 0.0),
                ("cop.y_max", c.y_max, c.y_max <= 0.0),
            ];
            if let Some(&(name, value, _)) = origin_outside.iter().find(|e| e.2) {
                return Err(ControlError::InvalidParameter {
                    name,
                    value,
                    reason: "the CoP rectangle must contain the contact-frame origin",
                });
            }
        }
        positive("torsional_friction", self.torsional_friction)?;
        positive("max_normal_force", self.max_normal_force)?;
        if !(self.contact_on_threshold.is_finite()
            && self.contact_on_threshold >= 0.0
            && self.contact_on_threshold < 1.0)
        {
            return Err(ControlError::InvalidParameter {
                name: "contact_on_threshold",
                value: self.contact_on_threshold,
                reason: "must be in [0, 1)",
            });
        }
        non_negative("contact_velocity_gain", self.contact_velocity_gain)?;
        non_negative("com_weight", self.com_weight)?;
        each("com_kp", self.com_kp.as_slice(), non_negative)?;
        each("com_kd", self.com_kd.as_slice(), non_negative)?;
        non_negative("swing_weight_linear", self.swing_weight_linear)?;
        non_negative("swing_weight_angular", self.swing_weight_angular)?;
        non_negative("swing_kp", self.swing_kp)?;
        non_negative("swing_kd", self.swing_kd)?;
        non_negative("torso_weight", self.torso_weight)?;
        non_negative("torso_kp", self.torso_kp)?;
        non_negative("torso_kd", self.torso_kd)?;
        non_negative("posture_weight", self.posture_weight)?;
        non_negative("posture_kp", self.posture_kp)?;
        non_negative("posture_kd", self.posture_kd)?;
        non_negative("torque_weight", self.torque_weight)?;
        non_negative("wrench_weight", self.wrench_weight)?;
        positive("acceleration_weight", self.acceleration_weight)?;
        non_negative("fallback_damping", self.fallback_damping)?;
        positive("fallback_blend_time", self.fallback_blend_time)?;
        if self.solver_max_iterations == 0 {
            return Err(ControlError::InvalidParameter {
                name: "solver_max_iterations",
                value: 0.0,
                reason: "must be > 0",
            });
        }
        positive("solver_tolerance", self.solver_tolerance)?;
        if self.solver == WbcSolver::ActiveSet && self.formulation != QpFormulation::NullSpace {
            return Err(ControlError::InvalidParameter {
                name: "formulation",
                value: 0.0,
                reason: "solver ActiveSet needs formulation NullSpace",
            });
        }
        Ok(())
    }
}
