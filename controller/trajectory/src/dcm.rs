//! ZMP / DCM / CoM trajectory in closed form (eq. 1–8; derivation in the crate doc).
//!
//! A plan is a sequence of segments, each with ZMP `r(τ) = E e^{−τ/b} + p(τ)` (`p` of degree ≤ 4,
//! `τ` time since the segment start):
//! - `InitialTransfer` (initial double support): quartic ZMP from the initial CoM ground
//!   projection (zero velocity) to the first stance heel, with the fifth coefficient chosen so
//!   that the DCM starts at the initial CoM (robot at rest: `ξ = x`, `ẋ = 0`).
//! - `SingleSupport{step}`: exponential heel-to-toe ZMP of eq. (2)–(3) on the stance foot.
//! - `DoubleSupport{step}`: cubic Hermite ZMP from the previous toe to the next heel, matching the
//!   ZMP velocity of both neighbouring single supports (ZMP is C¹ at nominal boundaries).
//! - `FinalTransfer`: cubic from the last toe to the midpoint of the final feet, zero end velocity.
//! - `Hold`: ZMP = DCM = final midpoint, forever; the CoM converges to it as `e^{−τ/b}`.
//!
//! The DCM coefficient `C` of every segment is computed backwards from the rest state
//! (`ξ_end = r_end`), so the DCM is continuous at every boundary; the CoM coefficient `D`
//! forwards from the initial (or current) CoM, so the CoM is continuous too.
//! All quantities are 2-D, world frame, metres (m/s, m/s²).

use nalgebra::{SMatrix, Vector2};

use crate::footsteps::Footstep;
use crate::poly::{vpoly_derivative_series, vpoly_eval, vpoly_zero, VPoly, NC};
use crate::{check_range, TrajectoryError};

/// Kind of a trajectory segment. `step` is the step index `k >= 1` (stance contact `C_k`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentKind {
    InitialTransfer,
    SingleSupport { step: usize },
    DoubleSupport { step: usize },
    FinalTransfer,
    Hold,
}

/// One closed-form segment (see module doc). Start time `t0` (s), `duration` (s, ∞ for `Hold`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub kind: SegmentKind,
    pub t0: f64,
    pub duration: f64,
    /// `b = sqrt(z0/g)` (s).
    pub b: f64,
    /// ZMP exponential coefficient `E` (m).
    pub zmp_exp: Vector2<f64>,
    /// ZMP polynomial `p` (m / s^i).
    pub zmp_poly: VPoly,
    dcm_poly: VPoly,
    com_poly: VPoly,
    /// DCM homogeneous coefficient `C` (m): `ξ = (E/2) e^{−τ/b} + q(τ) + C e^{τ/b}`.
    pub dcm_c: Vector2<f64>,
    /// CoM homogeneous coefficient `D` (m): `x = (E/2b) τ e^{−τ/b} + s(τ) + (C/2) e^{τ/b} + D e^{−τ/b}`.
    pub com_d: Vector2<f64>,
}

/// References at one instant (world frame, 2-D).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DcmState {
    pub p_W_dcm: Vector2<f64>,
    pub v_W_dcm: Vector2<f64>,
    pub p_W_zmp: Vector2<f64>,
    pub v_W_zmp: Vector2<f64>,
    pub p_W_com: Vector2<f64>,
    pub v_W_com: Vector2<f64>,
    pub a_W_com: Vector2<f64>,
    /// Index of the segment evaluated.
    pub segment: usize,
}

impl Segment {
    fn with_poly(
        kind: SegmentKind,
        t0: f64,
        duration: f64,
        b: f64,
        zmp_exp: Vector2<f64>,
        p: VPoly,
    ) -> Self {
        let q = vpoly_derivative_series(&p, b);
        let s = vpoly_derivative_series(&q, -b);
        Self {
            kind,
            t0,
            duration,
            b,
            zmp_exp,
            zmp_poly: p,
            dcm_poly: q,
            com_poly: s,
            dcm_c: Vector2::zeros(),
            com_d: Vector2::zeros(),
        }
    }

    /// Exponential ZMP of eq. (2) with the corrected coefficients (3): `r(0) = r1`, `r(T) = r2`.
    pub fn single_support(
        step: usize,
        t0: f64,
        duration: f64,
        b: f64,
        r1: Vector2<f64>,
        r2: Vector2<f64>,
    ) -> Self {
        let sigma = (duration / b).exp();
        let a = (r2 - r1) * (sigma / (1.0 - sigma));
        let mut p = vpoly_zero();
        p[0] = r1 - a;
        Self::with_poly(SegmentKind::SingleSupport { step }, t0, duration, b, a, p)
    }

