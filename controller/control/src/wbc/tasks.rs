//! Tasks of the whole-body QP: each is a type that states its number of rows and fills them.
//! The cost is `½ Σ_k ‖T_k x − r_k‖² + ½ xᵀ D x`, where every task writes its rows already scaled
//! by √weight and may add to the diagonal D. To add a task: write its type here and list it in
//! [`TASKS`]; nothing else changes (row offsets follow from [`Task::rows`]).

use nalgebra::{DMatrix, DMatrixViewMut, DVector, DVectorViewMut, Vector3, Vector6};

use super::io::WbcInputs;
use super::parameters::WbcParameters;
use super::{LEFT, NUM_FEET, RIGHT};

/// What a task may read: parameters, inputs and quantities computed once per tick.
pub(super) struct TaskContext<'a> {
    pub params: &'a WbcParameters,
    pub inputs: &'a WbcInputs,
    /// Foot velocities J ν [m/s, rad/s], world axes.
    pub foot_velocity: &'a [Vector6<f64>; NUM_FEET],
    /// Torque map τ(x) = g_tau x + h_a, n×nx.
    pub g_tau: &'a DMatrix<f64>,
    /// Number of joints n (nv = n + 6, nx = nv + 12).
    pub n: usize,
}

/// One least-squares task of the whole-body QP.
pub(super) trait Task: Sync {
    /// Number of rows for n joints (constant: the row layout is fixed at `initialise`).
    fn rows(&self, n: usize) -> usize;
    /// Writes √w·T_k into `t` (rows(n) × nx, zero on entry) and √w·r_k into `r`.
    fn fill(&self, ctx: &TaskContext, t: &mut DMatrixViewMut<f64>, r: &mut DVectorViewMut<f64>);
    /// Adds this task's diagonal weights to `d` (nx); most tasks have none.
    fn add_diagonal(&self, _ctx: &TaskContext, _d: &mut DVector<f64>) {}
}

/// The tasks, in row order.
pub(super) static TASKS: [&dyn Task; 6] = [
    &ComTask,
    &SwingFootTask(LEFT),
    &SwingFootTask(RIGHT),
    &TorsoTask,
    &PostureTask,
    &Regularisation,
];

/// CoM acceleration `J_com ν̇ + J̇ν_com = a_ff + K_p (p_d − p) + K_d (v_d − v)`, 3 rows, world axes.
pub(super) struct ComTask;

impl Task for ComTask {
    fn rows(&self, _n: usize) -> usize {
        3
    }
    fn fill(&self, ctx: &TaskContext, t: &mut DMatrixViewMut<f64>, r: &mut DVectorViewMut<f64>) {
        let p = ctx.params;
        let c = &ctx.inputs.com;
        let nv = ctx.n + 6;
        let w = p.com_weight.sqrt();
        let mut v = Vector3::zeros();
        v.gemv(1.0, &c.jacobian, &ctx.inputs.generalized_velocity, 0.0);
        for k in 0..3 {
            let a_cmd = c.acceleration_desired[k]
                + p.com_kp[k] * (c.position_desired[k] - c.position[k])
                + p.com_kd[k] * (c.velocity_desired[k] - v[k]);
            for col in 0..nv {
                t[(k, col)] = w * c.jacobian[(k, col)];
            }
            r[k] = w * (a_cmd - c.bias_acceleration[k]);
        }
    }
}

/// Swing foot (only while the foot is out of contact; zero rows otherwise), 6 rows:
/// `J_i ν̇ + J̇ν_i = a_d + K_p e + K_d (v_d − v)`, e = [p_d − p; log(W_R_d W_Rᵀ)] (world axes).
pub(super) struct SwingFootTask(pub usize);

impl Task for SwingFootTask {
    fn rows(&self, _n: usize) -> usize {
        6
    }
    fn fill(&self, ctx: &TaskContext, t: &mut DMatrixViewMut<f64>, r: &mut DVectorViewMut<f64>) {
        let p = ctx.params;
        let f = &ctx.inputs.feet[self.0];
        let nv = ctx.n + 6;
        if f.contact_weight > p.contact_on_threshold {
            for k in 0..6 {
                r[k] = 0.0;
            }
            return;
        }
        let e_p = f.position_desired - f.position;
        let e_r = (f.rotation_desired * f.rotation.inverse()).scaled_axis();
        let v = &ctx.foot_velocity[self.0];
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
                t[(k, col)] = w * f.jacobian[(k, col)];
            }
            r[k] = w * (a_cmd - f.bias_acceleration[k]);
        }
    }
}

/// Torso orientation `J_ω ν̇ + J̇ν_ω = α_d + K_p log(R_d Rᵀ) + K_d (ω_d − ω)`, 3 rows, world axes.
pub(super) struct TorsoTask;

