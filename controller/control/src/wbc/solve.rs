//! The clarabel path: elimination of the equality rows by the QR of Eᵀ (null space,
//! [`QpFormulation::NullSpace`]) and the clarabel problems, set up once and updated every tick.
//! The active-set path eliminates them with the structure instead (`reduction`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::linalg::householder;
use nalgebra::{Cholesky, DMatrix, DVector, Reflection, Unit};

use super::io::WbcFault;
use super::parameters::{QpFormulation, WbcParameters};
use super::{EQ_ROWS, NUM_FEET, WRENCH_ROWS};
use crate::error::ControlError;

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
}

impl NullSpace {
    pub fn new(nx: usize, m: usize) -> Self {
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