    /// Cubic Hermite ZMP from `(ra, va)` to `(rb, vb)` over `duration`.
    #[allow(clippy::too_many_arguments)]
    pub fn hermite(
        kind: SegmentKind,
        t0: f64,
        duration: f64,
        b: f64,
        ra: Vector2<f64>,
        va: Vector2<f64>,
        rb: Vector2<f64>,
        vb: Vector2<f64>,
    ) -> Self {
        let t = duration;
        let mut p = vpoly_zero();
        p[0] = ra;
        p[1] = va;
        p[2] = (3.0 * (rb - ra) - (2.0 * va + vb) * t) / (t * t);
        p[3] = (2.0 * (ra - rb) + (va + vb) * t) / (t * t * t);
        Self::with_poly(kind, t0, duration, b, Vector2::zeros(), p)
    }

    /// Constant ZMP = DCM = `r` from `t0` on.
    pub fn hold(t0: f64, b: f64, r: Vector2<f64>) -> Self {
        let mut p = vpoly_zero();
        p[0] = r;
        Self::with_poly(SegmentKind::Hold, t0, f64::INFINITY, b, Vector2::zeros(), p)
    }

    /// ZMP position and velocity at `tau`.
    pub fn zmp(&self, tau: f64) -> (Vector2<f64>, Vector2<f64>) {
        let em = (-tau / self.b).exp();
        let (p, v, _) = vpoly_eval(&self.zmp_poly, tau);
        (self.zmp_exp * em + p, v - self.zmp_exp * (em / self.b))
    }

    fn growing(&self, tau: f64) -> f64 {
        // C = 0 on the infinite Hold segment: never evaluate e^{τ/b} there (overflow → NaN).
        if self.dcm_c == Vector2::zeros() {
            0.0
        } else {
            (tau / self.b).exp()
        }
    }

    /// DCM position and velocity at `tau` (exact solution of (1)).
    pub fn dcm(&self, tau: f64) -> (Vector2<f64>, Vector2<f64>) {
        let b = self.b;
        let em = (-tau / b).exp();
        let ep = self.growing(tau);
        let (q, qd, _) = vpoly_eval(&self.dcm_poly, tau);
        (
            self.zmp_exp * (0.5 * em) + q + self.dcm_c * ep,
            q_dot(qd, self.zmp_exp, em, b) + self.dcm_c * (ep / b),
        )
    }

    /// CoM position, velocity, acceleration at `tau` (exact solution of `ẋ = (ξ − x)/b`).
    pub fn com(&self, tau: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        let b = self.b;
        let em = (-tau / b).exp();
        let ep = self.growing(tau);
        let (s, sd, _) = vpoly_eval(&self.com_poly, tau);
        let k = self.zmp_exp / (2.0 * b);
        let x = k * (tau * em) + s + self.dcm_c * (0.5 * ep) + self.com_d * em;
        let xd = k * (em - tau * em / b) + sd + self.dcm_c * (0.5 * ep / b) - self.com_d * (em / b);
        let (_, xid) = self.dcm(tau);
        let xdd = (xid - xd) / b;
        (x, xd, xdd)
    }

    /// Sets `C` so that `ξ(duration) = xi_end`; returns `ξ(0)`.
    pub fn set_dcm_end(&mut self, xi_end: Vector2<f64>) -> Vector2<f64> {
        if !self.duration.is_finite() {
            // Hold: ξ = r forever (C = 0); `xi_end` is ignored.
            self.dcm_c = Vector2::zeros();
            return self.dcm_poly[0];
        }
        let b = self.b;
        let t = self.duration;
        let em = (-t / b).exp();
        let (q_t, _, _) = vpoly_eval(&self.dcm_poly, t);
        self.dcm_c = (xi_end - self.zmp_exp * (0.5 * em) - q_t) * em;
        self.zmp_exp * 0.5 + self.dcm_poly[0] + self.dcm_c
    }

    /// Sets `D` so that `x(0) = x_start`; returns `x(duration)` (or `x_start` for `Hold`).
    pub fn set_com_start(&mut self, x_start: Vector2<f64>) -> Vector2<f64> {
        self.com_d = x_start - self.com_poly[0] - self.dcm_c * 0.5;
        if self.duration.is_finite() {
            self.com(self.duration).0
        } else {
            x_start
        }
    }

