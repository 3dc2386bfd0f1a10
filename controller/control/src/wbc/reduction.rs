//! Structured elimination of the 18 equality rows for the active-set solver: x = x_p + Z y with
//! ny = n (the number of joints) in every contact state, Z never formed.
//!
//! On x = [a_b (6); a_j (n); ŵ_L (6); ŵ_R (6)] (base and joint accelerations, contact-frame
//! wrenches), the equality rows of [`super::constraints`] are the unactuated dynamics
//! `D_b a_b + D_j a_j + D_L ŵ_L + D_R ŵ_R = b_D` and, per foot, either rigid contact
//! `J_b a_b + J_j a_j = b_c` or `ŵ = 0`. The base block J_b of a foot Jacobian (a rigid
//! transform) and the wrench block D_i = −J_{C,b}ᵀ are 6×6 and invertible, so:
//! * a_b = β_b + B a_j from the pivot foot p (the first in contact whose J_b factors), or from
//!   the dynamics with no foot in contact (B = −D_b⁻¹ D_j);
//! * with both feet in contact, the other foot's rows become S a_j = s (S = J_j,o + J_b,o B, 6×n):
//!   a_j = a_j0 + N u, N = Q[:, 6..] from the Householder QR of Sᵀ (orthonormal), u ∈ ℝ^{n−6};
//!   otherwise a_j = u (N = I);
//! * ŵ_p = β_w + W a_j + V ŵ_o from the dynamics (ŵ_o the other foot's wrench, free in double
//!   support, 0 otherwise); y = [u; ŵ_o].
//!
//! Every row r over x (tasks, torque map G, the coordinates a_b and ŵ_p) reduces to
//! r Z = [(r_j + r_b B + r_p W) N, r_o + r_p V]: two n×6 products and six reflections per row, in
//! column sweeps over all rows at once. Task rows with one non-zero (posture) go to the diagonal.
//! P_y = Σ_task (T Z)ᵀ(T Z) + Zᵀ D Z and q_y follow; the factorisations are 6×6 LUs and one n×6
//! QR (O(n) work, against O(n·18²) for a QR of Eᵀ and O(n²·18) to form Z).
//! Rank tests: LU pivots and QR diagonal ≤ 1e-10 × the largest entry ⇒ rank deficient.

// Index loops run over several 6-wide blocks at once.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use super::constraints::{Constraints, TORQUE_ROW0};
use super::tasks::TaskStack;
use super::{EQ_ROWS, NUM_FEET, WRENCH_ROWS};
use crate::kernels::dot;

/// Relative pivot threshold of the rank tests.
const RANK_TOL: f64 = 1e-10;

/// LU factorisation with partial pivoting of a 6×6 matrix (row-major, unit lower L below the
/// diagonal, U on and above).
#[derive(Clone, Copy)]
struct Lu6 {
    a: [[f64; 6]; 6],
    perm: [usize; 6],
    /// 1/U_ii.
    inv: [f64; 6],
}

impl Lu6 {
    const fn new() -> Self {
        Self {
            a: [[0.0; 6]; 6],
            perm: [0, 1, 2, 3, 4, 5],
            inv: [0.0; 6],
        }
    }

    /// Factors m(r, c); false when a pivot is ≤ RANK_TOL × the largest |entry| (or not finite).
    #[inline(always)]
    fn factor(&mut self, m: impl Fn(usize, usize) -> f64) -> bool {
        let mut amax = 0.0_f64;
        for r in 0..6 {
            for c in 0..6 {
                let v = m(r, c);
                self.a[r][c] = v;
                amax = amax.max(v.abs());
            }
            self.perm[r] = r;
        }
        if !(amax > 0.0 && amax.is_finite()) {
            return false;
        }
        for k in 0..6 {
            let mut p = k;
            let mut best = self.a[k][k].abs();
            for r in k + 1..6 {
                if self.a[r][k].abs() > best {
                    best = self.a[r][k].abs();
                    p = r;
                }
            }
            if best.is_nan() || best <= RANK_TOL * amax {
                return false;
            }
            self.a.swap(k, p);
            self.perm.swap(k, p);
            let pivot_row = self.a[k];
            self.inv[k] = 1.0 / pivot_row[k];
            for r in k + 1..6 {
                let f = self.a[r][k] * self.inv[k];
                self.a[r][k] = f;
                for c in k + 1..6 {
                    self.a[r][c] -= f * pivot_row[c];
                }
            }
        }
        true
    }

    /// x ← M⁻¹ x.
    #[inline(always)]
    fn solve(&self, x: &mut [f64; 6]) {
        let mut y = [0.0; 6];
        for r in 0..6 {
            let mut v = x[self.perm[r]];
            for c in 0..r {
                v -= self.a[r][c] * y[c];
            }
            y[r] = v;
        }
        for r in (0..6).rev() {
            let mut v = y[r];
            for c in r + 1..6 {
                v -= self.a[r][c] * y[c];
            }
            y[r] = v * self.inv[r];
        }
        *x = y;
    }
}

