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
//! # Parameters ([`WbcParameters`], module `parameters`)
//! | name                              | unit          | default            |
//! |-----------------------------------|---------------|--------------------|
//! | `torque_limits`                   | N·m           | (required, n > 0)  |
//! | `dt`                              | s             | 0.001              |
//! | `force_scale`                     | N             | 100                |
//! | `friction_coefficient` μ          | –             | 0.33               |
//! | `cop[foot]` x min, max (per foot) | m (contact)   | −0.05, 0.10        |
//! | `cop[foot]` y min, max (per foot) | m (contact)   | −0.03, 0.03        |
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
//! | `solver`                          | –             | `ActiveSet`        |
//!
//! # Solvers ([`WbcSolver`])
//! `ActiveSet` (default): the null-space QP (23 variables, 70 rows) by the dense Goldfarb–Idnani
//! method of [`crate::dense_qp`], warm-started from the previous tick's active set, every row
//! included (inactive rows cost one dot product per iteration, so `lazy_torque_limits` does not
//! apply). Its equality rows are eliminated with their structure (module `reduction`: base
//! accelerations from a foot's 6×6 base block, the pivot foot's wrench from the 6×6 wrench block
//! of the dynamics, one n×6 QR for the second foot in double support; Z is never formed), not by
//! the QR of Eᵀ: the same QP optimum. Its failures are reported with clarabel's status names:
//! infeasible → `Solver(PrimalInfeasible)`, iteration bound → `Solver(MaxIterations)`, reduced
//! Hessian not positive definite or non-finite → `Solver(NumericalError)`. `Clarabel`: the interior-point
//! reference, with `formulation` and `lazy_torque_limits` as below.
//!
//! # Code layout
//! `parameters` (parameters and validation), `io` (inputs and outputs), `tasks` (one type per
//! cost task; adding a task touches only that file), `constraints` (dynamics, contact, wrench-cone
//! and torque-limit rows), `reduction` (structured equality elimination for the active set),
//! `solve` (QR elimination and the clarabel problems), `fallback`.

mod constraints;
mod fallback;
mod io;
mod parameters;
mod reduction;
mod solve;
mod tasks;

use nalgebra::{DMatrix, DVector, Vector6};
use walking_component::Advanceable;

pub use io::{
    ComInputs, FootInputs, OrientationInputs, WbcFault, WbcInputs, WbcOutputs, WbcStatus,
};
pub use parameters::{CopRectangle, QpFormulation, WbcParameters, WbcSolver};

use crate::dense_qp::{DenseQp, DenseQpError};
use crate::error::ControlError;
use clarabel::solver::SolverStatus;
use constraints::Constraints;
use fallback::Fallback;
use reduction::Reduction;
use solve::{ClarabelQp, NullSpace, Solved};
use tasks::{TaskContext, TaskStack};

/// Index of the left foot in per-foot arrays.
pub const LEFT: usize = 0;
/// Index of the right foot in per-foot arrays.
pub const RIGHT: usize = 1;
/// Number of feet.
pub const NUM_FEET: usize = 2;

/// Wrench-cone rows per foot.
const WRENCH_ROWS: usize = 12;
/// Equality rows: unactuated dynamics (6) and contact (6 per foot).
const EQ_ROWS: usize = 6 + 6 * NUM_FEET;

/// Whole-body torque QP component ([`Advanceable`]: `initialise` / `input_mut` / `advance` /
/// `output`).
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
    constraints: Constraints,
    tasks: TaskStack,
    /// Dense cost ½ xᵀ P x + qᵀ x.
    p_dense: DMatrix<f64>,
    q_dense: DVector<f64>,
    null_space: NullSpace,
    /// Structured elimination for the active-set solver.
    reduction: Reduction,
    clarabel: ClarabelQp,
    /// Active-set solver of the null-space problem (`WbcSolver::ActiveSet`).
    active_set: DenseQp,
    /// Solution x = [ν̇; ŵ_L; ŵ_R], nx.
    x: DVector<f64>,
    fallback: Fallback,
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

impl Advanceable for WholeBodyQp {
    type Parameters = WbcParameters;
    type Input = WbcInputs;
    type Output = WbcOutputs;
    type Error = ControlError;

    /// Validates the parameters, allocates all buffers and sets up the clarabel problem.
    fn initialise(params: WbcParameters) -> Result<Self, ControlError> {
        Self::new(params)
    }

    /// Inputs of the next tick, to be written in place (dimensions fixed at `initialise`).
    fn input_mut(&mut self) -> &mut WbcInputs {
        &mut self.inputs
    }

    /// Runs one tick. Returns `Err` only if an input was resized (a programming error; outputs
    /// are then left unchanged). Non-finite inputs and QP failures are not errors: they produce
    /// fallback torques and set [`WbcOutputs::fault`].
    fn advance(&mut self) -> Result<(), ControlError> {
        self.solve()
    }

    /// Outputs of the last tick (the fallback's when the QP failed).
    fn output(&self) -> &WbcOutputs {
        &self.outputs
    }
}

