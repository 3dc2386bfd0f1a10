//! The solve: elimination of the equality rows (null space, [`QpFormulation::NullSpace`]) and the
//! clarabel problems, set up once and updated every tick.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::linalg::householder;
use nalgebra::{Cholesky, DMatrix, DVector, Reflection, Unit};

use super::constraints::Constraints;
use super::io::WbcFault;
use super::parameters::{QpFormulation, WbcParameters};
use super::tasks::TaskStack;
use super::{EQ_ROWS, NUM_FEET, WRENCH_ROWS};
use crate::error::ControlError;
use crate::kernels::dot;

/// Null-space elimination workspace: x = x_p + Z y.
pub(super) struct NullSpace {
    pub ny: usize,
    e_t: DMatrix<f64>,
    qr_diag: DVector<f64>,
    eet: Option<DMatrix<f64>>,
    eq_rhs: DVector<f64>,
    /// Least-norm solution of E x = b_E, nx.
    pub x_p: DVector<f64>,
    /// Orthonormal null-space basis of E, nx×ny.
    pub z: DMatrix<f64>,
    pz: DMatrix<f64>,
    /// Reduced Hessian ZᵀPZ, ny×ny.
    pub p_y: DMatrix<f64>,
    /// Reduced linear cost Zᵀ(P x_p + q), ny.
    pub q_y: DVector<f64>,
    tmp_x: DVector<f64>,
    a_in_t: DMatrix<f64>,
    /// Reduced inequality rows A_in Z, (m − EQ_ROWS)×ny.
    pub a_y: DMatrix<f64>,
    /// Reduced inequality bounds b_in − A_in x_p.
    pub b_y: DVector<f64>,
    /// T Z, task rows × ny.
    tz: DMatrix<f64>,
    /// T x_p − r, task rows.
    res: DVector<f64>,
    /// D Z, nx×ny column-major.
    zd: Vec<f64>,
    /// T row-major and each row's non-zero column range.
    t_rm: Vec<f64>,
    ranges: Vec<(usize, usize)>,
    /// G Z, n×ny.
    gz: DMatrix<f64>,
}

impl NullSpace {
    pub fn new(nx: usize, m: usize, task_rows: usize) -> Self {
        let ny = nx - EQ_ROWS;
        let m_in = m - EQ_ROWS;
        Self {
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
            tz: DMatrix::zeros(task_rows, ny),
            res: DVector::zeros(task_rows),
            zd: vec![0.0; nx * ny],
            t_rm: vec![0.0; task_rows * nx],
            ranges: vec![(0, 0); task_rows],
            gz: DMatrix::zeros(nx - 6 - 6 * NUM_FEET, ny),
        }
    }

    /// Null-space elimination of the 18 equality rows E x = b_E (rows 0..18 of A):
    /// x_p = Eᵀ(EEᵀ)⁻¹ b_E, Z = Q[:, 18..] from the Householder QR of Eᵀ, then
    /// P_y = ZᵀPZ, q_y = Zᵀ(P x_p + q), A_y = A_in Z, b_y = b_in − A_in x_p.
    /// Returns false if E is rank deficient.
    pub fn eliminate(
        &mut self,
        a_dense: &DMatrix<f64>,
        b_vec: &[f64],
        p_dense: &DMatrix<f64>,
        q_dense: &DVector<f64>,
    ) -> bool {
        let nx = a_dense.ncols();
        for r in 0..EQ_ROWS {
            for c in 0..nx {
                self.e_t[(c, r)] = a_dense[(r, c)];
            }
            self.eq_rhs[r] = b_vec[r];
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
        if !self.factor_e_t() {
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
        self.pz.gemm_tr(1.0, p_dense, &self.z, 0.0);
        self.p_y.gemm_tr(1.0, &self.z, &self.pz, 0.0);
        self.tmp_x.copy_from(q_dense);
        self.tmp_x.gemv(1.0, p_dense, &self.x_p, 1.0);
        self.q_y.gemv_tr(1.0, &self.z, &self.tmp_x, 0.0);
        let m_in = a_dense.nrows() - EQ_ROWS;
        for r in 0..m_in {
            for c in 0..nx {
                self.a_in_t[(c, r)] = a_dense[(EQ_ROWS + r, c)];
            }
            self.b_y[r] = b_vec[EQ_ROWS + r];
        }
        self.a_y.gemm_tr(1.0, &self.a_in_t, &self.z, 0.0);
        self.b_y.gemv_tr(-1.0, &self.a_in_t, &self.x_p, 1.0);
        true
    }

    /// The same elimination without forming P: from the task rows T, r and diagonal D
    /// (P = TᵀT + D, q = −Tᵀr), P_y = (TZ)ᵀ(TZ) + ZᵀDZ and q_y = (TZ)ᵀ(T x_p − r) + Zᵀ D x_p;
    /// x_p = Q₁ R⁻ᵀ b_E from the same QR (no normal equations). Column-major loops on slices:
    /// about a third of the operations of [`NullSpace::eliminate`]. Returns false if E is rank
    /// deficient.
    pub fn eliminate_from_tasks(
        &mut self,
        a_dense: &DMatrix<f64>,
        b_vec: &[f64],
        tasks: &TaskStack,
        constraints: &Constraints,
    ) -> bool {
        #[cfg(target_arch = "x86_64")]
        if crate::kernels::has_avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            return unsafe { self.eliminate_avx2(a_dense, b_vec, tasks, constraints) };
        }
        self.eliminate_impl(a_dense, b_vec, tasks, constraints)
    }

    /// [`NullSpace::eliminate_from_tasks`] compiled for AVX2 (4-wide vectors; the same
    /// operations in the same order, so the same results as the baseline build).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn eliminate_avx2(
        &mut self,
        a_dense: &DMatrix<f64>,
        b_vec: &[f64],
        tasks: &TaskStack,
        constraints: &Constraints,
    ) -> bool {
        self.eliminate_impl(a_dense, b_vec, tasks, constraints)
    }