/// Workspace of the structured elimination (all buffers sized in [`Reduction::new`]).
pub(super) struct Reduction {
    n: usize,
    nv: usize,
    /// Reduced dimension, = n.
    pub ny: usize,
    /// Pivot foot (in contact) and, in double support, the other foot.
    pivot: Option<usize>,
    other: Option<usize>,
    lu_base: Lu6,
    lu_wrench: Lu6,
    /// a_b = β_b + B a_j; B 6×n column-major.
    beta_b: [f64; 6],
    b_map: Vec<f64>,
    /// ŵ_p = β_w + W a_j + V ŵ_o; W 6×n column-major, V[row][col].
    beta_w: [f64; 6],
    w_map: Vec<f64>,
    v_map: [[f64; 6]; 6],
    /// Double support: Householder vectors of the QR of Sᵀ (n×6 column-major, vector i on
    /// entries i..n, unit norm; R above the diagonal) and R's diagonal.
    hh: Vec<f64>,
    hh_diag: [f64; 6],
    /// Dimension of u (n − 6 in double support, n otherwise).
    n_u: usize,
    /// Particular joint accelerations a_j0, n.
    a_j0: Vec<f64>,
    /// Particular solution x_p, nx.
    pub x_p: DVector<f64>,
    /// Task rows with ≥ 2 non-zeros (this tick), and per task row its number of non-zeros and
    /// last non-zero column.
    dense: Vec<usize>,
    nz_count: Vec<usize>,
    nz_last: Vec<usize>,
    /// Per G row j: the task row equal to f·G_j and f (f = 0: none).
    g_task: Vec<(usize, f64)>,
    /// Diagonal cost ½ d'_c x_c² + l_c x_c per coordinate (D plus one-entry task rows), nx each.
    diag: Vec<f64>,
    lin: Vec<f64>,
    /// Rows to reduce, column-major k×nx (k = this tick's count): dense task rows, the 6 base
    /// coordinates, the pivot foot's 6 wrench coordinates, then the n rows of G.
    x_rows: Vec<f64>,
    /// X x_p, k.
    x_xp: Vec<f64>,
    /// Per row: weight in P_y and gradient coefficient in q_y (task and coordinate rows).
    weight: Vec<f64>,
    grad: Vec<f64>,
    /// X Z over a_j before N (k×n), over ŵ_o (k×6); column-major, stride k.
    g1: Vec<f64>,
    h1: Vec<f64>,
    /// Scratch: weighted reduced rows (k×ny), a row-sized vector, an n-vector.
    scaled: Vec<f64>,
    scratch_k: Vec<f64>,
    scratch_n: Vec<f64>,
    /// Explicit N (n×(n−6)), only for a non-uniform joint diagonal in double support.
    n_explicit: Vec<f64>,
    /// Reduced Hessian ZᵀPZ, ny×ny.
    pub p_y: DMatrix<f64>,
    /// Reduced linear cost Zᵀ(P x_p + q), ny.
    pub q_y: DVector<f64>,
    /// Reduced inequality rows A_in Z, (m − EQ_ROWS)×ny.
    pub a_y: DMatrix<f64>,
    /// Reduced inequality bounds b_in − A_in x_p.
    pub b_y: DVector<f64>,
}

impl Reduction {
    /// Buffers for n joints, m constraint rows and `task_rows` task rows.
    pub fn new(n: usize, m: usize, task_rows: usize) -> Self {
        let nv = n + 6;
        let nx = nv + 6 * NUM_FEET;
        let k_max = task_rows + 12 + n;
        Self {
            n,
            nv,
            ny: n,
            pivot: None,
            other: None,
            lu_base: Lu6::new(),
            lu_wrench: Lu6::new(),
            beta_b: [0.0; 6],
            b_map: vec![0.0; 6 * n],
            beta_w: [0.0; 6],
            w_map: vec![0.0; 6 * n],
            v_map: [[0.0; 6]; 6],
            hh: vec![0.0; 6 * n],
            hh_diag: [0.0; 6],
            n_u: n,
            a_j0: vec![0.0; n],
            x_p: DVector::zeros(nx),
            dense: Vec::with_capacity(task_rows),
            nz_count: vec![0; task_rows],
            nz_last: vec![0; task_rows],
            g_task: vec![(0, 0.0); n],
            diag: vec![0.0; nx],
            lin: vec![0.0; nx],
            x_rows: vec![0.0; k_max * nx],
            x_xp: vec![0.0; k_max],
            weight: vec![0.0; k_max],
            grad: vec![0.0; k_max],
            g1: vec![0.0; k_max * n],
            h1: vec![0.0; k_max * 6],
            scaled: vec![0.0; k_max * n],
            scratch_k: vec![0.0; k_max],
            scratch_n: vec![0.0; n],
            n_explicit: vec![0.0; n * n],
            p_y: DMatrix::zeros(n, n),
            q_y: DVector::zeros(n),
            a_y: DMatrix::zeros(m - EQ_ROWS, n),
            b_y: DVector::zeros(m - EQ_ROWS),
        }
    }