    /// End time `t0 + duration` (s).
    pub fn t_end(&self) -> f64 {
        self.t0 + self.duration
    }

    /// Re-plans a polynomial segment (`E = 0`, e.g. a double support) so that its DCM starts at
    /// `xi_start` and still ends at `xi_end` (m, world), by adding the ZMP correction
    /// `c ψ(τ)`, `ψ(τ) = τ (T − τ)³` (per axis), to its ZMP polynomial. `ψ(0) = 0`,
    /// `ψ(T) = ψ'(T) = ψ''(T) = 0`: the ZMP stays continuous at both ends and C¹ at the end (a
    /// kink at the start only); the correction is early in the segment (peak at T/4), while the
    /// trailing foot still carries the load. Derivation: integrating (1) backwards, `ξ(0) = e^{−T/b} ξ(T) +
    /// (1/b) ∫₀ᵀ e^{−s/b} r(s) ds` (the final-value form (7) with (8), for any ZMP), which is
    /// affine in `c`: `c = (ξ_start − ξ(0)|_{c=0}) / s_ψ`, `s_ψ = (1/b) ∫₀ᵀ e^{−s/b} ψ(s) ds`
    /// (> 0), computed exactly from the segment's closed form. The largest ZMP shift is
    /// `|c| ψ_max`, `ψ_max = ψ(T/4) = 27T⁴/256`; if it exceeds `max_shift` (m), `c` is scaled
    /// down to it (the DCM then starts between the old start and `xi_start`). Returns the ZMP
    /// correction peak `c ψ_max` applied (m, per axis). Does not allocate; `E ≠ 0` segments
    /// (single support) and infinite ones are left unchanged (returns zero).
    pub fn absorb_dcm_start(
        &mut self,
        xi_start: Vector2<f64>,
        xi_end: Vector2<f64>,
        max_shift: f64,
    ) -> Vector2<f64> {
        let t = self.duration;
        if !t.is_finite() || t <= 0.0 || self.zmp_exp != Vector2::zeros() {
            return Vector2::zeros();
        }
        let xi0 = self.set_dcm_end(xi_end);
        // ψ(τ) = T³ τ − 3T² τ² + 3T τ³ − τ⁴ on both axes.
        let mut psi = vpoly_zero();
        psi[1] = Vector2::repeat(t * t * t);
        psi[2] = Vector2::repeat(-3.0 * t * t);
        psi[3] = Vector2::repeat(3.0 * t);
        psi[4] = Vector2::repeat(-1.0);
        let mut unit = Segment::with_poly(self.kind, self.t0, t, self.b, Vector2::zeros(), psi);
        let s_psi = unit.set_dcm_end(Vector2::zeros()).x;
        if !(s_psi.is_finite() && s_psi > 0.0) {
            return Vector2::zeros();
        }
        let psi_max = 27.0 * t * t * t * t / 256.0;
        let mut c = (xi_start - xi0) / s_psi;
        let peak = c.norm() * psi_max;
        if peak > max_shift {
            c *= max_shift / peak;
        }
        if !(c.x.is_finite() && c.y.is_finite()) {
            return Vector2::zeros();
        }
        let mut p = self.zmp_poly;
        for (pi, qi) in p.iter_mut().zip(psi.iter()) {
            *pi += qi.component_mul(&c);
        }
        *self = Segment::with_poly(self.kind, self.t0, t, self.b, Vector2::zeros(), p);
        self.set_dcm_end(xi_end);
        c * psi_max
    }
}

/// `d/dτ [(E/2) e^{−τ/b} + q(τ)]`.
fn q_dot(qd: Vector2<f64>, e: Vector2<f64>, em: f64, b: f64) -> Vector2<f64> {
    qd - e * (0.5 * em / b)
}