impl WholeBodyQp {
    fn new(params: WbcParameters) -> Result<Self, ControlError> {
        params.validate()?;
        let n = params.num_joints();
        let nv = n + 6;
        let nx = nv + 6 * NUM_FEET;
        let m = constraints::num_rows(n);
        let constraints = Constraints::new(&params);
        let clarabel = ClarabelQp::new(&params, &constraints.pattern(n))?;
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
            constraints,
            tasks: TaskStack::new(n, nx),
            p_dense: DMatrix::zeros(nx, nx),
            q_dense: DVector::zeros(nx),
            null_space: NullSpace::new(nx, m),
            reduction: Reduction::new(n, m, TaskStack::num_rows(n)),
            clarabel,
            active_set: DenseQp::new(nx - EQ_ROWS, m - EQ_ROWS),
            x: DVector::zeros(nx),
            fallback: Fallback::new(n),
            params,
        })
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
            QpFormulation::NullSpace => (self.null_space.ny, self.m - EQ_ROWS),
        }
    }

    /// Inputs of the next tick.
    pub fn inputs(&self) -> &WbcInputs {
        &self.inputs
    }

    /// Cost ½ xᵀPx + qᵀx of the last tick's solution x (meaningful when it was solved).
    pub fn objective(&self) -> f64 {
        self.tasks.objective(&self.x)
    }

    /// Largest constraint violation of the last tick's solution x: max over the equality rows of
    /// |E x − b_E| and over the inequality rows of max(0, A x − b) (rows as scaled in the module
    /// documentation; torque rows in units of τ_max). Allocates: for tests.
    pub fn constraint_violation(&self) -> f64 {
        let ax = &self.constraints.a * &self.x;
        (0..self.m)
            .map(|r| {
                let v = ax[r] - self.constraints.b[r];
                if r < EQ_ROWS {
                    v.abs()
                } else {
                    v.max(0.0)
                }
            })
            .fold(0.0, f64::max)
    }

    /// One tick of [`Advanceable::advance`].
    fn solve(&mut self) -> Result<(), ControlError> {
        self.inputs.check_dimensions(self.n)?;
        if let Some(name) = self.inputs.first_non_finite() {
            self.fail(WbcFault::NonFiniteInput(name));
            return Ok(());
        }
        self.assemble();
        if self.params.solver == WbcSolver::ActiveSet {
            if !self.reduction.eliminate(&self.tasks, &self.constraints) {
                self.fail(WbcFault::RankDeficientConstraints);
                return Ok(());
            }
        } else if self.params.formulation == QpFormulation::NullSpace
            && !self.null_space.eliminate(
                &self.constraints.a,
                &self.constraints.b,
                &self.p_dense,
                &self.q_dense,
            )
        {
            self.fail(WbcFault::RankDeficientConstraints);
            return Ok(());
        }
        if self.params.solver == WbcSolver::ActiveSet {
            let ns = &self.reduction;
            let started = std::time::Instant::now();
            let solved = self.active_set.solve(&ns.p_y, &ns.q_y, &ns.a_y, &ns.b_y);
            let time = started.elapsed().as_secs_f64();
            match solved {
                Ok(stats) => {
                    self.reduction
                        .recover(self.active_set.solution(), &mut self.x);
                    let t0 = constraints::TORQUE_ROW0 - EQ_ROWS;
                    let torque_rows_used =
                        (t0..self.m - EQ_ROWS).any(|i| self.active_set.multiplier(i) != 0.0);
                    self.extract_solution(Solved {
                        iterations: stats.iterations,
                        time,
                        torque_rows_used,
                    });
                }
                Err(e) => self.fail(WbcFault::Solver(match e {
                    DenseQpError::Infeasible => SolverStatus::PrimalInfeasible,
                    DenseQpError::MaxIterations => SolverStatus::MaxIterations,
                    DenseQpError::NotConvex | DenseQpError::BadData => SolverStatus::NumericalError,
                })),
            }
            return Ok(());
        }
        let (c, inp, lim) = (&self.constraints, &self.inputs, &self.params.torque_limits);
        // τ(x) within ±τ_max (relative slack 1e-9 for the solver tolerance).
        let within_limits = |x: &DVector<f64>| {
            (0..lim.len()).all(|j| c.torque(inp, x, j).abs() <= lim[j] * (1.0 + 1e-9))
        };
        let solved = self.clarabel.solve(
            &self.null_space,
            &self.constraints.a,
            &self.constraints.b,
            &self.p_dense,
            &self.q_dense,
            within_limits,
            &mut self.x,
        );
        match solved {
            Ok(s) => self.extract_solution(s),
            Err(fault) => self.fail(fault),
        }
        Ok(())
    }

    /// Fills the constraint rows, then the task rows and the dense cost P, q.
    fn assemble(&mut self) {
        self.constraints.fill(&self.params, &self.inputs);
        let ctx = TaskContext {
            params: &self.params,
            inputs: &self.inputs,
            foot_velocity: &self.constraints.foot_velocity,
            g_tau: &self.constraints.g_tau,
            n: self.n,
        };
        self.tasks.fill(&ctx);
        if self.params.solver == WbcSolver::Clarabel {
            self.tasks.dense_cost(&mut self.p_dense, &mut self.q_dense);
        }
    }

    fn fail(&mut self, fault: WbcFault) {
        self.fallback
            .apply(&self.params, &self.inputs, &mut self.outputs, fault);
    }

    fn extract_solution(&mut self, s: Solved) {
        let (n, nv) = (self.n, self.nv);
        let x = &self.x;
        let out = &mut self.outputs;
        for c in 0..nv {
            out.generalized_acceleration[c] = x[c];
        }
        for j in 0..n {
            let tau = self.constraints.torque(&self.inputs, x, j);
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
        out.solver_iterations = s.iterations;
        out.solver_time = s.time;
        out.torque_rows_used = s.torque_rows_used;
        self.fallback.reset();
    }
}