    /// Eliminates the equality rows of `a`, `b` (rows 0..EQ_ROWS) and reduces the cost of `tasks`
    /// and the inequality rows of `constraints`. Returns false if the equality rows are rank
    /// deficient.
    pub fn eliminate(&mut self, tasks: &TaskStack, constraints: &Constraints) -> bool {
        #[cfg(target_arch = "x86_64")]
        if crate::kernels::has_avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            return unsafe { self.eliminate_avx2(tasks, constraints) };
        }
        self.eliminate_impl(tasks, constraints)
    }

    /// [`Reduction::eliminate`] compiled for AVX2 (4-wide vectors, the same operations).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn eliminate_avx2(&mut self, tasks: &TaskStack, constraints: &Constraints) -> bool {
        self.eliminate_impl(tasks, constraints)
    }

    #[inline(always)]
    fn eliminate_impl(&mut self, tasks: &TaskStack, constraints: &Constraints) -> bool {
        if !self.factor_maps(constraints) {
            return false;
        }
        self.particular();
        self.gather_rows(tasks, constraints);
        self.reduce_rows();
        self.reduced_cost(tasks);
        self.reduced_inequalities(constraints);
        true
    }

    /// Base, joint and wrench maps (B, β_b, S's QR, a_j0, W, V, β_w) from the equality rows.
    #[inline(always)]
    fn factor_maps(&mut self, c: &Constraints) -> bool {
        self.factor_base_map(c) && self.factor_double_support(c) && self.factor_wrench_map(c)
    }

    /// The pivot foot and the base map a_b = β_b + B a_j.
    #[inline(always)]
    fn factor_base_map(&mut self, c: &Constraints) -> bool {
        let n = self.n;
        let m = c.a.nrows();
        let a = c.a.as_slice();
        let at = |r: usize, col: usize| a[r + m * col];
        let b = &c.b;
        let contact = c.contact;
        // Pivot: the first foot in contact whose base block factors.
        self.pivot = None;
        self.other = None;
        for i in 0..NUM_FEET {
            if contact[i] && self.lu_base.factor(|r, col| at(6 + 6 * i + r, col)) {
                self.pivot = Some(i);
                break;
            }
        }
        let any_contact = contact.iter().any(|&x| x);
        if any_contact && self.pivot.is_none() {
            return false;
        }
        if let Some(p) = self.pivot {
            let o = 1 - p;
            if contact[o] {
                self.other = Some(o);
            }
        }
        // a_b = β_b + B a_j.
        let eq0 = match self.pivot {
            Some(p) => 6 + 6 * p,
            None => {
                if !self.lu_base.factor(at) {
                    return false;
                }
                0
            }
        };
        let mut v = [0.0; 6];
        for (k, vk) in v.iter_mut().enumerate() {
            *vk = b[eq0 + k];
        }
        self.lu_base.solve(&mut v);
        self.beta_b = v;
        for j in 0..n {
            for (k, vk) in v.iter_mut().enumerate() {
                *vk = -at(eq0 + k, 6 + j);
            }
            self.lu_base.solve(&mut v);
            self.b_map[6 * j..6 * j + 6].copy_from_slice(&v);
        }
        true
    }

    /// Double support: the joint accelerations a_j = a_j0 + (null space of S) that keep the
    /// other foot still.
    #[inline(always)]
    fn factor_double_support(&mut self, c: &Constraints) -> bool {
        let n = self.n;
        let m = c.a.nrows();
        let a = c.a.as_slice();
        let at = |r: usize, col: usize| a[r + m * col];
        let b = &c.b;
        // Double support: S a_j = s, S = J_j,o + J_b,o B; Householder QR of Sᵀ.
        self.a_j0.fill(0.0);
        self.n_u = n;
        if let Some(o) = self.other {
            if n < 6 {
                return false;
            }
            let r0 = 6 + 6 * o;
            let mut s = [0.0; 6];
            for (k, sk) in s.iter_mut().enumerate() {
                let mut val = b[r0 + k];
                for i in 0..6 {
                    val -= at(r0 + k, i) * self.beta_b[i];
                }
                *sk = val;
            }
            for j in 0..n {
                let bj = &self.b_map[6 * j..6 * j + 6];
                for k in 0..6 {
                    let mut val = at(r0 + k, 6 + j);
                    for i in 0..6 {
                        val += at(r0 + k, i) * bj[i];
                    }
                    self.hh[k * n + j] = val;
                }
            }
            if !householder_qr(&mut self.hh, &mut self.hh_diag, n) {
                return false;
            }
            // a_j0 = Q [R⁻ᵀ s; 0].
            let mut w = [0.0; 6];
            for i in 0..6 {
                let mut val = s[i];
                for (j, wj) in w.iter().enumerate().take(i) {
                    val -= self.hh[i * n + j] * wj;
                }
                w[i] = val / self.hh_diag[i];
            }
            self.a_j0[..6].copy_from_slice(&w);
            apply_q(&self.hh, &mut self.a_j0, n);
            self.n_u = n - 6;
        }
        true
    }

    /// The pivot foot's wrench map ŵ_p = β_w + W a_j + V ŵ_o.
    #[inline(always)]
    fn factor_wrench_map(&mut self, c: &Constraints) -> bool {
        let (n, nv) = (self.n, self.nv);
        let m = c.a.nrows();
        let a = c.a.as_slice();
        let at = |r: usize, col: usize| a[r + m * col];
        let b = &c.b;
        // ŵ_p = D_p⁻¹ (b_D − D_b β_b − (D_b B + D_j) a_j − D_o ŵ_o).
        if let Some(p) = self.pivot {
            let fc = nv + 6 * p;
            if !self.lu_wrench.factor(|r, col| at(r, fc + col)) {
                return false;
            }
            let mut v = [0.0; 6];
            for (r, vr) in v.iter_mut().enumerate() {
                let mut val = b[r];
                for i in 0..6 {
                    val -= at(r, i) * self.beta_b[i];
                }
                *vr = val;
            }
            self.lu_wrench.solve(&mut v);
            self.beta_w = v;
            for j in 0..n {
                let bj = &self.b_map[6 * j..6 * j + 6];
                for (r, vr) in v.iter_mut().enumerate() {
                    let mut val = at(r, 6 + j);
                    for i in 0..6 {
                        val += at(r, i) * bj[i];
                    }
                    *vr = -val;
                }
                self.lu_wrench.solve(&mut v);
                self.w_map[6 * j..6 * j + 6].copy_from_slice(&v);
            }
            if let Some(o) = self.other {
                let fo = nv + 6 * o;
                for k in 0..6 {
                    for (r, vr) in v.iter_mut().enumerate() {
                        *vr = -at(r, fo + k);
                    }
                    self.lu_wrench.solve(&mut v);
                    for r in 0..6 {
                        self.v_map[r][k] = v[r];
                    }
                }
            }
        }
        true
    }

    /// x_p = x(y = 0).
    #[inline(always)]
    fn particular(&mut self) {
        let mut x = std::mem::replace(&mut self.x_p, DVector::zeros(0));
        let a_j0 = std::mem::take(&mut self.a_j0);
        self.map_to_x(&a_j0, &[0.0; 6], &mut x);
        self.a_j0 = a_j0;
        self.x_p = x;
    }

    /// x from the joint accelerations a_j and the free wrench ŵ_o (double support).
    #[inline(always)]
    fn map_to_x(&self, a_j: &[f64], w_o: &[f64; 6], x: &mut DVector<f64>) {
        let (n, nv) = (self.n, self.nv);
        x.fill(0.0);
        let xs = x.as_mut_slice();
        xs[6..nv].copy_from_slice(a_j);
        let mut ab = self.beta_b;
        for (j, &aj) in a_j.iter().enumerate() {
            let bj = &self.b_map[6 * j..6 * j + 6];
            for i in 0..6 {
                ab[i] += bj[i] * aj;
            }
        }
        xs[..6].copy_from_slice(&ab);
        if let Some(p) = self.pivot {
            let mut w = self.beta_w;
            for (j, &aj) in a_j.iter().enumerate().take(n) {
                let wj = &self.w_map[6 * j..6 * j + 6];
                for i in 0..6 {
                    w[i] += wj[i] * aj;
                }
            }
            if let Some(o) = self.other {
                for i in 0..6 {
                    for k in 0..6 {
                        w[i] += self.v_map[i][k] * w_o[k];
                    }
                }
                xs[nv + 6 * o..nv + 6 * o + 6].copy_from_slice(w_o);
            }
            xs[nv + 6 * p..nv + 6 * p + 6].copy_from_slice(&w);
        }
    }

    /// Number of rows to reduce this tick: dense task rows, 12 coordinate rows, n rows of G.
    #[inline(always)]
    fn k(&self) -> usize {
        self.dense.len() + 12 + self.n
    }

    /// Classifies the task rows (zero, one entry → diagonal, dense) and gathers the rows X.
    #[inline(always)]
    fn gather_rows(&mut self, tasks: &TaskStack, c: &Constraints) {
        let (n, nv) = (self.n, self.nv);
        let t = tasks.t.as_slice();
        let rows_t = tasks.t.nrows();
        let nx = tasks.t.ncols();
        self.diag.copy_from_slice(tasks.d.as_slice());
        self.lin.fill(0.0);
        self.dense.clear();
        // Non-zeros per row (column sweep, branch-free) and the last non-zero column.
        let count = &mut self.nz_count[..rows_t];
        let last = &mut self.nz_last[..rows_t];
        count.fill(0);
        last.fill(0);
        for cc in 0..nx {
            let col = &t[cc * rows_t..(cc + 1) * rows_t];
            for ((cnt, lst), &v) in count.iter_mut().zip(last.iter_mut()).zip(col) {
                let nz = usize::from(v != 0.0);
                *cnt += nz;
                *lst = if nz == 1 { cc } else { *lst };
            }
        }
        for row in 0..rows_t {
            match count[row] {
                0 => {}
                1 => {
                    let col = last[row];
                    let v = t[row + rows_t * col];
                    self.diag[col] += v * v;
                    self.lin[col] -= v * tasks.r[row];
                }
                _ => self.dense.push(row),
            }
        }
        // Dense task rows that are exact multiples f·G_j of torque-map rows (the torque task,
        // in order) reuse the reduced G rows: (row, f) per G row, f = 0 when none.
        let g = c.g_tau.as_slice();
        self.g_task.fill((0, 0.0));
        let mut j = 0;
        let g_task = &mut self.g_task;
        self.dense.retain(|&row| {
            if j < n {
                if let Some(f) = exact_multiple(t, row, rows_t, g, j, n, nx) {
                    g_task[j] = (row, f);
                    j += 1;
                    return false;
                }
            }
            true
        });
        let kt = self.dense.len();
        let k = self.k();
        let x = &mut self.x_rows[..k * nx];
        x.fill(0.0);
        for cc in 0..nx {
            let col = &mut x[cc * k..(cc + 1) * k];
            for (dst, &src) in col.iter_mut().zip(&self.dense) {
                *dst = t[src + rows_t * cc];
            }
            col[kt + 12..].copy_from_slice(&g[cc * n..(cc + 1) * n]);
        }
        for i in 0..6 {
            x[i * k + kt + i] = 1.0;
        }
        if let Some(p) = self.pivot {
            for i in 0..6 {
                x[(nv + 6 * p + i) * k + kt + 6 + i] = 1.0;
            }
        }
        // X x_p.
        let xxp = &mut self.x_xp[..k];
        xxp.fill(0.0);
        for (cc, &xc) in self.x_p.iter().enumerate() {
            if xc != 0.0 {
                for (o, &v) in xxp.iter_mut().zip(&x[cc * k..(cc + 1) * k]) {
                    *o += v * xc;
                }
            }
        }
    }

    /// g1 = X_j + X_b B + X_p W (k×n), h1 = X_o + X_p V (k×6), then g1 ← g1 Q (double support).
    #[inline(always)]
    fn reduce_rows(&mut self) {
        let (n, nv) = (self.n, self.nv);
        let k = self.k();
        let x = &self.x_rows;
        let g1 = &mut self.g1[..k * n];
        // Rows with a non-zero base (resp. pivot-wrench) entry.
        let base = nz_range(&x[..6 * k], k);
        let fc = nv + 6 * self.pivot.unwrap_or(0);
        let wrench = nz_range(&x[fc * k..(fc + 6) * k], k);
        for j in 0..n {
            let out = &mut g1[j * k..(j + 1) * k];
            out.copy_from_slice(&x[(6 + j) * k..(7 + j) * k]);
            axpy6(out, &self.b_map[6 * j..6 * j + 6], &x[..6 * k], k, base);
            if self.pivot.is_some() {
                let xw = &x[fc * k..(fc + 6) * k];
                axpy6(out, &self.w_map[6 * j..6 * j + 6], xw, k, wrench);
            }
        }
        if let (Some(p), Some(o)) = (self.pivot, self.other) {
            let (fc, fo) = (nv + 6 * p, nv + 6 * o);
            let h1 = &mut self.h1[..k * 6];
            for kk in 0..6 {
                let out = &mut h1[kk * k..(kk + 1) * k];
                out.copy_from_slice(&x[(fo + kk) * k..(fo + kk + 1) * k]);
                for i in 0..6 {
                    axpy(out, self.v_map[i][kk], &x[(fc + i) * k..(fc + i + 1) * k]);
                }
            }
            // Rows times Q = H_0 ⋯ H_5: g ← g H_i (H_i = I − 2 v vᵀ on columns i..n).
            let w = &mut self.scratch_k[..k];
            for i in 0..6 {
                let v = &self.hh[i * n..(i + 1) * n];
                w.fill(0.0);
                for j in i..n {
                    axpy(w, v[j], &g1[j * k..(j + 1) * k]);
                }
                for j in i..n {
                    axpy(&mut g1[j * k..(j + 1) * k], -2.0 * v[j], w);
                }
            }
        }
    }

    /// P_y and q_y.
    #[inline(always)]
    fn reduced_cost(&mut self, tasks: &TaskStack) {
        let (n, nv, ny, n_u) = (self.n, self.nv, self.ny, self.n_u);
        let kt = self.dense.len();
        let k = self.k();
        // Rows in the cost: dense task rows (weight 1, gradient T x_p − r), base and pivot-wrench
        // coordinates (weight d'_c, gradient d'_c x_p,c + l_c), G rows (task rows f·G_j).
        let kw = k;
        for (r, &src) in self.dense.iter().enumerate() {
            self.weight[r] = 1.0;
            self.grad[r] = self.x_xp[r] - tasks.r[src];
        }
        for i in 0..6 {
            self.weight[kt + i] = self.diag[i];
            self.grad[kt + i] = self.diag[i] * self.x_p[i] + self.lin[i];
        }
        for i in 0..6 {
            let (w, gr) = match self.pivot {
                Some(p) => {
                    let c = nv + 6 * p + i;
                    (self.diag[c], self.diag[c] * self.x_p[c] + self.lin[c])
                }
                None => (0.0, 0.0),
            };
            self.weight[kt + 6 + i] = w;
            self.grad[kt + 6 + i] = gr;
        }
        // G rows standing for task rows f·G_j: weight f², gradient f (f G_j x_p − r).
        for j in 0..n {
            let (row, f) = self.g_task[j];
            let gk = kt + 12 + j;
            self.weight[gk] = f * f;
            self.grad[gk] = if f != 0.0 {
                f * (f * self.x_xp[gk] - tasks.r[row])
            } else {
                0.0
            };
        }
        let ds = self.other.is_some();
        let (g1, h1) = (&self.g1, &self.h1);
        let scaled = &mut self.scaled;
        for j in 0..ny {
            let col = y_col(g1, h1, ds, n_u, j, k);
            let out = &mut scaled[j * kw..(j + 1) * kw];
            for ((o, &v), &w) in out.iter_mut().zip(&col[..kw]).zip(&self.weight[..kw]) {
                *o = v * w;
            }
        }
        for j in 0..ny {
            let cj = &y_col(g1, h1, ds, n_u, j, k)[..kw];
            for i in 0..=j {
                let v = dot(&scaled[i * kw..(i + 1) * kw], cj);
                self.p_y[(i, j)] = v;
                self.p_y[(j, i)] = v;
            }
            self.q_y[j] = dot(cj, &self.grad[..kw]);
        }
        self.add_joint_cost();
    }

    /// The joint coordinates' regularisation in P_y and q_y: Σ_j d'_j N_jᵀ N_j and
    /// Nᵀ(d' a_j0 + l) (N = I outside double support), and the free wrench coordinates ŵ_o.
    #[inline(always)]
    fn add_joint_cost(&mut self) {
        let (n, nv, n_u) = (self.n, self.nv, self.n_u);
        let dj = &self.diag[6..nv];
        let lj = &self.lin[6..nv];
        let mut v = std::mem::take(&mut self.scratch_n);
        for j in 0..n {
            v[j] = dj[j] * self.a_j0[j] + lj[j];
        }
        if self.other.is_some() {
            apply_qt(&self.hh, &mut v, n);
            for j in 0..n_u {
                self.q_y[j] += v[6 + j];
            }
            let d0 = dj[0];
            if dj.iter().all(|&d| d == d0) {
                // NᵀN = I.
                for j in 0..n_u {
                    self.p_y[(j, j)] += d0;
                }
            } else {
                let ne = &mut self.n_explicit;
                for u in 0..n_u {
                    let col = &mut ne[u * n..(u + 1) * n];
                    col.fill(0.0);
                    col[6 + u] = 1.0;
                    apply_q(&self.hh, col, n);
                }
                for a in 0..n_u {
                    for b2 in 0..=a {
                        let mut s = 0.0;
                        for j in 0..n {
                            s += dj[j] * ne[a * n + j] * ne[b2 * n + j];
                        }
                        self.p_y[(a, b2)] += s;
                        if a != b2 {
                            self.p_y[(b2, a)] += s;
                        }
                    }
                }
            }
            // Free wrench coordinates ŵ_o (x_p = 0 there).
            if let Some(o) = self.other {
                for kk in 0..6 {
                    let c = nv + 6 * o + kk;
                    self.p_y[(n_u + kk, n_u + kk)] += self.diag[c];
                    self.q_y[n_u + kk] += self.lin[c];
                }
            }
        } else {
            for j in 0..n {
                self.p_y[(j, j)] += dj[j];
                self.q_y[j] += v[j];
            }
        }
        self.scratch_n = v;
    }

    /// A_y, b_y: cone rows C ŵ per foot and torque rows ±(G Z)_j / τ_max,j.
    #[inline(always)]
    fn reduced_inequalities(&mut self, c: &Constraints) {
        let (n, nv, ny, n_u) = (self.n, self.nv, self.ny, self.n_u);
        let kt = self.dense.len();
        let k = self.k();
        self.a_y.as_mut_slice().fill(0.0);
        let m_y = self.a_y.nrows();
        let ds = self.other.is_some();
        let (g1, h1) = (&self.g1, &self.h1);
        for i in 0..NUM_FEET {
            let fc = nv + 6 * i;
            for kr in 0..WRENCH_ROWS {
                let r = WRENCH_ROWS * i + kr;
                let mut bx = c.b[EQ_ROWS + r];
                for j in 0..6 {
                    bx -= c.cone_rows[i][(kr, j)] * self.x_p[fc + j];
                }
                self.b_y[r] = bx;
            }
            if self.pivot == Some(i) {
                let mut cone = [[0.0; 6]; WRENCH_ROWS];
                for (kr, row) in cone.iter_mut().enumerate() {
                    for (j, v) in row.iter_mut().enumerate() {
                        *v = c.cone_rows[i][(kr, j)];
                    }
                }
                let ay = self.a_y.as_mut_slice();
                for col in 0..ny {
                    let yc = y_col(g1, h1, ds, n_u, col, k);
                    let wz = &yc[kt + 6..kt + 12];
                    let out =
                        &mut ay[col * m_y + WRENCH_ROWS * i..col * m_y + WRENCH_ROWS * (i + 1)];
                    for (o, row) in out.iter_mut().zip(&cone) {
                        let mut v = 0.0;
                        for j in 0..6 {
                            v += row[j] * wz[j];
                        }
                        *o = v;
                    }
                }
            } else if self.other == Some(i) {
                for kk in 0..6 {
                    for kr in 0..WRENCH_ROWS {
                        self.a_y[(WRENCH_ROWS * i + kr, n_u + kk)] = c.cone_rows[i][(kr, kk)];
                    }
                }
            }
        }
        let t0 = TORQUE_ROW0 - EQ_ROWS;
        let gk = kt + 12;
        for j in 0..n {
            let scale = c.torque_scale[j];
            let gx = self.x_xp[gk + j];
            self.b_y[t0 + j] = c.b[TORQUE_ROW0 + j] - gx * scale;
            self.b_y[t0 + n + j] = c.b[TORQUE_ROW0 + n + j] + gx * scale;
        }
        for col in 0..ny {
            let yc = &y_col(g1, h1, ds, n_u, col, k)[gk..gk + n];
            let out = &mut self.a_y.as_mut_slice()[col * m_y + t0..col * m_y + t0 + 2 * n];
            for j in 0..n {
                let v = yc[j] * c.torque_scale[j];
                out[j] = v;
                out[n + j] = -v;
            }
        }
    }

    /// x = x_p + Z y.
    pub fn recover(&mut self, y: &[f64], x: &mut DVector<f64>) {
        let n = self.n;
        let mut a_j = std::mem::take(&mut self.scratch_n);
        let mut w_o = [0.0; 6];
        if self.other.is_some() {
            a_j.fill(0.0);
            a_j[6..].copy_from_slice(&y[..self.n_u]);
            apply_q(&self.hh, &mut a_j, n);
            for (a, &a0) in a_j.iter_mut().zip(&self.a_j0) {
                *a += a0;
            }
            w_o.copy_from_slice(&y[self.n_u..self.n_u + 6]);
        } else {
            a_j.copy_from_slice(&y[..n]);
        }
        self.map_to_x(&a_j, &w_o, x);
        self.scratch_n = a_j;
    }
}