impl Task for TorsoTask {
    fn rows(&self, _n: usize) -> usize {
        3
    }
    fn fill(&self, ctx: &TaskContext, t: &mut DMatrixViewMut<f64>, r: &mut DVectorViewMut<f64>) {
        let p = ctx.params;
        let o = &ctx.inputs.torso;
        let nv = ctx.n + 6;
        let w = p.torso_weight.sqrt();
        let mut omega = Vector3::zeros();
        omega.gemv(1.0, &o.jacobian, &ctx.inputs.generalized_velocity, 0.0);
        let e_r = (o.rotation_desired * o.rotation.inverse()).scaled_axis();
        for k in 0..3 {
            let a_cmd = o.angular_acceleration_desired[k]
                + p.torso_kp * e_r[k]
                + p.torso_kd * (o.angular_velocity_desired[k] - omega[k]);
            for col in 0..nv {
                t[(k, col)] = w * o.jacobian[(k, col)];
            }
            r[k] = w * (a_cmd - o.bias_acceleration[k]);
        }
    }
}

/// Joint posture `s̈ = K_p (s_d − s) − K_d ṡ`, n rows.
pub(super) struct PostureTask;

impl Task for PostureTask {
    fn rows(&self, n: usize) -> usize {
        n
    }
    fn fill(&self, ctx: &TaskContext, t: &mut DMatrixViewMut<f64>, r: &mut DVectorViewMut<f64>) {
        let p = ctx.params;
        let inp = ctx.inputs;
        let w = p.posture_weight.sqrt();
        for j in 0..ctx.n {
            t[(j, 6 + j)] = w;
            r[j] = w
                * (p.posture_kp * (inp.joint_positions_desired[j] - inp.joint_positions[j])
                    - p.posture_kd * inp.generalized_velocity[6 + j]);
        }
    }
}

/// Regularisation: torque `‖τ‖²` (n rows, τ = G x + h_a), and on the diagonal wrench `‖w‖²` and
/// acceleration `‖ν̇‖²`.
pub(super) struct Regularisation;

impl Task for Regularisation {
    fn rows(&self, n: usize) -> usize {
        n
    }
    fn fill(&self, ctx: &TaskContext, t: &mut DMatrixViewMut<f64>, r: &mut DVectorViewMut<f64>) {
        let w = ctx.params.torque_weight.sqrt();
        let g = ctx.g_tau;
        for j in 0..ctx.n {
            for c in 0..g.ncols() {
                t[(j, c)] = w * g[(j, c)];
            }
            r[j] = -w * ctx.inputs.bias_forces[6 + j];
        }
    }
    fn add_diagonal(&self, ctx: &TaskContext, d: &mut DVector<f64>) {
        let p = ctx.params;
        let nv = ctx.n + 6;
        let wf = p.wrench_weight * p.force_scale * p.force_scale;
        for c in 0..d.len() {
            d[c] += if c < nv { p.acceleration_weight } else { wf };
        }
    }
}

/// Stacked task rows T (rows × nx), right-hand side r, diagonal D.
pub(super) struct TaskStack {
    pub t: DMatrix<f64>,
    pub r: DVector<f64>,
    pub d: DVector<f64>,
}

impl TaskStack {
    /// Total number of task rows for n joints.
    pub fn num_rows(n: usize) -> usize {
        TASKS.iter().map(|t| t.rows(n)).sum()
    }

    pub fn new(n: usize, nx: usize) -> Self {
        let rows = Self::num_rows(n);
        Self {
            t: DMatrix::zeros(rows, nx),
            r: DVector::zeros(rows),
            d: DVector::zeros(nx),
        }
    }

    /// Fills every task's rows T, r and the diagonal D.
    pub fn fill(&mut self, ctx: &TaskContext) {
        self.t.as_mut_slice().fill(0.0);
        self.d.as_mut_slice().fill(0.0);
        let mut row = 0;
        for task in TASKS.iter() {
            let k = task.rows(ctx.n);
            task.fill(
                ctx,
                &mut self.t.rows_mut(row, k),
                &mut self.r.rows_mut(row, k),
            );
            task.add_diagonal(ctx, &mut self.d);
            row += k;
        }
    }

    /// P = TᵀT + D and q = −Tᵀ r (after [`TaskStack::fill`]).
    pub fn dense_cost(&self, p: &mut DMatrix<f64>, q: &mut DVector<f64>) {
        p.gemm_tr(1.0, &self.t, &self.t, 0.0);
        q.gemv_tr(-1.0, &self.t, &self.r, 0.0);
        for c in 0..p.ncols() {
            p[(c, c)] += self.d[c];
        }
    }

    /// ½ xᵀ P x + qᵀ x = ½ ‖T x‖² + ½ xᵀ D x − rᵀ T x (after [`TaskStack::fill`]). Allocates.
    pub fn objective(&self, x: &DVector<f64>) -> f64 {
        let tx = &self.t * x;
        let dx: f64 = x.iter().zip(self.d.iter()).map(|(a, w)| a * a * w).sum();
        0.5 * tx.norm_squared() + 0.5 * dx - self.r.dot(&tx)
    }
}
