//! Whole-body torque QP (clarabel) for a floating-base biped with two feet.
//!
//! # Model and conventions
//! Floating-base dynamics `M ν̇ + h = Sᵀ τ + Σ_i J_iᵀ w_i` with ν ∈ ℝ^{nv}, nv = 6 + n, the first six
//! entries of ν the base velocity (any representation, as long as M, h, all Jacobians and J̇ν use
//! the same one) and the last n the joint rates; S = [0_{n×6} I_n].
//! Frame Jacobians are *mixed*: `J_W_foot ν = [v; ω]`, the linear velocity of the frame origin and
//! the angular velocity, both in world axes; `w_i = [f; τ]` is the dual wrench at the frame origin
//! in world axes. Each foot's *contact frame* has its xy plane on the sole surface (the CoP limits
//! are expressed in it); the wrench variables are expressed in the contact frame:
//! `w_W = X w_C`, X = blkdiag(W_R_C, W_R_C), so the wrench-cone rows are constant.
//!
//! # QP (τ eliminated, then the equalities; documented choice, measured)
//! Variables `x = [ν̇ (nv); ŵ_L (6); ŵ_R (6)]`, `w = force_scale · ŵ` (contact frame), nx = nv + 12.
//! τ is eliminated with the actuated rows of the dynamics: `τ = M_a ν̇ + h_a − Σ J_{C,i,a}ᵀ w_i`
//! (subscript a: rows 6..nv; J_C = Xᵀ J). Compared with x = [ν̇, τ, w] this removes n variables and
//! n equality rows (41 instead of 64 variables at iCub size); torque limits become dense rows.
//! With [`QpFormulation::NullSpace`] (default) the 18 equality rows E x = b_E are then eliminated
//! too: x = x_p + Z y, Z an orthonormal null-space basis of E (Householder QR of Eᵀ), x_p the
//! least-norm solution; clarabel solves for y (nx − 18 = 23 variables at iCub size, always, since
//! a swing foot's contact rows become ŵ = 0). With `lazy_torque_limits` the QP is first solved
//! without the 2n torque rows; if its torques are within the limits they are the optimum of the
//! full QP (a relaxation whose optimum is feasible is optimal), otherwise the QP with the torque
//! rows is solved. Instructions per tick at iCub size (callgrind, benches/wbc_solve.rs):
//! full 18.4 M, null space 9.8 M, null space + lazy torque rows 5.9 M.
//!
//! Constraints (clarabel `A x + s = b`, s ∈ K; equalities as a zero cone in `Full`):
//! * equality, 6 rows: unactuated dynamics `M_u ν̇ − Σ J_{C,i,u}ᵀ w_i = −h_u` (scaled by 1/force_scale);
//! * equality, 6 rows per foot, always present (fixed sparsity):
//!   in contact (weight > `contact_on_threshold`): rigid contact `J_i ν̇ = −J̇ν_i − k_b J_i ν`
//!   (Baumgarte term k_b = `contact_velocity_gain`); out of contact: `ŵ_i = 0`;
//! * non-negative cone, 12 rows per foot (contact frame, μ' = μ/√2 inscribed pyramid):
//!   `0 ≤ f_z ≤ c_i f_max`, `|f_x|, |f_y| ≤ μ' f_z`, `x_min ≤ −τ_y/f_z ≤ x_max`,
//!   `y_min ≤ τ_x/f_z ≤ y_max`, `|τ_z| ≤ γ f_z`; c_i ∈ [0,1] is the contact weight. Out of
//!   contact the right-hand sides are set to 1 (ŵ_i = 0 makes them inactive, strictly feasible);
//! * non-negative cone, 2n rows: `−τ_max ≤ τ(x) ≤ τ_max` (row j scaled by 1/τ_max,j).
//!
//! Cost `½ Σ_k w_k ‖A_k x − b_k‖²` over the tasks (world frame):
//! CoM acceleration `J_com ν̇ + J̇ν_com = a_ff + K_p (p_d − p) + K_d (v_d − v)`;
//! swing foot (each foot out of contact) `J_i ν̇ + J̇ν_i = a_d + K_p e_p + K_d (v_d − v)` with the
//! orientation error `log(W_R_d W_Rᵀ)` (world axes);
//! torso orientation `J_ω ν̇ + J̇ν_ω = α_d + K_p log(R_d Rᵀ) + K_d (ω_d − ω)`;
//! posture `s̈ = K_p (s_d − s) − K_d ṡ`; torque `‖τ‖²`; wrench `‖w‖²`; acceleration `‖ν̇‖²`.
//!
//! # Smooth contact switching
//! The caller ramps each foot's contact weight c ∈ [0,1] (e.g. over the double-support phase):
//! the normal-force bound `c f_max` (with the CoP, friction and yaw bounds proportional to f_z)
//! makes the wrench of a foot about to lift off go to zero continuously; the rigid-contact rows are
//! replaced by `ŵ = 0` only once c ≤ `contact_on_threshold`, where the wrench is already ≤
//! threshold·f_max. At touch-down the swing task (whose reference ends at zero velocity) and the
//! rigid contact ask for nearly the same foot acceleration, and the force grows with c.
//!
//! # Fallback
//! A tick whose inputs are not finite, whose equality rows are rank deficient, whose solver status
//! is not `Solved`/`AlmostSolved`, or whose solution is not finite, outputs `τ = α τ_0 + (1 − α)(−D ṡ)`, α = max(0, 1 − t/T_b), with
//! τ_0 the torques output before the first failing tick, t the time spent in fallback, D =
//! `fallback_damping`, T_b = `fallback_blend_time`; [`WbcOutputs::fault`] says why. Output torques
//! are always finite and clamped to ±τ_max. The next solved tick outputs the QP torques again.
//!
//! # Parameters ([`WbcParameters`])
//! | name                              | unit          | default            |
//! |-----------------------------------|---------------|--------------------|
//! | `torque_limits`                   | N·m           | (required, n > 0)  |
//! | `dt`                              | s             | 0.001              |
//! | `force_scale`                     | N             | 100                |
//! | `friction_coefficient` μ          | –             | 0.33               |
//! | `cop_x_min`, `cop_x_max`          | m (contact)   | −0.05, 0.10        |
//! | `cop_y_min`, `cop_y_max`          | m (contact)   | −0.03, 0.03        |
//! | `torsional_friction` γ            | m             | 0.01               |
//! | `max_normal_force`                | N             | 800                |
//! | `contact_on_threshold`            | –             | 1e-4               |
//! | `contact_velocity_gain` k_b       | 1/s           | 2                  |
//! | `com_weight`                      | (s²/m)²       | 100                |
//! | `com_kp`, `com_kd` (x, y, z)      | 1/s², 1/s     | (0,0,100), (0,0,20)|
//! | `swing_weight_linear`, `_angular` | –             | 100, 100           |
//! | `swing_kp`, `swing_kd`            | 1/s², 1/s     | 400, 40            |
//! | `torso_weight`                    | –             | 10                 |
//! | `torso_kp`, `torso_kd`            | 1/s², 1/s     | 50, 14             |
//! | `posture_weight`                  | –             | 0.1                |
//! | `posture_kp`, `posture_kd`        | 1/s², 1/s     | 10, 6.3            |
//! | `torque_weight`                   | 1/(N·m)²      | 1e-4               |
//! | `wrench_weight`                   | 1/N²          | 1e-5               |
//! | `acceleration_weight`             | –             | 1e-6               |
//! | `fallback_damping` D              | N·m·s/rad     | 2                  |
//! | `fallback_blend_time` T_b         | s             | 0.2                |
//! | `solver_max_iterations`           | –             | 50                 |
//! | `solver_tolerance`                | –             | 1e-7               |
//! | `formulation`                     | –             | `NullSpace`        |
//! | `lazy_torque_limits`              | –             | true               |

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::linalg::householder;
use nalgebra::{
    Cholesky, DMatrix, DVector, Matrix3, Reflection, Rotation3, Unit, Vector3, Vector6,
};