/// Column `j` of the reduced rows (k entries): u-columns from g1 (after the 6 columns of the
/// other foot's rows in double support), ŵ_o columns from h1.
#[inline(always)]
fn y_col<'a>(g1: &'a [f64], h1: &'a [f64], ds: bool, n_u: usize, j: usize, k: usize) -> &'a [f64] {
    if !ds {
        &g1[j * k..(j + 1) * k]
    } else if j < n_u {
        &g1[(6 + j) * k..(7 + j) * k]
    } else {
        let kk = j - n_u;
        &h1[kk * k..(kk + 1) * k]
    }
}

/// f if task row `row` of `t` (column-major, `rows_t` rows) equals f·G_j exactly (G = `g`,
/// column-major n×nx), f ≠ 0 the quotient at the first non-zero of G_j or a neighbouring float.
#[inline(always)]
fn exact_multiple(
    t: &[f64],
    row: usize,
    rows_t: usize,
    g: &[f64],
    j: usize,
    n: usize,
    nx: usize,
) -> Option<f64> {
    let c0 = (0..nx).find(|&c| g[c * n + j] != 0.0)?;
    let f = t[c0 * rows_t + row] / g[c0 * n + j];
    if !(f != 0.0 && f.is_finite()) {
        return None;
    }
    // The quotient may be one ulp off the factor that produced the row: try its neighbours.
    let bits = f.to_bits();
    [f, f64::from_bits(bits + 1), f64::from_bits(bits - 1)]
        .into_iter()
        .find(|&f| (0..nx).all(|c| t[c * rows_t + row] == f * g[c * n + j]))
}

