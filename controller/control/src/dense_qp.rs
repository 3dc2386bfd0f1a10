//! Dense strictly convex QP solver, Goldfarb–Idnani dual active-set method (as eiquadprog/TSID):
//!
//! `min ½ xᵀ H x + gᵀ x  s.t.  A x ≤ b`, H (n×n) symmetric positive definite, A (m×n).
//!
//! The method starts from the unconstrained minimum −H⁻¹g and adds violated constraints one at a
//! time, keeping the multipliers dual feasible (dropping a constraint whose multiplier would turn
//! negative); it ends at the exact optimum of the active set (no iteration tolerance), or proves
//! the problem infeasible (a violated constraint that no step can satisfy). The factorisation is
//! J = L⁻ᵀ Q (H = LLᵀ) with the active constraints' normals in the triangular R, updated by Givens
//! rotations: O(n²) per change of the active set.
//!
//! Warm start: constraints active at the previous solve are added first (when violated; only
//! their slacks are computed until none of them is violated). The optimum of a strictly convex
//! QP is unique, so this changes the path, not the result.
//! All buffers are allocated in [`DenseQp::new`]; [`DenseQp::solve`] allocates nothing.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::kernels::dot;

/// Why [`DenseQp::solve`] gave no solution.
#[derive(Debug, Error, Clone, Copy, PartialEq, Eq)]
pub enum DenseQpError {
    /// H is not (numerically) positive definite.
    #[error("the Hessian is not positive definite")]
    NotConvex,
    /// A violated constraint cannot be satisfied with the others active: no feasible point.
    #[error("the constraints are infeasible")]
    Infeasible,
    /// More active-set changes than the bound (10 (n + m)).
    #[error("iteration limit reached")]
    MaxIterations,
    /// Data or solution not finite, or dimensions differ from [`DenseQp::new`].
    #[error("non-finite or mis-sized data")]
    BadData,
}

/// Outcome of a successful solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DenseQpStats {
    /// Active-set changes (constraint additions and deletions).
    pub iterations: u32,
    /// Number of active constraints at the optimum.
    pub active: usize,
}

/// Goldfarb–Idnani solver for fixed sizes n (variables) and m (inequality rows).
#[derive(Debug, Clone)]
pub struct DenseQp {
    n: usize,
    m: usize,
    /// Cholesky factor L of H (lower, row-major n×n) and 1/L_ii.
    l: Vec<f64>,
    inv_diag: Vec<f64>,
    /// J (column-major n×n).
    j: Vec<f64>,
    /// R (upper triangular, column-major n×n; the first `q` columns are used).
    r: Vec<f64>,
    /// Active constraint indices, `q` of them.
    active: Vec<usize>,
    q: usize,
    /// Multipliers of the active constraints, u[q] the one of the constraint being added.
    u: Vec<f64>,
    /// Per constraint: active now.
    is_active: Vec<bool>,
    /// Per constraint: active at the end of the previous solve (warm start).
    was_active: Vec<bool>,
    x: Vec<f64>,
    /// Slacks s = b − A x.
    s: Vec<f64>,
    np: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    rv: Vec<f64>,
    r_norm: f64,
}

/// Tolerance on constraint violation (absolute, on A x ≤ b rows of order one).
const FEAS_TOL: f64 = 1e-10;
const EPS: f64 = f64::EPSILON;

impl DenseQp {
    /// Buffers for n variables and m rows.
    pub fn new(n: usize, m: usize) -> Self {
        Self {
            n,
            m,
            l: vec![0.0; n * n],
            inv_diag: vec![0.0; n],
            j: vec![0.0; n * n],
            r: vec![0.0; n * n],
            active: vec![0; n],
            q: 0,
            u: vec![0.0; n + 1],
            is_active: vec![false; m],
            was_active: vec![false; m],
            x: vec![0.0; n],
            s: vec![0.0; m],
            np: vec![0.0; n],
            d: vec![0.0; n],
            z: vec![0.0; n],
            rv: vec![0.0; n],
            r_norm: 1.0,
        }
    }