use crate::error::{each, non_negative, positive, ControlError};

/// Index of the left foot in per-foot arrays.
pub const LEFT: usize = 0;
/// Index of the right foot in per-foot arrays.
pub const RIGHT: usize = 1;
/// Number of feet.
pub const NUM_FEET: usize = 2;

const WRENCH_ROWS: usize = 12;
const EQ_ROWS: usize = 6 + 6 * NUM_FEET;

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
    /// CoP rectangle in the contact frame [m].
    pub cop_x_min: f64,
    /// See `cop_x_min`.
    pub cop_x_max: f64,
    /// See `cop_x_min`.
    pub cop_y_min: f64,
    /// See `cop_x_min`.
    pub cop_y_max: f64,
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
            cop_x_min: -0.05,
            cop_x_max: 0.10,
            cop_y_min: -0.03,
            cop_y_max: 0.03,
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
        for (name, v) in [
            ("cop_x_min", self.cop_x_min),
            ("cop_x_max", self.cop_x_max),
            ("cop_y_min", self.cop_y_min),
            ("cop_y_max", self.cop_y_max),
        ] {
            if !v.is_finite() {
                return Err(ControlError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be finite",
                });
            }
        }
        if self.cop_x_min >= 0.0 || self.cop_x_max <= 0.0 {
            let (name, value) = if self.cop_x_min >= 0.0 {
                ("cop_x_min", self.cop_x_min)
            } else {
                ("cop_x_max", self.cop_x_max)
            };
            return Err(ControlError::InvalidParameter {
                name,
                value,
                reason: "the CoP rectangle must contain the contact-frame origin",
            });
        }
        if self.cop_y_min >= 0.0 || self.cop_y_max <= 0.0 {
            let (name, value) = if self.cop_y_min >= 0.0 {
                ("cop_y_min", self.cop_y_min)
            } else {
                ("cop_y_max", self.cop_y_max)
            };
            return Err(ControlError::InvalidParameter {
                name,
                value,
                reason: "the CoP rectangle must contain the contact-frame origin",
            });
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
        Ok(())
    }
}

/// Per-foot inputs (world frame unless stated).
#[derive(Debug, Clone, PartialEq)]
pub struct FootInputs {
    /// Mixed Jacobian of the contact frame J_W_foot, 6×nv: rows [linear; angular], world axes.
    pub jacobian: DMatrix<f64>,
    /// J̇ν of the contact frame [m/s², rad/s²], same layout as `jacobian`.
    pub bias_acceleration: Vector6<f64>,
    /// Measured contact-frame origin p_W_foot [m].
    pub position: Vector3<f64>,
    /// Measured orientation W_R_foot.
    pub rotation: Rotation3<f64>,
    /// Contact weight c ∈ [0,1] (values outside are clamped): 0 swing, 1 full contact.
    pub contact_weight: f64,
    /// Swing reference position [m].
    pub position_desired: Vector3<f64>,
    /// Swing reference orientation W_R_foot_d.
    pub rotation_desired: Rotation3<f64>,
    /// Swing reference velocity [v; ω] [m/s, rad/s].
    pub velocity_desired: Vector6<f64>,
    /// Swing reference acceleration [a; α] [m/s², rad/s²].
    pub acceleration_desired: Vector6<f64>,
}

impl FootInputs {
    fn zeros(nv: usize) -> Self {
        Self {
            jacobian: DMatrix::zeros(6, nv),
            bias_acceleration: Vector6::zeros(),
            position: Vector3::zeros(),
            rotation: Rotation3::identity(),
            contact_weight: 1.0,
            position_desired: Vector3::zeros(),
            rotation_desired: Rotation3::identity(),
            velocity_desired: Vector6::zeros(),
            acceleration_desired: Vector6::zeros(),
        }
    }
}

/// CoM task inputs (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct ComInputs {
    /// CoM Jacobian J_W_com, 3×nv.
    pub jacobian: DMatrix<f64>,
    /// J̇ν of the CoM [m/s²].
    pub bias_acceleration: Vector3<f64>,
    /// Measured CoM p_W_com [m].
    pub position: Vector3<f64>,
    /// Reference CoM position [m].
    pub position_desired: Vector3<f64>,
    /// Reference CoM velocity [m/s].
    pub velocity_desired: Vector3<f64>,
    /// Feed-forward CoM acceleration [m/s²]: x, y from the ZMP–CoM controller, z from the planner.
    pub acceleration_desired: Vector3<f64>,
}

/// Orientation task inputs for the torso/pelvis frame (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationInputs {
    /// Angular rows of the frame's mixed Jacobian, 3×nv, world axes.
    pub jacobian: DMatrix<f64>,
    /// Angular part of J̇ν [rad/s²].
    pub bias_acceleration: Vector3<f64>,
    /// Measured orientation W_R_torso.
    pub rotation: Rotation3<f64>,
    /// Reference orientation.
    pub rotation_desired: Rotation3<f64>,
    /// Reference angular velocity [rad/s].
    pub angular_velocity_desired: Vector3<f64>,
    /// Reference angular acceleration [rad/s²].
    pub angular_acceleration_desired: Vector3<f64>,
}