/// First and one past the last row (of k) with a non-zero entry in the column-major block `x`.
#[inline(always)]
fn nz_range(x: &[f64], k: usize) -> (usize, usize) {
    let (mut lo, mut hi) = (k, 0);
    for col in x.chunks_exact(k) {
        if let Some(r) = col.iter().position(|&v| v != 0.0) {
            lo = lo.min(r);
        }
        if let Some(r) = col.iter().rposition(|&v| v != 0.0) {
            hi = hi.max(r + 1);
        }
    }
    (lo.min(hi), hi)
}

/// out[r] += Σ_i f_i x_i[r] over rows lo..hi, x_i the 6 columns (stride k) of `x`.
#[inline(always)]
fn axpy6(out: &mut [f64], f: &[f64], x: &[f64], k: usize, (lo, hi): (usize, usize)) {
    let (x0, x1, x2) = (&x[lo..hi], &x[k + lo..k + hi], &x[2 * k + lo..2 * k + hi]);
    let (x3, x4, x5) = (
        &x[3 * k + lo..3 * k + hi],
        &x[4 * k + lo..4 * k + hi],
        &x[5 * k + lo..5 * k + hi],
    );
    let out = &mut out[lo..hi];
    let len = out.len();
    let (x0, x1, x2, x3, x4, x5) = (
        &x0[..len],
        &x1[..len],
        &x2[..len],
        &x3[..len],
        &x4[..len],
        &x5[..len],
    );
    for r in 0..len {
        out[r] +=
            f[0] * x0[r] + f[1] * x1[r] + f[2] * x2[r] + f[3] * x3[r] + f[4] * x4[r] + f[5] * x5[r];
    }
}