/// Initial transfer: quartic ZMP with `r(0) = x0`, `ṙ(0) = 0`, `r(T) = rb`, `ṙ(T) = vb` and
/// `ξ(0) = x0` given `ξ(T) = xi_t` (5 linear conditions per axis).
pub fn initial_transfer(
    t0: f64,
    duration: f64,
    b: f64,
    x0: Vector2<f64>,
    rb: Vector2<f64>,
    vb: Vector2<f64>,
    xi_t: Vector2<f64>,
) -> Result<Segment, TrajectoryError> {
    let t = duration;
    let em = (-t / b).exp();
    let mut m = SMatrix::<f64, 5, 5>::zeros();
    for j in 0..NC {
        let mut unit = vpoly_zero();
        unit[j] = Vector2::new(1.0, 0.0);
        let (pt, vt, _) = vpoly_eval(&unit, t);
        let q = vpoly_derivative_series(&unit, b);
        let (qt, _, _) = vpoly_eval(&q, t);
        m[(0, j)] = if j == 0 { 1.0 } else { 0.0 };
        m[(1, j)] = if j == 1 { 1.0 } else { 0.0 };
        m[(2, j)] = pt.x;
        m[(3, j)] = vt.x;
        m[(4, j)] = q[0].x - qt.x * em;
    }
    let mut rhs = SMatrix::<f64, 5, 2>::zeros();
    let r4 = x0 - xi_t * em;
    for a in 0..2 {
        rhs[(0, a)] = x0[a];
        rhs[(1, a)] = 0.0;
        rhs[(2, a)] = rb[a];
        rhs[(3, a)] = vb[a];
        rhs[(4, a)] = r4[a];
    }
    let sol = m
        .lu()
        .solve(&rhs)
        .ok_or(TrajectoryError::InvalidParameter {
            name: "initial_transfer_duration",
            value: duration,
            reason: "initial ZMP transfer system is singular",
        })?;
    let mut p = vpoly_zero();
    for (j, c) in p.iter_mut().enumerate() {
        *c = Vector2::new(sol[(j, 0)], sol[(j, 1)]);
    }
    let mut seg = Segment::with_poly(
        SegmentKind::InitialTransfer,
        t0,
        duration,
        b,
        Vector2::zeros(),
        p,
    );
    seg.set_dcm_end(xi_t);
    Ok(seg)
}

/// ZMP offsets on the sole (m, foot yaw frame): heel point `r1` and toe point `r2` of the
/// single-support ZMP. `inward_y` shifts both towards the other foot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZmpOffsets {
    pub heel_x: f64,
    pub toe_x: f64,
    pub inward_y: f64,
}

impl ZmpOffsets {
    /// Heel ZMP point `r1` of a footstep (world).
    pub fn p_W_heel(&self, f: &Footstep) -> Vector2<f64> {
        f.p_W_point(Vector2::new(self.heel_x, -f.foot.side() * self.inward_y))
    }
    /// Toe ZMP point `r2` of a footstep (world).
    pub fn p_W_toe(&self, f: &Footstep) -> Vector2<f64> {
        f.p_W_point(Vector2::new(self.toe_x, -f.foot.side() * self.inward_y))
    }
    /// Inverse of [`p_W_heel`](Self::p_W_heel): sole position whose heel ZMP is `p_W_heel`, for `yaw`.
    pub fn footstep_from_heel(
        &self,
        foot: crate::Foot,
        yaw: f64,
        p_W_heel: Vector2<f64>,
    ) -> Footstep {
        let f = Footstep {
            foot,
            p_W: Vector2::zeros(),
            yaw,
        };
        Footstep {
            foot,
            p_W: p_W_heel - f.rotation() * Vector2::new(self.heel_x, -foot.side() * self.inward_y),
            yaw,
        }
    }
}

/// Walking schedule: contacts `C_0..C_{K+1}` and, for each step `k = 1..K` (index `k`; index 0
/// unused), single-support start time, duration and ZMP start point. Double support lasts
/// `ds_duration` between steps; the plan starts at `t_start` with `initial_duration` and ends with
/// `final_duration` of transfer to rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    pub contacts: Vec<Footstep>,
    pub ss_t0: Vec<f64>,
    pub ss_duration: Vec<f64>,
    pub ss_zmp_start: Vec<Vector2<f64>>,
    pub t_start: f64,
    pub initial_duration: f64,
    pub ds_duration: f64,
    pub final_duration: f64,
}

impl Schedule {
    /// Number of steps `K`.
    pub fn steps(&self) -> usize {
        self.contacts.len().saturating_sub(2)
    }