/// All inputs of one tick; preallocated by [`WholeBodyQp::initialise`], written in place by the
/// caller through [`WholeBodyQp::inputs_mut`] (e.g. `copy_from`), never resized.
#[derive(Debug, Clone, PartialEq)]
pub struct WbcInputs {
    /// Mass matrix M, nv×nv.
    pub mass_matrix: DMatrix<f64>,
    /// Bias forces h = C(q,ν)ν + g(q) [N, N·m], nv.
    pub bias_forces: DVector<f64>,
    /// Generalised velocity ν = [base (6); joint rates (n)], nv.
    pub generalized_velocity: DVector<f64>,
    /// Joint positions s [rad], n.
    pub joint_positions: DVector<f64>,
    /// Posture reference s_d [rad], n.
    pub joint_positions_desired: DVector<f64>,
    /// Feet, indexed by [`LEFT`], [`RIGHT`].
    pub feet: [FootInputs; NUM_FEET],
    /// CoM task.
    pub com: ComInputs,
    /// Torso orientation task.
    pub torso: OrientationInputs,
}

impl WbcInputs {
    /// Zero inputs for n joints (both feet in contact, identity rotations).
    pub fn zeros(n: usize) -> Self {
        let nv = n + 6;
        Self {
            mass_matrix: DMatrix::identity(nv, nv),
            bias_forces: DVector::zeros(nv),
            generalized_velocity: DVector::zeros(nv),
            joint_positions: DVector::zeros(n),
            joint_positions_desired: DVector::zeros(n),
            feet: [FootInputs::zeros(nv), FootInputs::zeros(nv)],
            com: ComInputs {
                jacobian: DMatrix::zeros(3, nv),
                bias_acceleration: Vector3::zeros(),
                position: Vector3::zeros(),
                position_desired: Vector3::zeros(),
                velocity_desired: Vector3::zeros(),
                acceleration_desired: Vector3::zeros(),
            },
            torso: OrientationInputs {
                jacobian: DMatrix::zeros(3, nv),
                bias_acceleration: Vector3::zeros(),
                rotation: Rotation3::identity(),
                rotation_desired: Rotation3::identity(),
                angular_velocity_desired: Vector3::zeros(),
                angular_acceleration_desired: Vector3::zeros(),
            },
        }
    }

    fn check_dimensions(&self, n: usize) -> Result<(), ControlError> {
        let nv = n + 6;
        let mat = |name, m: &DMatrix<f64>, r: usize, c: usize| {
            if m.nrows() == r && m.ncols() == c {
                Ok(())
            } else {
                Err(ControlError::Dimension {
                    name,
                    expected: r * c,
                    actual: m.nrows() * m.ncols(),
                })
            }
        };
        let vec = |name, v: &DVector<f64>, l: usize| {
            if v.len() == l {
                Ok(())
            } else {
                Err(ControlError::Dimension {
                    name,
                    expected: l,
                    actual: v.len(),
                })
            }
        };
        mat("mass_matrix", &self.mass_matrix, nv, nv)?;
        vec("bias_forces", &self.bias_forces, nv)?;
        vec("generalized_velocity", &self.generalized_velocity, nv)?;
        vec("joint_positions", &self.joint_positions, n)?;
        vec("joint_positions_desired", &self.joint_positions_desired, n)?;
        mat("feet[LEFT].jacobian", &self.feet[LEFT].jacobian, 6, nv)?;
        mat("feet[RIGHT].jacobian", &self.feet[RIGHT].jacobian, 6, nv)?;
        mat("com.jacobian", &self.com.jacobian, 3, nv)?;
        mat("torso.jacobian", &self.torso.jacobian, 3, nv)
    }

    /// Name of the first non-finite input, if any.
    fn first_non_finite(&self) -> Option<&'static str> {
        let fin = |s: &[f64]| s.iter().all(|v| v.is_finite());
        let rot = |r: &Rotation3<f64>| fin(r.matrix().as_slice());
        if !fin(self.mass_matrix.as_slice()) {
            return Some("mass_matrix");
        }
        if !fin(self.bias_forces.as_slice()) {
            return Some("bias_forces");
        }
        if !fin(self.generalized_velocity.as_slice()) {
            return Some("generalized_velocity");
        }
        if !fin(self.joint_positions.as_slice()) {
            return Some("joint_positions");
        }
        if !fin(self.joint_positions_desired.as_slice()) {
            return Some("joint_positions_desired");
        }
        for (f, name) in self.feet.iter().zip(["feet[LEFT]", "feet[RIGHT]"]) {
            let ok = fin(f.jacobian.as_slice())
                && fin(f.bias_acceleration.as_slice())
                && fin(f.position.as_slice())
                && rot(&f.rotation)
                && f.contact_weight.is_finite()
                && fin(f.position_desired.as_slice())
                && rot(&f.rotation_desired)
                && fin(f.velocity_desired.as_slice())
                && fin(f.acceleration_desired.as_slice());
            if !ok {
                return Some(name);
            }
        }
        let c = &self.com;
        if !(fin(c.jacobian.as_slice())
            && fin(c.bias_acceleration.as_slice())
            && fin(c.position.as_slice())
            && fin(c.position_desired.as_slice())
            && fin(c.velocity_desired.as_slice())
            && fin(c.acceleration_desired.as_slice()))
        {
            return Some("com");
        }
        let t = &self.torso;
        if !(fin(t.jacobian.as_slice())
            && fin(t.bias_acceleration.as_slice())
            && rot(&t.rotation)
            && rot(&t.rotation_desired)
            && fin(t.angular_velocity_desired.as_slice())
            && fin(t.angular_acceleration_desired.as_slice()))
        {
            return Some("torso");
        }
        None
    }
}

/// Whether the last tick's torques come from the QP or from the fallback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WbcStatus {
    /// No tick advanced yet; torques are zero.
    NotRun,
    /// QP solved; torques from the QP (clamped to the limits).
    Solved,
    /// Fallback torques (see the module documentation); the reason is in `fault`.
    Fallback,
}

/// Why the fallback was used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WbcFault {
    /// The named input contained NaN or infinity.
    NonFiniteInput(&'static str),
    /// The solver ended with this status (infeasible, iteration limit, numerical error, …).
    Solver(SolverStatus),
    /// The solver reported success but the solution is not finite.
    NonFiniteSolution,
    /// clarabel rejected the data update.
    DataUpdate,
    /// The equality rows (dynamics, contacts) are rank deficient, e.g. both legs singular.
    RankDeficientConstraints,
}