    #[inline(always)]
    fn eliminate_impl(
        &mut self,
        a_dense: &DMatrix<f64>,
        b_vec: &[f64],
        tasks: &TaskStack,
        constraints: &Constraints,
    ) -> bool {
        let nx = a_dense.ncols();
        let ny = self.ny;
        for r in 0..EQ_ROWS {
            for c in 0..nx {
                self.e_t[(c, r)] = a_dense[(r, c)];
            }
        }
        if !self.factor_e_t() {
            return false;
        }
        // Eᵀ = Q R ⇒ E x = b ⟺ Rᵀ (Q₁ᵀ x) = b: w = R⁻ᵀ b (forward substitution), x_p = Q [w; 0].
        let et = self.e_t.as_slice();
        self.x_p.fill(0.0);
        for i in 0..EQ_ROWS {
            let mut v = b_vec[i];
            for j in 0..i {
                v -= et[i * nx + j] * self.x_p[j];
            }
            self.x_p[i] = v / self.qr_diag[i].abs();
        }
        apply_q(et, &self.qr_diag, self.x_p.as_mut_slice(), nx);
        // Z = Q [0; I].
        self.z.fill(0.0);
        for k in 0..ny {
            let col = &mut self.z.as_mut_slice()[k * nx..(k + 1) * nx];
            col[EQ_ROWS + k] = 1.0;
            apply_q(et, &self.qr_diag, col, nx);
        }
        // TZ over each task row's non-zero column range (T copied row-major), then
        // P_y = (TZ)ᵀ(TZ) + ZᵀDZ (upper triangle, mirrored).
        let rows = tasks.t.nrows();
        for row in 0..rows {
            let (mut c0, mut c1) = (nx, 0);
            for c in 0..nx {
                let v = tasks.t[(row, c)];
                self.t_rm[row * nx + c] = v;
                if v != 0.0 {
                    c0 = c0.min(c);
                    c1 = c + 1;
                }
            }
            self.ranges[row] = (c0.min(c1), c1);
        }
        for k in 0..ny {
            let zk = &self.z.as_slice()[k * nx..(k + 1) * nx];
            for row in 0..rows {
                let (c0, c1) = self.ranges[row];
                self.tz[(row, k)] = dot(&self.t_rm[row * nx + c0..row * nx + c1], &zk[c0..c1]);
            }
        }
        let d = tasks.d.as_slice();
        for (zd, zc) in self.zd.chunks_exact_mut(nx).zip(self.z.column_iter()) {
            for ((v, &w), &zv) in zd.iter_mut().zip(d).zip(zc.iter()) {
                *v = w * zv;
            }
        }
        let tz = self.tz.as_slice();
        let z = self.z.as_slice();
        for k in 0..ny {
            let ck = &tz[k * rows..(k + 1) * rows];
            for i in 0..=k {
                let ci = &tz[i * rows..(i + 1) * rows];
                let zi = &z[i * nx..(i + 1) * nx];
                let v = dot(ci, ck) + dot(zi, &self.zd[k * nx..(k + 1) * nx]);
                self.p_y[(i, k)] = v;
                self.p_y[(k, i)] = v;
            }
        }
        // q_y = (TZ)ᵀ(T x_p − r) + Zᵀ D x_p.
        let res = self.res.as_mut_slice();
        for (row, v) in res.iter_mut().enumerate() {
            let (c0, c1) = self.ranges[row];
            *v = dot(
                &self.t_rm[row * nx + c0..row * nx + c1],
                &self.x_p.as_slice()[c0..c1],
            ) - tasks.r[row];
        }
        for (c, dx) in self.tmp_x.iter_mut().enumerate() {
            *dx = d[c] * self.x_p[c];
        }
        for k in 0..ny {
            let ck = &tz[k * rows..(k + 1) * rows];
            let zk = &z[k * nx..(k + 1) * nx];
            self.q_y[k] = dot(ck, res) + dot(zk, self.tmp_x.as_slice());
        }
        // A_y = A_in Z, b_y = b_in − A_in x_p, from the rows' structure.
        constraints.reduce(
            &self.z,
            &self.x_p,
            &mut self.gz,
            &mut self.a_y,
            &mut self.b_y,
        );
        true
    }