    /// Solution of the last successful solve, n.
    pub fn solution(&self) -> &[f64] {
        &self.x
    }

    /// Multiplier of row i at the last successful solve (0 if inactive).
    pub fn multiplier(&self, i: usize) -> f64 {
        self.active[..self.q]
            .iter()
            .position(|&a| a == i)
            .map_or(0.0, |k| self.u[k])
    }

    /// Forgets the warm-start active set.
    pub fn reset_warm_start(&mut self) {
        self.was_active.fill(false);
    }

    /// Solves the QP; on success the solution is in [`DenseQp::solution`].
    pub fn solve(
        &mut self,
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
    ) -> Result<DenseQpStats, DenseQpError> {
        #[cfg(target_arch = "x86_64")]
        if crate::kernels::has_avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            return unsafe { self.solve_avx2(h, g, a, b) };
        }
        self.solve_impl(h, g, a, b)
    }

    /// [`DenseQp::solve`] compiled for AVX2 (same operations in the same order).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn solve_avx2(
        &mut self,
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
    ) -> Result<DenseQpStats, DenseQpError> {
        self.solve_impl(h, g, a, b)
    }

    #[inline(always)]
    fn solve_impl(
        &mut self,
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
    ) -> Result<DenseQpStats, DenseQpError> {
        let (n, m) = (self.n, self.m);
        if h.shape() != (n, n) || g.len() != n || a.shape() != (m, n) || b.len() != m {
            return Err(DenseQpError::BadData);
        }
        self.factorise(h)?;
        // x = −H⁻¹ g = −J Jᵀ g.
        for jc in 0..n {
            let col = &self.j[jc * n..(jc + 1) * n];
            self.d[jc] = dot(col, g.as_slice());
        }
        self.x.fill(0.0);
        for (col, &dj) in self.j.chunks_exact(n).zip(&self.d) {
            for (x, &v) in self.x.iter_mut().zip(col) {
                *x -= v * dj;
            }
        }
        self.q = 0;
        self.u.fill(0.0);
        self.is_active.fill(false);
        self.r_norm = 1.0;
        let max_iter = 10 * (n + m) as u32;
        let mut iterations = 0u32;
        loop {
            // Step 1: the constraint to add: a violated one of the warm-start set (slacks of those
            // rows only), else the most violated of all (every slack).
            let p = match self.pick_warm(a, b) {
                Some(p) => p,
                None => {
                    self.slacks(a, b);
                    let Some(p) = self.pick_violated() else {
                        break;
                    };
                    p
                }
            };
            self.u[self.q] = 0.0;
            for k in 0..n {
                self.np[k] = -a[(p, k)];
            }
            // s_p in GI's form n_pᵀ x − b'_p with n_p = −A_p, b'_p = −b_p.
            let mut sp = self.s[p];
            loop {
                iterations += 1;
                if iterations > max_iter {
                    return Err(DenseQpError::MaxIterations);
                }
                self.directions();
                // Partial (dual) step t1 and the constraint to drop.
                let mut t1 = f64::INFINITY;
                let mut drop = None;
                for k in 0..self.q {
                    if self.rv[k] > 0.0 {
                        let t = self.u[k] / self.rv[k];
                        if t < t1 {
                            t1 = t;
                            drop = Some(k);
                        }
                    }
                }
                // Full (primal) step t2.
                let zz = dot(&self.z, &self.z);
                let znp = dot(&self.z, &self.np);
                let t2 = if zz > EPS && znp > 0.0 {
                    -sp / znp
                } else {
                    f64::INFINITY
                };
                let t = t1.min(t2);
                if !t.is_finite() {
                    return Err(DenseQpError::Infeasible);
                }
                for k in 0..self.q {
                    self.u[k] -= t * self.rv[k];
                }
                self.u[self.q] += t;
                if t2.is_infinite() {
                    // Dual step only.
                    if let Some(k) = drop {
                        self.delete(k);
                    }
                    continue;
                }
                for k in 0..n {
                    self.x[k] += t * self.z[k];
                }
                if t == t2 {
                    if !self.add(p) {
                        return Err(DenseQpError::Infeasible);
                    }
                    break;
                }
                if let Some(k) = drop {
                    self.delete(k);
                }
                // s_p = b_p − A_p x.
                sp = b[p] + dot(&self.np, &self.x);
            }
        }
        if !self.x.iter().all(|v| v.is_finite()) {
            return Err(DenseQpError::BadData);
        }
        self.was_active.copy_from_slice(&self.is_active);
        Ok(DenseQpStats {
            iterations,
            active: self.q,
        })
    }

    /// H = LLᵀ (L row-major, row-oriented so that every inner sum is a contiguous dot), then
    /// J = L⁻ᵀ (column k of L⁻¹ by forward substitution is row k of J).
    #[inline(always)]
    fn factorise(&mut self, h: &DMatrix<f64>) -> Result<(), DenseQpError> {
        let n = self.n;
        let l = &mut self.l;
        let inv = &mut self.inv_diag;
        let hs = h.as_slice();
        l.fill(0.0);
        for r in 0..n {
            for c in 0..=r {
                let v = hs[c * n + r] - dot(&l[r * n..r * n + c], &l[c * n..c * n + c]);
                if r == c {
                    if v.is_nan() || v <= 0.0 || v.is_infinite() {
                        return Err(DenseQpError::NotConvex);
                    }
                    let d = v.sqrt();
                    l[r * n + r] = d;
                    inv[r] = 1.0 / d;
                } else {
                    l[r * n + c] = v * inv[c];
                }
            }
        }
        self.j.fill(0.0);
        let m = &mut self.d; // column k of L⁻¹ (entries k..n)
        for k in 0..n {
            for r in k..n {
                let delta = if r == k { 1.0 } else { 0.0 };
                let v = (delta - dot(&l[r * n + k..r * n + r], &m[k..r])) * inv[r];
                m[r] = v;
                // J = (L⁻¹)ᵀ: J[k, r] = L⁻¹[r, k], column-major.
                self.j[r * n + k] = v;
            }
        }
        Ok(())
    }

    /// s = b − A x (column-major sweep).
    #[inline(always)]
    fn slacks(&mut self, a: &DMatrix<f64>, b: &DVector<f64>) {
        self.s.copy_from_slice(b.as_slice());
        let m = self.m;
        for (c, col) in a.as_slice().chunks_exact(m).enumerate() {
            let xc = self.x[c];
            for (s, &av) in self.s.iter_mut().zip(col) {
                *s -= av * xc;
            }
        }
    }

    /// Most violated inactive constraint of the warm-start set (its slack b_i − A_i x computed
    /// here, stored in `s`), if any.
    #[inline(always)]
    fn pick_warm(&mut self, a: &DMatrix<f64>, b: &DVector<f64>) -> Option<usize> {
        let (n, m) = (self.n, self.m);
        let a = a.as_slice();
        let mut best = None;
        let mut worst = -FEAS_TOL;
        for i in 0..m {
            if self.was_active[i] && !self.is_active[i] {
                let mut v = b[i];
                for c in 0..n {
                    v -= a[c * m + i] * self.x[c];
                }
                self.s[i] = v;
                if v < worst {
                    worst = v;
                    best = Some(i);
                }
            }
        }
        best
    }

    /// Most violated inactive constraint (after [`DenseQp::slacks`]).
    #[inline(always)]
    fn pick_violated(&self) -> Option<usize> {
        let mut best = None;
        let mut worst = -FEAS_TOL;
        for i in 0..self.m {
            if !self.is_active[i] && self.s[i] < worst {
                worst = self.s[i];
                best = Some(i);
            }
        }
        best
    }

    /// d = Jᵀ n_p, z = J₂ d₂ (columns q..n), r = R⁻¹ d₁.
    #[inline(always)]
    fn directions(&mut self) {
        let (n, q) = (self.n, self.q);
        for jc in 0..n {
            let col = &self.j[jc * n..(jc + 1) * n];
            self.d[jc] = dot(col, &self.np);
        }
        self.z.fill(0.0);
        for jc in q..n {
            let dj = self.d[jc];
            let col = &self.j[jc * n..(jc + 1) * n];
            for (z, &v) in self.z.iter_mut().zip(col) {
                *z += v * dj;
            }
        }
        for i in (0..q).rev() {
            let mut v = self.d[i];
            for k in i + 1..q {
                v -= self.r[k * n + i] * self.rv[k];
            }
            self.rv[i] = v / self.r[i * n + i];
        }
    }

    /// Adds constraint p (its d = Jᵀ n_p is current); false if it depends on the active ones.
    #[inline(always)]
    fn add(&mut self, p: usize) -> bool {
        let (n, q) = (self.n, self.q);
        for jc in (q + 1..n).rev() {
            let (cc, ss) = (self.d[jc - 1], self.d[jc]);
            let h = cc.hypot(ss);
            if h == 0.0 {
                continue;
            }
            self.d[jc] = 0.0;
            let (mut cc, mut ss) = (cc / h, ss / h);
            if cc < 0.0 {
                cc = -cc;
                ss = -ss;
                self.d[jc - 1] = -h;
            } else {
                self.d[jc - 1] = h;
            }
            let xny = ss / (1.0 + cc);
            let (left, right) = self.j.split_at_mut(jc * n);
            let a = &mut left[(jc - 1) * n..];
            let b = &mut right[..n];
            for k in 0..n {
                let (t1, t2) = (a[k], b[k]);
                a[k] = t1 * cc + t2 * ss;
                b[k] = xny * (t1 + a[k]) - t2;
            }
        }
        for i in 0..=q {
            self.r[q * n + i] = self.d[i];
        }
        if self.d[q].abs() <= EPS * self.r_norm {
            return false;
        }
        self.r_norm = self.r_norm.max(self.d[q].abs());
        self.active[q] = p;
        self.is_active[p] = true;
        self.q += 1;
        true
    }

    /// Removes the active constraint at position k and restores R upper triangular.
    #[inline(always)]
    fn delete(&mut self, k: usize) {
        let n = self.n;
        let q = self.q;
        self.is_active[self.active[k]] = false;
        for i in k..q - 1 {
            self.active[i] = self.active[i + 1];
            self.u[i] = self.u[i + 1];
            self.r.copy_within((i + 1) * n..(i + 2) * n, i * n);
        }
        self.u[q - 1] = self.u[q];
        self.u[q] = 0.0;
        for i in 0..n {
            self.r[(q - 1) * n + i] = 0.0;
        }
        self.q -= 1;
        let q = self.q;
        for jr in k..q {
            let (cc, ss) = (self.r[jr * n + jr], self.r[jr * n + jr + 1]);
            let h = cc.hypot(ss);
            if h == 0.0 {
                continue;
            }
            let (mut cc, mut ss) = (cc / h, ss / h);
            self.r[jr * n + jr + 1] = 0.0;
            if cc < 0.0 {
                self.r[jr * n + jr] = -h;
                cc = -cc;
                ss = -ss;
            } else {
                self.r[jr * n + jr] = h;
            }
            let xny = ss / (1.0 + cc);
            for c in jr + 1..q {
                let (t1, t2) = (self.r[c * n + jr], self.r[c * n + jr + 1]);
                self.r[c * n + jr] = t1 * cc + t2 * ss;
                self.r[c * n + jr + 1] = xny * (t1 + self.r[c * n + jr]) - t2;
            }
            let (left, right) = self.j.split_at_mut((jr + 1) * n);
            let a = &mut left[jr * n..];
            let b = &mut right[..n];
            for i in 0..n {
                let (t1, t2) = (a[i], b[i]);
                a[i] = t1 * cc + t2 * ss;
                b[i] = xny * (a[i] + t1) - t2;
            }
        }
    }
}