/// Outputs of one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct WbcOutputs {
    /// Joint torques τ [N·m], n; always finite and within ±τ_max.
    pub joint_torques: DVector<f64>,
    /// Generalised acceleration ν̇ of the QP, nv (zeros in fallback).
    pub generalized_acceleration: DVector<f64>,
    /// Contact wrenches [f; τ] at the contact-frame origin, contact-frame axes [N, N·m] (zeros in fallback).
    pub contact_wrenches: [Vector6<f64>; NUM_FEET],
    /// The same wrenches in world axes.
    pub contact_wrenches_world: [Vector6<f64>; NUM_FEET],
    /// Status of the tick.
    pub status: WbcStatus,
    /// Reason of the fallback, `None` when solved.
    pub fault: Option<WbcFault>,
    /// Number of consecutive fallback ticks.
    pub consecutive_faults: u32,
    /// Interior-point iterations of the last solve (0 if not solved).
    pub solver_iterations: u32,
    /// Solve time reported by clarabel for the last tick [s] (0 if not solved).
    pub solver_time: f64,
    /// `true` if the QP with the torque-limit rows was solved this tick (always with
    /// `lazy_torque_limits = false`; otherwise only when the relaxed solution broke a limit).
    pub torque_rows_used: bool,
}

/// Whole-body torque QP component: `initialise` / `inputs_mut` / `advance` / `outputs`.
/// All buffers are allocated in `initialise`; the clarabel problems are set up once and only their
/// data (P, q, A, b values, fixed sparsity) is updated each tick. `advance` itself allocates
/// nothing; clarabel 0.11 allocates once per solve (it rebuilds its timer map).
pub struct WholeBodyQp {
    params: WbcParameters,
    n: usize,
    nv: usize,
    nx: usize,
    m: usize,
    inputs: WbcInputs,
    outputs: WbcOutputs,
    solver: DefaultSolver<f64>,
    /// Constant wrench-cone rows C (12×6), contact frame, on ŵ.
    cone_rows: DMatrix<f64>,
    // dense workspaces
    a_dense: DMatrix<f64>,
    b_vec: Vec<f64>,
    /// b handed to clarabel in the null-space formulation.
    b_solver: Vec<f64>,
    task: DMatrix<f64>,
    task_rhs: DVector<f64>,
    p_dense: DMatrix<f64>,
    q_dense: DVector<f64>,
    /// τ(x) = g_tau x + h_a, n×nx.
    g_tau: DMatrix<f64>,
    /// Contact-frame Jacobians J_C = Xᵀ J, 6×nv each.
    j_contact: [DMatrix<f64>; NUM_FEET],
    foot_velocity: [Vector6<f64>; NUM_FEET],
    // CSC value buffers in clarabel's order and their dense coordinates
    a_index: Vec<(usize, usize)>,
    a_values: Vec<f64>,
    p_index: Vec<(usize, usize)>,
    p_values: Vec<f64>,
    q_values: Vec<f64>,
    // null-space elimination workspace (QpFormulation::NullSpace)
    ny: usize,
    e_t: DMatrix<f64>,
    qr_diag: DVector<f64>,
    eet: Option<DMatrix<f64>>,
    eq_rhs: DVector<f64>,
    x_p: DVector<f64>,
    z: DMatrix<f64>,
    pz: DMatrix<f64>,
    p_y: DMatrix<f64>,
    q_y: DVector<f64>,
    tmp_x: DVector<f64>,
    a_in_t: DMatrix<f64>,
    a_y: DMatrix<f64>,
    b_y: DVector<f64>,
    x: DVector<f64>,
    /// Stage without torque-limit rows (`lazy_torque_limits`).
    relaxed: Option<RelaxedStage>,
    // fallback state
    fallback_start: DVector<f64>,
    fallback_time: f64,
}

/// clarabel problem with only the wrench-cone rows (null-space variables), same P and q.
struct RelaxedStage {
    solver: DefaultSolver<f64>,
    a_values: Vec<f64>,
    b_values: Vec<f64>,
}

/// Solves and checks the status and finiteness of the solution.
fn run_solver(solver: &mut DefaultSolver<f64>) -> Result<(), WbcFault> {
    solver.solve();
    let status = solver.solution.status;
    if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return Err(WbcFault::Solver(status));
    }
    if !solver.solution.x.iter().all(|v| v.is_finite()) {
        return Err(WbcFault::NonFiniteSolution);
    }
    Ok(())
}

impl std::fmt::Debug for WholeBodyQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WholeBodyQp")
            .field("n", &self.n)
            .field("nx", &self.nx)
            .field("m", &self.m)
            .finish_non_exhaustive()
    }
}