    /// Checks sizes, durations and time ordering; the error names the field.
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        let k = self.steps();
        let bad = |name: &'static str, reason: &'static str| {
            Err(TrajectoryError::InvalidInput { name, reason })
        };
        if k == 0 {
            return bad("schedule.contacts", "needs at least 3 contacts (one step)");
        }
        if self.ss_t0.len() != k + 1
            || self.ss_duration.len() != k + 1
            || self.ss_zmp_start.len() != k + 1
        {
            return bad(
                "schedule",
                "ss_t0 / ss_duration / ss_zmp_start must have K + 1 entries",
            );
        }
        check_range(
            "schedule.initial_duration",
            self.initial_duration,
            1e-3,
            100.0,
        )?;
        check_range("schedule.final_duration", self.final_duration, 1e-3, 100.0)?;
        if (self.t_start + self.initial_duration - self.ss_t0[1]).abs() > 1e-9 {
            return bad(
                "schedule.ss_t0",
                "ss_t0[1] must be t_start + initial_duration",
            );
        }
        for i in 1..=k {
            check_range("schedule.ss_duration", self.ss_duration[i], 1e-3, 100.0)?;
            if i < k && self.ss_t0[i + 1] <= self.ss_end(i) {
                return bad("schedule.ss_t0", "steps overlap (no double support)");
            }
            if !(self.ss_t0[i].is_finite() && self.ss_zmp_start[i].iter().all(|v| v.is_finite())) {
                return bad("schedule", "not finite");
            }
        }
        Ok(())
    }
    /// Nominal timing: `ss_t0[1] = t_start + initial_duration`, then `ss_duration + ds_duration` apart.
    pub fn nominal(
        contacts: Vec<Footstep>,
        zmp: &ZmpOffsets,
        t_start: f64,
        initial_duration: f64,
        ss_duration: f64,
        ds_duration: f64,
        final_duration: f64,
    ) -> Self {
        let k = contacts.len().saturating_sub(2);
        let mut ss_t0 = vec![0.0; k + 1];
        let ss_dur = vec![ss_duration; k + 1];
        let mut zs = vec![Vector2::zeros(); k + 1];
        for i in 1..=k {
            ss_t0[i] = t_start + initial_duration + (i - 1) as f64 * (ss_duration + ds_duration);
            zs[i] = zmp.p_W_heel(&contacts[i]);
        }
        Self {
            contacts,
            ss_t0,
            ss_duration: ss_dur,
            ss_zmp_start: zs,
            t_start,
            initial_duration,
            ds_duration,
            final_duration,
        }
    }
    /// Copies `other` into `self` without allocating when both have the same number of steps
    /// (derived `clone_from` would allocate).
    pub fn copy_from(&mut self, other: &Schedule) {
        if self.contacts.len() != other.contacts.len() || self.ss_t0.len() != other.ss_t0.len() {
            *self = other.clone();
            return;
        }
        self.contacts.copy_from_slice(&other.contacts);
        self.ss_t0.copy_from_slice(&other.ss_t0);
        self.ss_duration.copy_from_slice(&other.ss_duration);
        self.ss_zmp_start.copy_from_slice(&other.ss_zmp_start);
        self.t_start = other.t_start;
        self.initial_duration = other.initial_duration;
        self.ds_duration = other.ds_duration;
        self.final_duration = other.final_duration;
    }
    /// Landing time of step `k` (end of its single support).
    pub fn ss_end(&self, k: usize) -> f64 {
        self.ss_t0[k] + self.ss_duration[k]
    }
}

/// Closed-form ZMP/DCM/CoM plan over a [`Schedule`]. Segment layout (K steps): 0 initial
/// transfer, `2k−1` single support of step `k`, `2k` double support after step `k` (`2K` is the
/// final transfer), `2K+1` hold.
#[derive(Debug, Clone, PartialEq)]
pub struct DcmPlan {
    pub b: f64,
    pub segments: Vec<Segment>,
    zmp: ZmpOffsets,
}

impl DcmPlan {
    /// Index of the single-support segment of step `k`.
    pub fn ss_index(k: usize) -> usize {
        2 * k - 1
    }

    /// Builds the full plan (allocates). `x0`: initial CoM ground projection (m, world).
    pub fn new(
        b: f64,
        zmp: ZmpOffsets,
        schedule: &Schedule,
        x0: Vector2<f64>,
    ) -> Result<Self, TrajectoryError> {
        check_range("b", b, 1e-3, 10.0)?;
        if !(x0.x.is_finite() && x0.y.is_finite()) {
            return Err(TrajectoryError::InvalidInput {
                name: "x0",
                reason: "not finite",
            });
        }
        schedule.validate()?;
        let k = schedule.steps();
        let placeholder = Segment::hold(schedule.t_start, b, x0);
        let mut plan = Self {
            b,
            segments: vec![placeholder; 2 * k + 2],
            zmp,
        };
        plan.rebuild_from(schedule, 1)?;
        let s1 = plan.segments[1];
        let (_, v1) = s1.zmp(0.0);
        let xi1 = s1.dcm(0.0).0;
        plan.segments[0] = initial_transfer(
            schedule.t_start,
            schedule.initial_duration,
            b,
            x0,
            schedule.ss_zmp_start[1],
            v1,
            xi1,
        )?;
        plan.propagate_com(0, x0);
        Ok(plan)
    }