    /// Householder QR of `e_t` (Eᵀ) in place, nalgebra's `QR::new` kernel without its
    /// allocations; the diagonal goes to `qr_diag`. False when E is rank-deficient (or NaN).
    #[inline(always)]
    fn factor_e_t(&mut self) -> bool {
        let mut max_diag = 0.0_f64;
        let mut min_diag = f64::INFINITY;
        for i in 0..EQ_ROWS {
            let d = householder::clear_column_unchecked(&mut self.e_t, i, 0, None);
            self.qr_diag[i] = d;
            max_diag = max_diag.max(d.abs());
            min_diag = min_diag.min(d.abs());
        }
        !(min_diag.is_nan() || min_diag <= 1e-10 * max_diag)
    }

    /// x = x_p + Z y.
    pub fn recover(&self, y: &[f64], x: &mut DVector<f64>) {
        x.copy_from(&self.x_p);
        for (k, &yk) in y.iter().enumerate() {
            x.axpy(yk, &self.z.column(k), 1.0);
        }
    }
}

/// v ← Q v with Q = H_0 ⋯ H_17 from the Householder vectors stored in `et` (nx×EQ_ROWS,
/// column-major; as nalgebra's `QR::q`, each reflection with the sign of its diagonal).
#[inline(always)]
fn apply_q(et: &[f64], diag: &DVector<f64>, v: &mut [f64], nx: usize) {
    for i in (0..EQ_ROWS).rev() {
        let axis = &et[i * nx + i..(i + 1) * nx];
        let seg = &mut v[i..];
        let sign = diag[i].signum();
        let f = -2.0 * sign * dot(axis, seg);
        for (s, &a) in seg.iter_mut().zip(axis) {
            *s = sign * *s + f * a;
        }
    }
}

/// clarabel problem with only the wrench-cone rows (null-space variables), same P and q.
struct RelaxedStage {
    solver: DefaultSolver<f64>,
    a_values: Vec<f64>,
    b_values: Vec<f64>,
}

/// Result of a successful solve.
pub(super) struct Solved {
    pub iterations: u32,
    /// Solve time reported by the solver [s].
    pub time: f64,
    pub torque_rows_used: bool,
}

/// The clarabel problems (full or null-space, plus the relaxed stage for lazy torque rows).
pub(super) struct ClarabelQp {
    formulation: QpFormulation,
    solver: DefaultSolver<f64>,
    relaxed: Option<RelaxedStage>,
    // CSC value buffers in clarabel's order and their dense coordinates
    a_index: Vec<(usize, usize)>,
    a_values: Vec<f64>,
    p_index: Vec<(usize, usize)>,
    p_values: Vec<f64>,
    q_values: Vec<f64>,
    /// b handed to clarabel (m rows in `Full`, m − EQ_ROWS in `NullSpace`).
    b_solver: Vec<f64>,
}