impl WholeBodyQp {
    /// Validates the parameters, allocates all buffers and sets up the clarabel problem.
    pub fn initialise(params: WbcParameters) -> Result<Self, ControlError> {
        params.validate()?;
        let n = params.num_joints();
        let nv = n + 6;
        let nx = nv + 6 * NUM_FEET;
        let m = EQ_ROWS + WRENCH_ROWS * NUM_FEET + 2 * n;
        let task_rows = 3 + 6 * NUM_FEET + 3 + 2 * n;

        let cone_rows = Self::cone_rows(&params);

        // Structural pattern of A (dense bool), rows as documented in the module doc.
        let mut pattern = DMatrix::<bool>::from_element(m, nx, false);
        for r in 0..6 {
            for c in 0..nx {
                pattern[(r, c)] = true;
            }
        }
        for i in 0..NUM_FEET {
            let (r0, fc) = (6 + 6 * i, nv + 6 * i);
            for k in 0..6 {
                for c in 0..nv {
                    pattern[(r0 + k, c)] = true;
                }
                pattern[(r0 + k, fc + k)] = true;
            }
            let w0 = EQ_ROWS + WRENCH_ROWS * i;
            for k in 0..WRENCH_ROWS {
                for j in 0..6 {
                    if cone_rows[(k, j)] != 0.0 {
                        pattern[(w0 + k, fc + j)] = true;
                    }
                }
            }
        }
        let t0 = EQ_ROWS + WRENCH_ROWS * NUM_FEET;
        for r in t0..m {
            for c in 0..nx {
                pattern[(r, c)] = true;
            }
        }
        let m_in = m - EQ_ROWS;
        let ny = nx - EQ_ROWS;
        // Solver-side sizes and patterns: (variables, rows, equality rows).
        let (sv, sm, seq, a_colptr, a_rowval, a_index) = match params.formulation {
            QpFormulation::Full => {
                let (cp, rv, ix) = csc_pattern(nx, |r, c| pattern[(r, c)], m);
                (nx, m, EQ_ROWS, cp, rv, ix)
            }
            QpFormulation::NullSpace => {
                let (cp, rv, ix) = csc_pattern(ny, |_, _| true, m_in);
                (ny, m_in, 0, cp, rv, ix)
            }
        };
        let (p_colptr, p_rowval, p_index) = csc_pattern(sv, |r, c| r <= c, sv);

        // Setup data: P = I, A = 0 (values are overwritten every tick).
        let p_init: Vec<f64> = p_index
            .iter()
            .map(|&(r, c)| if r == c { 1.0 } else { 0.0 })
            .collect();
        let a_init = vec![0.0; a_index.len()];
        let p_csc = CscMatrix::new(sv, sv, p_colptr, p_rowval, p_init);
        let a_csc = CscMatrix::new(sm, sv, a_colptr, a_rowval, a_init);
        let q0 = vec![0.0; sv];
        let mut b0 = vec![0.0; sm];
        b0[seq..].iter_mut().for_each(|v| *v = 1.0);
        let mut cones = Vec::with_capacity(2);
        if seq > 0 {
            cones.push(SupportedConeT::ZeroConeT(seq));
        }
        cones.push(SupportedConeT::NonnegativeConeT(sm - seq));
        let tol = params.solver_tolerance;
        let settings = DefaultSettings::<f64> {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            equilibrate_enable: false,
            max_iter: params.solver_max_iterations,
            tol_feas: tol,
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            direct_solve_method: "qdldl".to_string(),
            ..DefaultSettings::default()
        };
        let relaxed = if params.formulation == QpFormulation::NullSpace && params.lazy_torque_limits
        {
            let rows = WRENCH_ROWS * NUM_FEET;
            let (cp, rv, ix) = csc_pattern(ny, |_, _| true, rows);
            let a_rel = CscMatrix::new(rows, ny, cp, rv, vec![0.0; ix.len()]);
            let b_rel = vec![1.0; rows];
            let solver = DefaultSolver::new(
                &p_csc,
                &q0,
                &a_rel,
                &b_rel,
                &[SupportedConeT::NonnegativeConeT(rows)],
                settings.clone(),
            )
            .map_err(|e| ControlError::SolverSetup(e.to_string()))?;
            if !solver.is_data_update_allowed() {
                return Err(ControlError::SolverSetup(
                    "clarabel does not allow data updates with these settings".into(),
                ));
            }
            Some(RelaxedStage {
                solver,
                a_values: vec![0.0; ix.len()],
                b_values: b_rel,
            })
        } else {
            None
        };
        let solver = DefaultSolver::new(&p_csc, &q0, &a_csc, &b0, &cones, settings)
            .map_err(|e| ControlError::SolverSetup(e.to_string()))?;
        if !solver.is_data_update_allowed() {
            return Err(ControlError::SolverSetup(
                "clarabel does not allow data updates with these settings".into(),
            ));
        }

        let a_values = vec![0.0; a_index.len()];
        let p_values = vec![0.0; p_index.len()];
        Ok(Self {
            n,
            nv,
            nx,
            m,
            inputs: WbcInputs::zeros(n),
            outputs: WbcOutputs {
                joint_torques: DVector::zeros(n),
                generalized_acceleration: DVector::zeros(nv),
                contact_wrenches: [Vector6::zeros(); NUM_FEET],
                contact_wrenches_world: [Vector6::zeros(); NUM_FEET],
                status: WbcStatus::NotRun,
                fault: None,
                consecutive_faults: 0,
                solver_iterations: 0,
                solver_time: 0.0,
                torque_rows_used: false,
            },
            solver,
            cone_rows,
            a_dense: DMatrix::zeros(m, nx),
            b_vec: vec![0.0; m],
            b_solver: vec![0.0; m - EQ_ROWS],
            task: DMatrix::zeros(task_rows, nx),
            task_rhs: DVector::zeros(task_rows),
            p_dense: DMatrix::zeros(nx, nx),
            q_dense: DVector::zeros(nx),
            g_tau: DMatrix::zeros(n, nx),
            j_contact: [DMatrix::zeros(6, nv), DMatrix::zeros(6, nv)],
            foot_velocity: [Vector6::zeros(); NUM_FEET],
            a_index,
            a_values,
            p_index,
            p_values,
            q_values: vec![0.0; sv],
            ny,
            e_t: DMatrix::zeros(nx, EQ_ROWS),
            qr_diag: DVector::zeros(EQ_ROWS),
            eet: Some(DMatrix::zeros(EQ_ROWS, EQ_ROWS)),
            eq_rhs: DVector::zeros(EQ_ROWS),
            x_p: DVector::zeros(nx),
            z: DMatrix::zeros(nx, ny),
            pz: DMatrix::zeros(nx, ny),
            p_y: DMatrix::zeros(ny, ny),
            q_y: DVector::zeros(ny),
            tmp_x: DVector::zeros(nx),
            a_in_t: DMatrix::zeros(nx, m_in),
            a_y: DMatrix::zeros(m_in, ny),
            b_y: DVector::zeros(m_in),
            x: DVector::zeros(nx),
            relaxed,
            fallback_start: DVector::zeros(n),
            fallback_time: 0.0,
            params,
        })
    }