    /// A standing plan: one `Hold` segment at `r` (ZMP = DCM = CoM = `r`).
    pub fn standing(b: f64, zmp: ZmpOffsets, t0: f64, r: Vector2<f64>) -> Self {
        let mut s = Segment::hold(t0, b, r);
        s.set_com_start(r);
        Self {
            b,
            segments: vec![s],
            zmp,
        }
    }

    /// Rebuilds segments from the single support of step `k0` to the end from `schedule` and
    /// recomputes their DCM backwards from rest. Does not allocate. CoM coefficients are not
    /// touched: call [`propagate_com`](Self::propagate_com) next.
    pub fn rebuild_from(&mut self, schedule: &Schedule, k0: usize) -> Result<(), TrajectoryError> {
        let b = self.b;
        let kk = schedule.steps();
        if k0 == 0 || k0 > kk || self.segments.len() != 2 * kk + 2 || schedule.ss_t0.len() != kk + 1
        {
            return Err(TrajectoryError::InvalidInput {
                name: "k0",
                reason: "step index or schedule size does not match the plan",
            });
        }
        let c = &schedule.contacts;
        let z = self.zmp;
        #[allow(clippy::needless_range_loop)]
        for k in k0..=kk {
            let t0 = schedule.ss_t0[k];
            let dur = schedule.ss_duration[k];
            self.segments[2 * k - 1] =
                Segment::single_support(k, t0, dur, b, schedule.ss_zmp_start[k], z.p_W_toe(&c[k]));
        }
        for k in k0..=kk {
            let ss = self.segments[2 * k - 1];
            let (ra, va) = ss.zmp(ss.duration);
            let t0 = ss.t_end();
            self.segments[2 * k] = if k < kk {
                let next = self.segments[2 * k + 1];
                let (rb, vb) = next.zmp(0.0);
                Segment::hermite(
                    SegmentKind::DoubleSupport { step: k },
                    t0,
                    next.t0 - t0,
                    b,
                    ra,
                    va,
                    rb,
                    vb,
                )
            } else {
                let rf = 0.5 * (c[kk].p_W + c[kk + 1].p_W);
                Segment::hermite(
                    SegmentKind::FinalTransfer,
                    t0,
                    schedule.final_duration,
                    b,
                    ra,
                    va,
                    rf,
                    Vector2::zeros(),
                )
            };
        }
        let fin = self.segments[2 * kk];
        let rf = fin.zmp(fin.duration).0;
        self.segments[2 * kk + 1] = Segment::hold(fin.t_end(), b, rf);
        let mut xi = rf;
        for j in ((2 * k0 - 1)..=(2 * kk + 1)).rev() {
            xi = self.segments[j].set_dcm_end(xi);
        }
        Ok(())
    }

    /// Sets the CoM coefficients from segment `j0` on, with CoM `x_start` at its start.
    pub fn propagate_com(&mut self, j0: usize, x_start: Vector2<f64>) {
        let mut x = x_start;
        for s in self.segments[j0..].iter_mut() {
            x = s.set_com_start(x);
        }
    }

    /// Index of the segment active at time `t` (the first one before `t0` of the plan, the last
    /// after its end).
    pub fn segment_at(&self, t: f64) -> usize {
        let n = self.segments.partition_point(|s| s.t0 <= t);
        n.saturating_sub(1)
    }