/// out += f · x (skipped when f = 0).
#[inline(always)]
fn axpy(out: &mut [f64], f: f64, x: &[f64]) {
    if f != 0.0 {
        for (o, &v) in out.iter_mut().zip(x) {
            *o += f * v;
        }
    }
}

/// Householder QR of `a` (n×6 column-major) in place: vector i (unit norm) on entries i..n of
/// column i, R above the diagonal, R's diagonal in `diag`. False if a diagonal is
/// ≤ RANK_TOL × the largest (rank < 6) or not finite.
#[inline(always)]
fn householder_qr(a: &mut [f64], diag: &mut [f64; 6], n: usize) -> bool {
    let mut dmax = 0.0_f64;
    for i in 0..6 {
        let (left, right) = a.split_at_mut((i + 1) * n);
        let col = &mut left[i * n + i..];
        let sigma = dot(col, col).sqrt();
        if !(sigma > 0.0 && sigma.is_finite()) {
            return false;
        }
        let alpha = if col[0] > 0.0 { -sigma } else { sigma };
        col[0] -= alpha;
        let vn = dot(col, col).sqrt();
        for v in col.iter_mut() {
            *v /= vn;
        }
        diag[i] = alpha;
        dmax = dmax.max(sigma);
        for j in 0..5 - i {
            let other = &mut right[j * n + i..(j + 1) * n];
            let f = -2.0 * dot(col, other);
            for (o, &v) in other.iter_mut().zip(col.iter()) {
                *o += f * v;
            }
        }
    }
    diag.iter().all(|d| d.abs() > RANK_TOL * dmax)
}

/// v ← Q v, Q = H_0 ⋯ H_5 (vectors of [`householder_qr`]).
#[inline(always)]
fn apply_q(hh: &[f64], v: &mut [f64], n: usize) {
    for i in (0..6).rev() {
        reflect(&hh[i * n + i..(i + 1) * n], &mut v[i..]);
    }
}

/// v ← Qᵀ v.
#[inline(always)]
fn apply_qt(hh: &[f64], v: &mut [f64], n: usize) {
    for i in 0..6 {
        reflect(&hh[i * n + i..(i + 1) * n], &mut v[i..]);
    }
}

/// v ← (I − 2 h hᵀ) v, ‖h‖ = 1.
#[inline(always)]
fn reflect(h: &[f64], v: &mut [f64]) {
    let f = -2.0 * dot(h, v);
    for (x, &hv) in v.iter_mut().zip(h) {
        *x += f * hv;
    }
}
