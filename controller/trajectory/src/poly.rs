//! Small fixed-size polynomial helpers (no allocation).

use nalgebra::Vector2;

/// Number of coefficients of the ZMP/DCM/CoM polynomials (degree ≤ 4).
pub(crate) const NC: usize = 5;

/// Vector polynomial `Σ c_i τ^i`, degree ≤ 4, coefficients in m / s^i.
pub(crate) type VPoly = [Vector2<f64>; NC];

pub(crate) fn vpoly_zero() -> VPoly {
    [Vector2::zeros(); NC]
}

/// Value and first two derivatives of `c` at `tau`.
pub(crate) fn vpoly_eval(c: &VPoly, tau: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
    let mut p = Vector2::zeros();
    let mut v = Vector2::zeros();
    let mut a = Vector2::zeros();
    for i in (0..NC).rev() {
        p = p * tau + c[i];
    }
    for i in (1..NC).rev() {
        v = v * tau + c[i] * i as f64;
    }
    for i in (2..NC).rev() {
        a = a * tau + c[i] * (i * (i - 1)) as f64;
    }
    (p, v, a)
}

/// `Σ_k f^k c^{(k)}` (coefficients): with `f = b` it maps a ZMP polynomial to the DCM particular
/// solution (`q − b q̇ = p`); with `f = −b` a DCM polynomial to the CoM one (`s + b ṡ = q`).
pub(crate) fn vpoly_derivative_series(c: &VPoly, f: f64) -> VPoly {
    let mut out = vpoly_zero();
    for (i, o) in out.iter_mut().enumerate() {
        // coefficient of τ^i in Σ_k f^k c^{(k)}: Σ_k f^k (i+k)!/i! c_{i+k}
        let mut fk = 1.0;
        let mut fact = 1.0;
        for k in 0..(NC - i) {
            if k > 0 {
                fk *= f;
                fact *= (i + k) as f64;
            }
            *o += c[i + k] * (fk * fact);
        }
    }
    out
}

/// Scalar quintic on `[0, T]`: `Σ c_i τ^i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Quintic {
    pub c: [f64; 6],
    pub duration: f64,
}

impl Quintic {
    /// Constant `p` (any duration).
    pub fn constant(p: f64) -> Self {
        Self {
            c: [p, 0.0, 0.0, 0.0, 0.0, 0.0],
            duration: 0.0,
        }
    }

    /// Quintic from `(p0, v0, a0)` at τ = 0 to `(p1, v1, a1)` at τ = T. `T <= 0` gives the
    /// constant `p1`.
    pub fn new(p0: f64, v0: f64, a0: f64, p1: f64, v1: f64, a1: f64, t: f64) -> Self {
        if t <= 0.0 {
            return Self::constant(p1);
        }
        let t2 = t * t;
        let t3 = t2 * t;
        let t4 = t3 * t;
        let t5 = t4 * t;
        let c3 =
            (20.0 * (p1 - p0) - (8.0 * v1 + 12.0 * v0) * t - (3.0 * a0 - a1) * t2) / (2.0 * t3);
        let c4 = (30.0 * (p0 - p1) + (14.0 * v1 + 16.0 * v0) * t + (3.0 * a0 - 2.0 * a1) * t2)
            / (2.0 * t4);
        let c5 = (12.0 * (p1 - p0) - 6.0 * (v1 + v0) * t - (a0 - a1) * t2) / (2.0 * t5);
        Self {
            c: [p0, v0, 0.5 * a0, c3, c4, c5],
            duration: t,
        }
    }

    /// Position, velocity, acceleration at τ, clamped to `[0, T]` (constant outside).
    pub fn eval(&self, tau: f64) -> (f64, f64, f64) {
        if tau >= self.duration {
            // hold the end point (every spline here ends at rest)
            return (self.eval_raw(self.duration).0, 0.0, 0.0);
        }
        self.eval_raw(tau.max(0.0))
    }

    fn eval_raw(&self, tau: f64) -> (f64, f64, f64) {
        let c = &self.c;
        let p = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))));
        let v =
            c[1] + tau * (2.0 * c[2] + tau * (3.0 * c[3] + tau * (4.0 * c[4] + tau * 5.0 * c[5])));
        let a = 2.0 * c[2] + tau * (6.0 * c[3] + tau * (12.0 * c[4] + tau * 20.0 * c[5]));
        (p, v, a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_boundary_conditions() {
        let q = Quintic::new(0.1, -0.3, 2.0, 0.5, 0.2, -1.0, 0.7);
        let (p, v, a) = q.eval_raw(0.0);
        assert!((p - 0.1).abs() < 1e-12 && (v + 0.3).abs() < 1e-12 && (a - 2.0).abs() < 1e-12);
        let (p, v, a) = q.eval_raw(0.7);
        assert!((p - 0.5).abs() < 1e-12 && (v - 0.2).abs() < 1e-11 && (a + 1.0).abs() < 1e-10);
    }

    #[test]
    fn derivative_series_solves_first_order_ode() {
        // q = Σ b^k p^(k) must satisfy q − b q' = p
        let b = 0.23;
        let mut p = vpoly_zero();
        for (i, c) in p.iter_mut().enumerate() {
            *c = Vector2::new(0.3 * i as f64 - 0.1, 1.0 / (1.0 + i as f64));
        }
        let q = vpoly_derivative_series(&p, b);
        let s = vpoly_derivative_series(&q, -b);
        for tau in [0.0, 0.2, 0.9] {
            let (pv, _, _) = vpoly_eval(&p, tau);
            let (qv, qd, _) = vpoly_eval(&q, tau);
            let (sv, sd, _) = vpoly_eval(&s, tau);
            assert!((qv - b * qd - pv).norm() < 1e-12);
            assert!((sv + b * sd - qv).norm() < 1e-12);
        }
    }
}