    /// All references at time `t` (s). Valid for `t` after the last re-plan.
    pub fn evaluate(&self, t: f64) -> DcmState {
        let j = self.segment_at(t);
        let s = &self.segments[j];
        let tau = (t - s.t0).clamp(0.0, s.duration);
        let (p_W_dcm, v_W_dcm) = s.dcm(tau);
        let (p_W_zmp, v_W_zmp) = s.zmp(tau);
        let (p_W_com, v_W_com, a_W_com) = s.com(tau);
        DcmState {
            p_W_dcm,
            v_W_dcm,
            p_W_zmp,
            v_W_zmp,
            p_W_com,
            v_W_com,
            a_W_com,
            segment: j,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const B: f64 = 0.2324;

    #[test]
    fn single_support_zmp_boundary_conditions_and_dcm_ode() {
        let r1 = Vector2::new(-0.02, 0.07);
        let r2 = Vector2::new(0.05, 0.08);
        let mut s = Segment::single_support(1, 0.0, 0.72, B, r1, r2);
        assert!((s.zmp(0.0).0 - r1).norm() < 1e-12);
        assert!((s.zmp(0.72).0 - r2).norm() < 1e-12);
        let xi_t = Vector2::new(0.1, 0.0);
        let xi0 = s.set_dcm_end(xi_t);
        assert!((s.dcm(0.72).0 - xi_t).norm() < 1e-12);
        assert!((s.dcm(0.0).0 - xi0).norm() < 1e-12);
        // eq. (9) in the midpoint form ξ_T = m + σ (ξ0 − m)
        let m = 0.5 * (r1 + r2);
        let sigma = (0.72 / B).exp();
        assert!((m + sigma * (xi0 - m) - xi_t).norm() < 1e-12);
        for i in 0..=100 {
            let tau = 0.72 * i as f64 / 100.0;
            let (xi, xid) = s.dcm(tau);
            let (r, rd) = s.zmp(tau);
            assert!((xid - (xi - r) / B).norm() < 1e-9);
            let h = 1e-6;
            let fd = (s.zmp(tau + h).0 - s.zmp(tau - h).0) / (2.0 * h);
            assert!((fd - rd).norm() < 1e-6);
        }
    }

    #[test]
    fn com_solves_its_ode() {
        let mut s = Segment::hermite(
            SegmentKind::DoubleSupport { step: 1 },
            0.0,
            0.5,
            B,
            Vector2::new(0.0, 0.1),
            Vector2::new(0.3, 0.0),
            Vector2::new(0.1, -0.1),
            Vector2::new(0.2, 0.1),
        );
        s.set_dcm_end(Vector2::new(0.12, -0.05));
        s.set_com_start(Vector2::new(0.01, 0.02));
        let mut e = Segment::single_support(
            2,
            0.0,
            0.7,
            B,
            Vector2::new(0.0, 0.0),
            Vector2::new(0.07, 0.0),
        );
        e.set_dcm_end(Vector2::new(0.2, 0.0));
        e.set_com_start(Vector2::new(0.01, 0.0));
        for seg in [s, e] {
            assert!((seg.com(0.0).0 - Vector2::new(0.01, seg.com(0.0).0.y)).norm() < 1e-12);
            for i in 0..=50 {
                let tau = seg.duration * i as f64 / 50.0;
                let (x, xd, xdd) = seg.com(tau);
                let (xi, _) = seg.dcm(tau);
                assert!((xd - (xi - x) / B).norm() < 1e-9, "{tau}");
                let h = 1e-6;
                let fd = (seg.com(tau + h).1 - seg.com(tau - h).1) / (2.0 * h);
                if tau > h && tau < seg.duration - h {
                    assert!((fd - xdd).norm() < 1e-5);
                }
            }
        }
    }

    /// `absorb_dcm_start`: the DCM starts at the given point and still ends where it did, the
    /// ZMP keeps its start, end and end velocity, (1) holds, the correction is `c ψ(τ)` with
    /// the predicted peak, and a bounded correction stays within its bound.
    #[test]
    fn absorbed_dcm_start_boundary_conditions_and_continuity() {
        let (ra, va) = (Vector2::new(0.30, -0.065), Vector2::new(0.25, 0.0));
        let (rb, vb) = (Vector2::new(0.38, 0.335), Vector2::new(0.05, 0.0));
        let t = 0.24;
        let kind = SegmentKind::DoubleSupport { step: 5 };
        let base = Segment::hermite(kind, 1.0, t, B, ra, va, rb, vb);
        let xi_end = Vector2::new(0.40, 0.313);
        let xi_start = Vector2::new(0.33, 0.292);
        let mut s = base;
        let peak = s.absorb_dcm_start(xi_start, xi_end, 1.0);
        assert!((s.dcm(0.0).0 - xi_start).norm() < 1e-12);
        assert!((s.dcm(t).0 - xi_end).norm() < 1e-12);
        let (z0, z0b) = (s.zmp(0.0), base.zmp(0.0));
        let (zt, ztb) = (s.zmp(t), base.zmp(t));
        assert!((z0.0 - z0b.0).norm() < 1e-12);
        assert!((zt.0 - ztb.0).norm() < 1e-12 && (zt.1 - ztb.1).norm() < 1e-9);
        // The correction is c ψ(τ), ψ(τ) = τ (T − τ)³, largest at T/4 with the returned value.
        let c = peak / (27.0 * t * t * t * t / 256.0);
        let mut largest: f64 = 0.0;
        for i in 0..=240 {
            let tau = t * i as f64 / 240.0;
            let (xi, xid) = s.dcm(tau);
            let (r, _) = s.zmp(tau);
            assert!((xid - (xi - r) / B).norm() < 1e-9, "(1) at {tau}");
            let d = r - base.zmp(tau).0;
            let psi = tau * (t - tau).powi(3);
            assert!((d - c * psi).norm() < 1e-10, "shape at {tau}");
            largest = largest.max(d.norm());
        }
        assert!((largest - peak.norm()).abs() < 1e-3 * peak.norm());
        // Backward integration of (1): ξ(0) = e^{−T/b} ξ(T) + (1/b) ∫ e^{−s/b} r(s) ds.
        let n = 20_000;
        let h = t / n as f64;
        let mut integral = Vector2::zeros();
        for i in 0..n {
            let tau = (i as f64 + 0.5) * h;
            integral += s.zmp(tau).0 * ((-tau / B).exp() * h / B);
        }
        let xi0 = xi_end * (-t / B).exp() + integral;
        assert!((xi0 - xi_start).norm() < 1e-7);
        // Bounded: the peak is the bound, the DCM start moves part of the way, along the same line.
        let mut lim = base;
        let bound = 0.5 * peak.norm();
        let p2 = lim.absorb_dcm_start(xi_start, xi_end, bound);
        assert!((p2.norm() - bound).abs() < 1e-12);
        let mut free = base;
        let xi_free = free.set_dcm_end(xi_end);
        let moved = lim.dcm(0.0).0 - xi_free;
        assert!((moved - 0.5 * (xi_start - xi_free)).norm() < 1e-12);
        assert!((lim.dcm(t).0 - xi_end).norm() < 1e-12);
        // Single-support (exponential) segments are left unchanged.
        let mut ss = Segment::single_support(2, 0.0, 0.56, B, ra, rb);
        ss.set_dcm_end(xi_end);
        let before = ss;
        assert_eq!(ss.absorb_dcm_start(xi_start, xi_end, 1.0), Vector2::zeros());
        assert_eq!(ss, before);
    }

    #[test]
    fn initial_transfer_starts_at_rest() {
        let x0 = Vector2::new(0.01, 0.0);
        let rb = Vector2::new(-0.02, 0.075);
        let vb = Vector2::new(0.3, 0.0);
        let xi_t = Vector2::new(0.0, 0.05);
        let s = initial_transfer(0.0, 1.0, B, x0, rb, vb, xi_t).unwrap();
        assert!((s.dcm(0.0).0 - x0).norm() < 1e-10);
        assert!(s.dcm(0.0).1.norm() < 1e-9);
        assert!((s.zmp(0.0).0 - x0).norm() < 1e-12 && s.zmp(0.0).1.norm() < 1e-12);
        assert!((s.zmp(1.0).0 - rb).norm() < 1e-10 && (s.zmp(1.0).1 - vb).norm() < 1e-9);
        assert!((s.dcm(1.0).0 - xi_t).norm() < 1e-10);
    }

    #[test]
    fn bad_schedules_are_errors_not_panics() {
        let z = ZmpOffsets {
            heel_x: -0.02,
            toe_x: 0.05,
            inward_y: 0.0,
        };
        let f = Footstep {
            foot: crate::Foot::Left,
            p_W: Vector2::zeros(),
            yaw: 0.0,
        };
        let empty = Schedule::nominal(vec![f, f], &z, 0.0, 1.0, 0.7, 0.5, 1.0);
        assert!(matches!(
            DcmPlan::new(B, z, &empty, Vector2::zeros()),
            Err(TrajectoryError::InvalidInput { .. })
        ));
        let mut s = Schedule::nominal(vec![f, f, f], &z, 0.0, 1.0, 0.7, 0.5, 1.0);
        s.ss_duration[1] = -1.0;
        assert!(matches!(
            DcmPlan::new(B, z, &s, Vector2::zeros()),
            Err(TrajectoryError::InvalidParameter {
                name: "schedule.ss_duration",
                ..
            })
        ));
        let ok = Schedule::nominal(vec![f, f, f], &z, 0.0, 1.0, 0.7, 0.5, 1.0);
        let mut plan = DcmPlan::new(B, z, &ok, Vector2::zeros()).unwrap();
        assert!(plan.rebuild_from(&ok, 0).is_err() && plan.rebuild_from(&ok, 2).is_err());
        assert!(plan.rebuild_from(&ok, 1).is_ok());
    }
}