impl ClarabelQp {
    /// Sets up the problems with the sparsity `pattern` of A (m×nx).
    pub fn new(params: &WbcParameters, pattern: &DMatrix<bool>) -> Result<Self, ControlError> {
        let (m, nx) = pattern.shape();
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
            formulation: params.formulation,
            solver,
            relaxed,
            a_index,
            a_values,
            p_index,
            p_values,
            q_values: vec![0.0; sv],
            b_solver: vec![0.0; sm],
        })
    }

    /// Solves the QP of this tick into `x` (nx). With the relaxed stage, `within_limits(x)` says
    /// whether its solution keeps the torque limits (then it is the optimum of the full QP).
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        ns: &NullSpace,
        a_dense: &DMatrix<f64>,
        b_vec: &[f64],
        p_dense: &DMatrix<f64>,
        q_dense: &DVector<f64>,
        within_limits: impl Fn(&DVector<f64>) -> bool,
        x: &mut DVector<f64>,
    ) -> Result<Solved, WbcFault> {
        self.fill_values(ns, a_dense, b_vec, p_dense, q_dense);
        if let Some(rel) = self.relaxed.as_mut() {
            let rows = WRENCH_ROWS * NUM_FEET;
            // a_y is column-major (rows × ny); the relaxed pattern is the first `rows` rows, by column.
            let mut k = 0;
            for c in 0..ns.ny {
                for r in 0..rows {
                    rel.a_values[k] = ns.a_y[(r, c)];
                    k += 1;
                }
            }
            rel.b_values.copy_from_slice(&self.b_solver[..rows]);
            let updated = rel.solver.update_P(&self.p_values).is_ok()
                && rel.solver.update_q(&self.q_values).is_ok()
                && rel.solver.update_A(&rel.a_values).is_ok()
                && rel.solver.update_b(&rel.b_values).is_ok();
            if !updated {
                return Err(WbcFault::DataUpdate);
            }
            // Infeasible without the torque rows ⇒ infeasible with them.
            run_solver(&mut rel.solver)?;
            ns.recover(&rel.solver.solution.x, x);
            if within_limits(x) {
                return Ok(Solved {
                    iterations: rel.solver.solution.iterations,
                    time: rel.solver.solution.solve_time,
                    torque_rows_used: false,
                });
            }
        }
        let updated = self
            .solver
            .update_b(&self.b_solver)
            .and_then(|_| self.solver.update_P(&self.p_values))
            .and_then(|_| self.solver.update_q(&self.q_values))
            .and_then(|_| self.solver.update_A(&self.a_values));
        if updated.is_err() {
            return Err(WbcFault::DataUpdate);
        }
        run_solver(&mut self.solver)?;
        match self.formulation {
            QpFormulation::Full => x.as_mut_slice().copy_from_slice(&self.solver.solution.x),
            QpFormulation::NullSpace => ns.recover(&self.solver.solution.x, x),
        }
        Ok(Solved {
            iterations: self.solver.solution.iterations,
            time: self.solver.solution.solve_time,
            torque_rows_used: true,
        })
    }

    /// Copies the dense P, q, A, b of the chosen formulation into clarabel's value order.
    fn fill_values(
        &mut self,
        ns: &NullSpace,
        a_dense: &DMatrix<f64>,
        b_vec: &[f64],
        p_dense: &DMatrix<f64>,
        q_dense: &DVector<f64>,
    ) {
        match self.formulation {
            QpFormulation::Full => {
                for (v, &(r, c)) in self.a_values.iter_mut().zip(&self.a_index) {
                    *v = a_dense[(r, c)];
                }
                for (v, &(r, c)) in self.p_values.iter_mut().zip(&self.p_index) {
                    *v = p_dense[(r, c)];
                }
                self.q_values.copy_from_slice(q_dense.as_slice());
                self.b_solver.copy_from_slice(b_vec);
            }
            QpFormulation::NullSpace => {
                for (v, &(r, c)) in self.a_values.iter_mut().zip(&self.a_index) {
                    *v = ns.a_y[(r, c)];
                }
                for (v, &(r, c)) in self.p_values.iter_mut().zip(&self.p_index) {
                    *v = 0.5 * (ns.p_y[(r, c)] + ns.p_y[(c, r)]);
                }
                self.q_values.copy_from_slice(ns.q_y.as_slice());
                self.b_solver.copy_from_slice(ns.b_y.as_slice());
            }
        }
    }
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