    /// Wrench-cone rows C ŵ ≤ d in the contact frame, ŵ = [f_x f_y f_z τ_x τ_y τ_z].
    fn cone_rows(p: &WbcParameters) -> DMatrix<f64> {
        let mu = p.friction_coefficient / std::f64::consts::SQRT_2;
        let g = p.torsional_friction;
        #[rustfmt::skip]
        let rows = [
            [0.0, 0.0, -1.0, 0.0, 0.0, 0.0],            // f_z ≥ 0
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],             // f_z ≤ c f_max
            [1.0, 0.0, -mu, 0.0, 0.0, 0.0],             // f_x ≤ μ' f_z
            [-1.0, 0.0, -mu, 0.0, 0.0, 0.0],            // −f_x ≤ μ' f_z
            [0.0, 1.0, -mu, 0.0, 0.0, 0.0],             // f_y ≤ μ' f_z
            [0.0, -1.0, -mu, 0.0, 0.0, 0.0],            // −f_y ≤ μ' f_z
            [0.0, 0.0, -p.cop_x_max, 0.0, -1.0, 0.0],   // CoP_x = −τ_y/f_z ≤ x_max
            [0.0, 0.0, p.cop_x_min, 0.0, 1.0, 0.0],     // CoP_x ≥ x_min
            [0.0, 0.0, -p.cop_y_max, 1.0, 0.0, 0.0],    // CoP_y = τ_x/f_z ≤ y_max
            [0.0, 0.0, p.cop_y_min, -1.0, 0.0, 0.0],    // CoP_y ≥ y_min
            [0.0, 0.0, -g, 0.0, 0.0, 1.0],              // τ_z ≤ γ f_z
            [0.0, 0.0, -g, 0.0, 0.0, -1.0],             // −τ_z ≤ γ f_z
        ];
        DMatrix::from_fn(WRENCH_ROWS, 6, |r, c| rows[r][c])
    }

    /// Parameters in use.
    pub fn parameters(&self) -> &WbcParameters {
        &self.params
    }

    /// Number of joints n.
    pub fn num_joints(&self) -> usize {
        self.n
    }

    /// QP size before elimination: (variables nx, constraint rows m).
    pub fn problem_size(&self) -> (usize, usize) {
        (self.nx, self.m)
    }

    /// Size of the problem clarabel solves: (variables, constraint rows).
    pub fn solver_problem_size(&self) -> (usize, usize) {
        match self.params.formulation {
            QpFormulation::Full => (self.nx, self.m),
            QpFormulation::NullSpace => (self.ny, self.m - EQ_ROWS),
        }
    }

    /// Inputs of the next tick, to be written in place (dimensions fixed at `initialise`).
    pub fn inputs_mut(&mut self) -> &mut WbcInputs {
        &mut self.inputs
    }

    /// Inputs of the next tick.
    pub fn inputs(&self) -> &WbcInputs {
        &self.inputs
    }

    /// Outputs of the last tick.
    pub fn outputs(&self) -> &WbcOutputs {
        &self.outputs
    }

    /// Runs one tick. Returns `Err` only if an input was resized (a programming error; outputs
    /// are then left unchanged). Non-finite inputs and QP failures are not errors: they produce
    /// fallback torques and set [`WbcOutputs::fault`].
    pub fn advance(&mut self) -> Result<(), ControlError> {
        self.inputs.check_dimensions(self.n)?;
        if let Some(name) = self.inputs.first_non_finite() {
            self.fallback(WbcFault::NonFiniteInput(name));
            return Ok(());
        }
        self.assemble();
        if self.params.formulation == QpFormulation::NullSpace && !self.eliminate_equalities() {
            self.fallback(WbcFault::RankDeficientConstraints);
            return Ok(());
        }
        self.fill_solver_values();
        if let Some(rel) = self.relaxed.as_mut() {
            let rows = WRENCH_ROWS * NUM_FEET;
            // a_y is column-major (rows × ny); the relaxed pattern is the first `rows` rows, by column.
            let mut k = 0;
            for c in 0..self.ny {
                for r in 0..rows {
                    rel.a_values[k] = self.a_y[(r, c)];
                    k += 1;
                }
            }
            rel.b_values.copy_from_slice(&self.b_solver[..rows]);
            let updated = rel.solver.update_P(&self.p_values).is_ok()
                && rel.solver.update_q(&self.q_values).is_ok()
                && rel.solver.update_A(&rel.a_values).is_ok()
                && rel.solver.update_b(&rel.b_values).is_ok();
            if !updated {
                self.fallback(WbcFault::DataUpdate);
                return Ok(());
            }
            if let Err(fault) = run_solver(&mut rel.solver) {
                // Infeasible without the torque rows ⇒ infeasible with them.
                self.fallback(fault);
                return Ok(());
            }
            let (iterations, time) = (
                rel.solver.solution.iterations,
                rel.solver.solution.solve_time,
            );
            self.x.copy_from(&self.x_p);
            for (k, &yk) in rel.solver.solution.x.iter().enumerate() {
                self.x.axpy(yk, &self.z.column(k), 1.0);
            }
            if self.torques_within_limits() {
                self.extract_solution(iterations, time);
                self.outputs.torque_rows_used = false;
                return Ok(());
            }
        }
        if self.update_solver().is_err() {
            self.fallback(WbcFault::DataUpdate);
            return Ok(());
        }
        if let Err(fault) = run_solver(&mut self.solver) {
            self.fallback(fault);
            return Ok(());
        }
        match self.params.formulation {
            QpFormulation::Full => self
                .x
                .as_mut_slice()
                .copy_from_slice(&self.solver.solution.x),
            QpFormulation::NullSpace => {
                // x = x_p + Z y
                self.x.copy_from(&self.x_p);
                for (k, &yk) in self.solver.solution.x.iter().enumerate() {
                    self.x.axpy(yk, &self.z.column(k), 1.0);
                }
            }
        }
        let (iterations, time) = (
            self.solver.solution.iterations,
            self.solver.solution.solve_time,
        );
        self.extract_solution(iterations, time);
        self.outputs.torque_rows_used = true;
        Ok(())
    }

    /// τ(x) = G x + h_a within ±τ_max (relative slack 1e-9 for the solver tolerance).
    fn torques_within_limits(&self) -> bool {
        (0..self.n).all(|j| {
            let mut tau = self.inputs.bias_forces[6 + j];
            for c in 0..self.nx {
                tau += self.g_tau[(j, c)] * self.x[c];
            }
            tau.abs() <= self.params.torque_limits[j] * (1.0 + 1e-9)
        })
    }

    /// Fills A, b, P, q (dense) from the inputs.
    fn assemble(&mut self) {
        let (n, nv) = (self.n, self.nv);
        let p = &self.params;
        let inp = &self.inputs;
        let fs = p.force_scale;

        // Contact-frame Jacobians J_C = blkdiag(Rᵀ, Rᵀ) J and foot velocities J ν.
        for i in 0..NUM_FEET {
            let f = &inp.feet[i];
            let rt: Matrix3<f64> = f.rotation.matrix().transpose();
            let jc = &mut self.j_contact[i];
            for blk in 0..2 {
                let src = f.jacobian.rows(3 * blk, 3);
                let mut dst = jc.rows_mut(3 * blk, 3);
                dst.gemm(1.0, &rt, &src, 0.0);
            }
            self.foot_velocity[i].gemv(1.0, &f.jacobian, &inp.generalized_velocity, 0.0);
        }

        let a = &mut self.a_dense;
        let b = &mut self.b_vec;
        a.fill(0.0);

        // Unactuated dynamics rows, scaled by 1/force_scale.
        for r in 0..6 {
            for c in 0..nv {
                a[(r, c)] = inp.mass_matrix[(r, c)] / fs;
            }
            for i in 0..NUM_FEET {
                for k in 0..6 {
                    a[(r, nv + 6 * i + k)] = -self.j_contact[i][(k, r)];
                }
            }
            b[r] = -inp.bias_forces[r] / fs;
        }

        // Contact rows and wrench-cone rows.
        for i in 0..NUM_FEET {
            let f = &inp.feet[i];
            let (r0, fc) = (6 + 6 * i, nv + 6 * i);
            let w0 = EQ_ROWS + WRENCH_ROWS * i;
            let active = f.contact_weight > p.contact_on_threshold;
            for k in 0..6 {
                if active {
                    for c in 0..nv {
                        a[(r0 + k, c)] = f.jacobian[(k, c)];
                    }
                    b[r0 + k] = -f.bias_acceleration[k]
                        - p.contact_velocity_gain * self.foot_velocity[i][k];
                } else {
                    a[(r0 + k, fc + k)] = 1.0;
                    b[r0 + k] = 0.0;
                }
            }
            for k in 0..WRENCH_ROWS {
                for j in 0..6 {
                    a[(w0 + k, fc + j)] = self.cone_rows[(k, j)];
                }
                b[w0 + k] = if active { 0.0 } else { 1.0 };
            }
            if active {
                b[w0 + 1] = f.contact_weight.min(1.0) * p.max_normal_force / fs;
            }
        }

        // τ(x) = G x + h_a, G = [M_a, −fs J_C,aᵀ].
        let g = &mut self.g_tau;
        for j in 0..n {
            for c in 0..nv {
                g[(j, c)] = inp.mass_matrix[(6 + j, c)];
            }
            for i in 0..NUM_FEET {
                for k in 0..6 {
                    g[(j, nv + 6 * i + k)] = -fs * self.j_contact[i][(k, 6 + j)];
                }
            }
        }
        let t0 = EQ_ROWS + WRENCH_ROWS * NUM_FEET;
        for j in 0..n {
            let s = 1.0 / p.torque_limits[j];
            let h = inp.bias_forces[6 + j];
            for c in 0..self.nx {
                a[(t0 + j, c)] = g[(j, c)] * s;
                a[(t0 + n + j, c)] = -g[(j, c)] * s;
            }
            b[t0 + j] = (p.torque_limits[j] - h) * s;
            b[t0 + n + j] = (p.torque_limits[j] + h) * s;
        }

        // Tasks: rows of T x ≈ r, each scaled by sqrt(weight).
        let t = &mut self.task;
        let rhs = &mut self.task_rhs;
        t.fill(0.0);
        let nu = &inp.generalized_velocity;
        let mut row = 0;
        {
            let c = &inp.com;
            let w = p.com_weight.sqrt();
            let mut v = Vector3::zeros();
            v.gemv(1.0, &c.jacobian, nu, 0.0);
            for k in 0..3 {
                let a_cmd = c.acceleration_desired[k]
                    + p.com_kp[k] * (c.position_desired[k] - c.position[k])
                    + p.com_kd[k] * (c.velocity_desired[k] - v[k]);
                for col in 0..nv {
                    t[(row + k, col)] = w * c.jacobian[(k, col)];
                }
                rhs[row + k] = w * (a_cmd - c.bias_acceleration[k]);
            }
            row += 3;
        }
        for i in 0..NUM_FEET {
            let f = &inp.feet[i];
            if f.contact_weight > p.contact_on_threshold {
                for k in 0..6 {
                    rhs[row + k] = 0.0;
                }
            } else {
                let e_p = f.position_desired - f.position;
                let e_r = (f.rotation_desired * f.rotation.inverse()).scaled_axis();
                let v = &self.foot_velocity[i];
                for k in 0..6 {
                    let (w, e) = if k < 3 {
                        (p.swing_weight_linear.sqrt(), e_p[k])
                    } else {
                        (p.swing_weight_angular.sqrt(), e_r[k - 3])
                    };
                    let a_cmd = f.acceleration_desired[k]
                        + p.swing_kp * e
                        + p.swing_kd * (f.velocity_desired[k] - v[k]);
                    for col in 0..nv {
                        t[(row + k, col)] = w * f.jacobian[(k, col)];
                    }
                    rhs[row + k] = w * (a_cmd - f.bias_acceleration[k]);
                }
            }
            row += 6;
        }
        {
            let o = &inp.torso;
            let w = p.torso_weight.sqrt();
            let mut omega = Vector3::zeros();
            omega.gemv(1.0, &o.jacobian, nu, 0.0);
            let e_r = (o.rotation_desired * o.rotation.inverse()).scaled_axis();
            for k in 0..3 {
                let a_cmd = o.angular_acceleration_desired[k]
                    + p.torso_kp * e_r[k]
                    + p.torso_kd * (o.angular_velocity_desired[k] - omega[k]);
                for col in 0..nv {
                    t[(row + k, col)] = w * o.jacobian[(k, col)];
                }
                rhs[row + k] = w * (a_cmd - o.bias_acceleration[k]);
            }
            row += 3;
        }
        {
            let w = p.posture_weight.sqrt();
            for j in 0..n {
                t[(row + j, 6 + j)] = w;
                rhs[row + j] = w
                    * (p.posture_kp * (inp.joint_positions_desired[j] - inp.joint_positions[j])
                        - p.posture_kd * nu[6 + j]);
            }
            row += n;
        }
        {
            let w = p.torque_weight.sqrt();
            for j in 0..n {
                for c in 0..self.nx {
                    t[(row + j, c)] = w * g[(j, c)];
                }
                rhs[row + j] = -w * inp.bias_forces[6 + j];
            }
        }

        // P = TᵀT + diag, q = −Tᵀ r.
        self.p_dense.gemm_tr(1.0, &*t, &*t, 0.0);
        self.q_dense.gemv_tr(-1.0, &*t, &*rhs, 0.0);
        let wf = p.wrench_weight * fs * fs;
        for c in 0..self.nx {
            self.p_dense[(c, c)] += if c < nv { p.acceleration_weight } else { wf };
        }
    }

    /// Null-space elimination of the 18 equality rows E x = b_E (rows 0..18 of A):
    /// x_p = Eᵀ(EEᵀ)⁻¹ b_E, Z = Q[:, 18..] from the Householder QR of Eᵀ, then
    /// P_y = ZᵀPZ, q_y = Zᵀ(P x_p + q), A_y = A_in Z, b_y = b_in − A_in x_p.
    /// Returns false if E is rank deficient.
    fn eliminate_equalities(&mut self) -> bool {
        let nx = self.nx;
        for r in 0..EQ_ROWS {
            for c in 0..nx {
                self.e_t[(c, r)] = self.a_dense[(r, c)];
            }
            self.eq_rhs[r] = self.b_vec[r];
        }
        // Particular solution through the Cholesky factor of EEᵀ (in place, no allocation).
        let Some(mut eet) = self.eet.take() else {
            return false;
        };
        eet.gemm_tr(1.0, &self.e_t, &self.e_t, 0.0);
        match Cholesky::new(eet) {
            Some(chol) => {
                chol.solve_mut(&mut self.eq_rhs);
                self.eet = Some(chol.unpack());
            }
            None => {
                self.eet = Some(DMatrix::zeros(EQ_ROWS, EQ_ROWS));
                return false;
            }
        }
        self.x_p.gemv(1.0, &self.e_t, &self.eq_rhs, 0.0);
        // Householder QR of Eᵀ in place (nalgebra's QR::new kernel, without its allocations).
        let mut max_diag = 0.0_f64;
        let mut min_diag = f64::INFINITY;
        for i in 0..EQ_ROWS {
            let d = householder::clear_column_unchecked(&mut self.e_t, i, 0, None);
            self.qr_diag[i] = d;
            max_diag = max_diag.max(d.abs());
            min_diag = min_diag.min(d.abs());
        }
        if !(min_diag > 1e-10 * max_diag) {
            return false;
        }
        // Z = Q [0; I]: reflections applied in reverse order (as nalgebra's QR::q).
        self.z.fill(0.0);
        for k in 0..self.ny {
            self.z[(EQ_ROWS + k, k)] = 1.0;
        }
        for i in (0..EQ_ROWS).rev() {
            let axis = self.e_t.view_range(i.., i);
            let refl = Reflection::new(Unit::new_unchecked(axis), 0.0);
            let mut rows = self.z.rows_range_mut(i..);
            refl.reflect_with_sign(&mut rows, self.qr_diag[i].signum());
        }
        // Reduced cost and inequalities.
        // gemm_tr (dot products) instead of gemm: matrixmultiply allocates packing buffers.
        // P is symmetric, so PZ = PᵀZ.
        self.pz.gemm_tr(1.0, &self.p_dense, &self.z, 0.0);
        self.p_y.gemm_tr(1.0, &self.z, &self.pz, 0.0);
        self.tmp_x.copy_from(&self.q_dense);
        self.tmp_x.gemv(1.0, &self.p_dense, &self.x_p, 1.0);
        self.q_y.gemv_tr(1.0, &self.z, &self.tmp_x, 0.0);
        let m_in = self.m - EQ_ROWS;
        for r in 0..m_in {
            for c in 0..nx {
                self.a_in_t[(c, r)] = self.a_dense[(EQ_ROWS + r, c)];
            }
            self.b_y[r] = self.b_vec[EQ_ROWS + r];
        }
        self.a_y.gemm_tr(1.0, &self.a_in_t, &self.z, 0.0);
        self.b_y.gemv_tr(-1.0, &self.a_in_t, &self.x_p, 1.0);
        true
    }

    /// Copies the dense P, q, A, b of the chosen formulation into clarabel's value order.
    fn fill_solver_values(&mut self) {
        match self.params.formulation {
            QpFormulation::Full => {
                for (v, &(r, c)) in self.a_values.iter_mut().zip(&self.a_index) {
                    *v = self.a_dense[(r, c)];
                }
                for (v, &(r, c)) in self.p_values.iter_mut().zip(&self.p_index) {
                    *v = self.p_dense[(r, c)];
                }
                self.q_values.copy_from_slice(self.q_dense.as_slice());
            }
            QpFormulation::NullSpace => {
                for (v, &(r, c)) in self.a_values.iter_mut().zip(&self.a_index) {
                    *v = self.a_y[(r, c)];
                }
                for (v, &(r, c)) in self.p_values.iter_mut().zip(&self.p_index) {
                    *v = 0.5 * (self.p_y[(r, c)] + self.p_y[(c, r)]);
                }
                self.q_values.copy_from_slice(self.q_y.as_slice());
                self.b_vec_solver_from_b_y();
            }
        }
    }

    fn update_solver(&mut self) -> Result<(), clarabel::solver::DataUpdateError> {
        match self.params.formulation {
            QpFormulation::Full => self.solver.update_b(&self.b_vec)?,
            QpFormulation::NullSpace => self.solver.update_b(&self.b_solver)?,
        }
        self.solver.update_P(&self.p_values)?;
        self.solver.update_q(&self.q_values)?;
        self.solver.update_A(&self.a_values)?;
        Ok(())
    }

    fn b_vec_solver_from_b_y(&mut self) {
        self.b_solver.copy_from_slice(self.b_y.as_slice());
    }

    fn extract_solution(&mut self, iterations: u32, solve_time: f64) {
        let (n, nv) = (self.n, self.nv);
        let x = &self.x;
        let out = &mut self.outputs;
        for c in 0..nv {
            out.generalized_acceleration[c] = x[c];
        }
        for j in 0..n {
            let mut tau = self.inputs.bias_forces[6 + j];
            for c in 0..self.nx {
                tau += self.g_tau[(j, c)] * x[c];
            }
            let lim = self.params.torque_limits[j];
            out.joint_torques[j] = tau.clamp(-lim, lim);
        }
        for i in 0..NUM_FEET {
            let w = Vector6::from_fn(|k, _| self.params.force_scale * x[nv + 6 * i + k]);
            let r = self.inputs.feet[i].rotation;
            let lin = r * w.fixed_rows::<3>(0).into_owned();
            let ang = r * w.fixed_rows::<3>(3).into_owned();
            out.contact_wrenches[i] = w;
            out.contact_wrenches_world[i] = Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z);
        }
        out.status = WbcStatus::Solved;
        out.fault = None;
        out.consecutive_faults = 0;
        out.solver_iterations = iterations;
        out.solver_time = solve_time;
        self.fallback_time = 0.0;
    }

    fn fallback(&mut self, fault: WbcFault) {
        let out = &mut self.outputs;
        if out.status != WbcStatus::Fallback {
            self.fallback_start.copy_from(&out.joint_torques);
            self.fallback_time = 0.0;
        } else {
            self.fallback_time += self.params.dt;
        }
        let alpha = (1.0 - self.fallback_time / self.params.fallback_blend_time).max(0.0);
        let nu = &self.inputs.generalized_velocity;
        for j in 0..self.n {
            let qd = if j + 6 < nu.len() && nu[6 + j].is_finite() {
                nu[6 + j]
            } else {
                0.0
            };
            let start = if self.fallback_start[j].is_finite() {
                self.fallback_start[j]
            } else {
                0.0
            };
            let tau = alpha * start - (1.0 - alpha) * self.params.fallback_damping * qd;
            let lim = self.params.torque_limits[j];
            out.joint_torques[j] = if tau.is_finite() {
                tau.clamp(-lim, lim)
            } else {
                0.0
            };
        }
        out.generalized_acceleration.fill(0.0);
        out.contact_wrenches = [Vector6::zeros(); NUM_FEET];
        out.contact_wrenches_world = [Vector6::zeros(); NUM_FEET];
        out.status = WbcStatus::Fallback;
        out.fault = Some(fault);
        out.consecutive_faults = out.consecutive_faults.saturating_add(1);
        out.solver_iterations = 0;
        out.solver_time = 0.0;
        out.torque_rows_used = false;
    }
}

/// CSC pattern (colptr, rowval, (row, col) per stored value) of the entries where `keep(r, c)`.
fn csc_pattern(
    ncols: usize,
    keep: impl Fn(usize, usize) -> bool,
    nrows: usize,
) -> (Vec<usize>, Vec<usize>, Vec<(usize, usize)>) {
    let mut colptr = Vec::with_capacity(ncols + 1);
    let mut rowval = Vec::new();
    let mut index = Vec::new();
    colptr.push(0);
    for c in 0..ncols {
        for r in 0..nrows {
            if keep(r, c) {
                rowval.push(r);
                index.push((r, c));
            }
        }
        colptr.push(rowval.len());
    }
    (colptr, rowval, index)
}
