//! Minimal spatial algebra (Featherstone) used by the recursive algorithms.
//!
//! Internally every spatial quantity is expressed in WORLD coordinates and referred to the
//! WORLD origin ("spatial" or Plücker world coordinates). A motion stores (angular, linear at
//! the world origin); a force stores (moment about the world origin, linear force). The public
//! API converts to `[linear; angular]` 6-vectors (pinocchio ordering) at its boundary.

use nalgebra::{Matrix3, Vector3, Vector6};

/// Spatial motion (twist / acceleration / motion-subspace column) in world coordinates at the
/// world origin: `ang` = ω [rad/s], `lin` = velocity of the (possibly fictitious) body point at
/// the world origin [m/s].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Motion {
    pub ang: Vector3<f64>,
    pub lin: Vector3<f64>,
}

/// Spatial force in world coordinates: `ang` = moment about the world origin [N m],
/// `lin` = force [N].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Force {
    pub ang: Vector3<f64>,
    pub lin: Vector3<f64>,
}

impl Motion {
    pub const ZERO: Motion = Motion {
        ang: Vector3::new(0.0, 0.0, 0.0),
        lin: Vector3::new(0.0, 0.0, 0.0),
    };

    #[inline(always)]
    pub fn scale(&self, s: f64) -> Motion {
        Motion {
            ang: self.ang * s,
            lin: self.lin * s,
        }
    }

    #[inline(always)]
    pub fn add(&self, o: &Motion) -> Motion {
        Motion {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }

    /// Motion cross product `self ×ₘ m`.
    #[inline(always)]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            ang: self.ang.cross(&m.ang),
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
        }
    }

    /// Force cross product `self ×* f`.
    #[inline(always)]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
            lin: self.ang.cross(&f.lin),
        }
    }

    /// Power pairing `self · f`.
    #[inline(always)]
    pub fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }

    /// The same motion field seen at point `p` (world coordinates): `[v_p; ω]`, `v_p = v_O + ω × p`.
    #[inline(always)]
    pub fn at_point(&self, p: &Vector3<f64>) -> Vector6<f64> {
        let v = self.lin + self.ang.cross(p);
        Vector6::new(v.x, v.y, v.z, self.ang.x, self.ang.y, self.ang.z)
    }

    /// `[linear; angular]` at the world origin.
    #[inline(always)]
    pub fn to_lin_ang(self) -> Vector6<f64> {
        Vector6::new(
            self.lin.x, self.lin.y, self.lin.z, self.ang.x, self.ang.y, self.ang.z,
        )
    }
}

impl Force {
    pub const ZERO: Force = Force {
        ang: Vector3::new(0.0, 0.0, 0.0),
        lin: Vector3::new(0.0, 0.0, 0.0),
    };

    #[inline(always)]
    pub fn add_assign(&mut self, o: &Force) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

/// Rigid-body (or composite) spatial inertia in world coordinates about the world origin:
/// mass `m` [kg], first moment `h = m c` [kg m], rotational inertia about the origin `i_o` [kg m²].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Inertia {
    pub m: f64,
    pub h: Vector3<f64>,
    pub i_o: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Inertia {
            m: 0.0,
            h: Vector3::zeros(),
            i_o: Matrix3::zeros(),
        }
    }
}

impl Inertia {
    /// Inertia of a body of mass `m` with CoM at `c` and rotational inertia `i_c` about the CoM,
    /// all in the same coordinates: `I_O = I_c + m (|c|² E − c cᵀ)`.
    #[inline(always)]
    pub fn from_com(m: f64, c: &Vector3<f64>, i_c: &Matrix3<f64>) -> Inertia {
        Inertia {
            m,
            h: c * m,
            i_o: i_c + shift(m, c),
        }
    }

    #[inline(always)]
    pub fn add_assign(&mut self, o: &Inertia) {
        self.m += o.m;
        self.h += o.h;
        self.i_o += o.i_o;
    }

    /// Momentum `I v`: `n_O = I_O ω + h × v_O`, `f = m v_O − h × ω`.
    #[inline(always)]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        Force {
            ang: self.i_o * v.ang + self.h.cross(&v.lin),
            lin: v.lin * self.m - self.h.cross(&v.ang),
        }
    }
}

/// Parallel-axis term `m (|c|² E − c cᵀ)`.
#[rustfmt::skip]
#[inline(always)]
pub(crate) fn shift(m: f64, c: &Vector3<f64>) -> Matrix3<f64> {
    let c2 = c.norm_squared();
    Matrix3::new(
        m * (c2 - c.x * c.x), -m * c.x * c.y, -m * c.x * c.z,
        -m * c.y * c.x, m * (c2 - c.y * c.y), -m * c.y * c.z,
        -m * c.z * c.x, -m * c.z * c.y, m * (c2 - c.z * c.z),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn momentum_of_a_point_mass_matches_particle_mechanics() {
        let m = 2.0;
        let c = Vector3::new(0.3, -0.2, 0.5);
        let inertia = Inertia::from_com(m, &c, &Matrix3::zeros());
        let v = Motion {
            ang: Vector3::new(0.1, 0.7, -0.4),
            lin: Vector3::new(1.0, 2.0, -0.5),
        };
        let pdot = v.lin + v.ang.cross(&c);
        let f = inertia.mul_motion(&v);
        assert!((f.lin - pdot * m).norm() < 1e-14);
        assert!((f.ang - c.cross(&(pdot * m))).norm() < 1e-14);
    }
}
