//! ZMP–CoM controller: desired horizontal CoM acceleration for a torque-controlled robot.
//!
//! The anchor implementation (position-controlled) commands a CoM *velocity*
//! `ẋ* = ẋ_d − k_zmp (r_d − r) + k_com (x_d − x)`. A torque-controlled whole-body QP needs a CoM
//! *acceleration*; on the LIP, commanding ẍ is the same as commanding the ZMP
//! r_cmd = x − b² ẍ. The law used here (2-D, world frame, horizontal plane):
//!
//! ```text
//! r_nom = r_d + k_com (x − x_d)                 nominal ZMP: DCM-controller ZMP + CoM-error term
//! r_cmd = r_nom + u                              u: ZMP offset learnt from the measured ZMP
//! ẍ_cmd = (x − r_cmd) / b²                       LIP (paper eq. 1): ẍ = (x − r_zmp)/b²
//! u̇     = k_zmp (P(r_nom) − r_meas), |u_i| ≤ u_max integral ZMP feedback with clamp
//! ```
//!
//! Anti-windup: P is the projection onto the support polygon (convex hull of the feet in contact,
//! [`SupportPolygon`], an input; P = identity when it is empty). While the DCM controller asks for
//! a ZMP outside the feet, the realised ZMP sits at the polygon's edge; integrating the distance
//! to the unreachable r_nom would wind u up to its clamp and, once the push is over, hold the ZMP
//! off its reference for ~u_max / (k_zmp e) seconds. Integrating towards the nearest reachable
//! point keeps u the model error it is meant to be. The command r_cmd itself is not clamped: the
//! whole-body QP bounds the CoP and may realise part of the extra CoM acceleration with angular
//! momentum.
//!
//! Why integral ZMP feedback: the measured ZMP reflects the previous command plus the model error d
//! (r_meas = r_cmd + d). A proportional term r_cmd = r_nom − k (r_meas − r_nom) with a one-tick
//! measurement delay has the discrete pole −k and is unstable for k ≥ 1 (the anchor's k_zmp is 3.5);
//! the integral form gives u → −d with pole 1 − k_zmp·dt, i.e. the realised ZMP converges to r_nom.
//! Like the anchor's velocity law, k_zmp multiplies the ZMP error and integrates it (unit 1/s).
//!
//! Closed loop on the LIP (ZMP realised, errors e_ξ = ξ − ξ_d, e_x = x − x_d, reference consistent
//! with the LIP, r_d from [`crate::DcmController`] with gain k_dcm):
//! `b ė_ξ = −(k_dcm − 1) e_ξ − k_com e_x`, `b ė_x = e_ξ − e_x`, characteristic polynomial
//! `(b s)² + k_dcm (b s) + (k_dcm − 1 + k_com)`: stable iff k_dcm > 1 and k_com > 1 − k_dcm;
//! critically damped for k_com = k_dcm²/4 − k_dcm + 1 (0.2025 for k_dcm = 1.1, the anchor's).
//! Defaults: the shipped values of the parameter table `walking_parameters` (`gains.k_zmp`,
//! `gains.k_com`, `gains.zmp_offset_limit`, `posture.com_height`, `control_period`).
//!
//! | parameter           | unit | default | meaning                                             |
//! |---------------------|------|---------|-----------------------------------------------------|
//! | `com_height`        | m    | table   | constant CoM height z0                              |
//! | `gravity`           | m/s² | g       | `parameter_table::physics::GRAVITY`                 |
//! | `k_zmp`             | 1/s  | table   | integral gain on the ZMP error (anchor walking 3.5) |
//! | `k_com`             | –    | table   | CoM-error-to-ZMP gain (> −(k_dcm − 1))              |
//! | `zmp_offset_limit`  | m    | table   | clamp of the learnt ZMP offset u, per axis          |
//! | `dt`                | s    | table   | control period (integration step of u)              |

use nalgebra::Vector2;
use walking_component::Advanceable;
use walking_parameters::{check_fields, gains, physics::GRAVITY, posture, top, Field};

use crate::error::{finite_input, positive, ControlError};

/// Parameters of [`ZmpComController`] (see the module table).
#[derive(Debug, Clone, PartialEq)]
pub struct ZmpComControllerParameters {
    /// Constant CoM height z0 [m].
    pub com_height: f64,
    /// Gravity g [m/s²].
    pub gravity: f64,
    /// Integral gain on the ZMP error [1/s], ≥ 0.
    pub k_zmp: f64,
    /// CoM-error-to-ZMP gain [–], finite.
    pub k_com: f64,
    /// Clamp of the learnt ZMP offset per axis [m], ≥ 0.
    pub zmp_offset_limit: f64,
    /// Control period [s], > 0.
    pub dt: f64,
}

impl Default for ZmpComControllerParameters {
    fn default() -> Self {
        Self {
            com_height: posture::COM_HEIGHT.default,
            gravity: GRAVITY,
            k_zmp: gains::K_ZMP.default,
            k_com: gains::K_COM.default,
            zmp_offset_limit: gains::ZMP_OFFSET_LIMIT.default,
            dt: top::CONTROL_PERIOD.default,
        }
    }
}

impl ZmpComControllerParameters {
    /// The fields that are table parameters, with their entries.
    pub fn table_fields(&mut self) -> [Field<'_>; 5] {
        [
            Field::Real(&mut self.com_height, &posture::COM_HEIGHT),
            Field::Real(&mut self.k_zmp, &gains::K_ZMP),
            Field::Real(&mut self.k_com, &gains::K_COM),
            Field::Real(&mut self.zmp_offset_limit, &gains::ZMP_OFFSET_LIMIT),
            Field::Real(&mut self.dt, &top::CONTROL_PERIOD),
        ]
    }

    /// Validates the parameters (table ones against their entries); the error names the
    /// offending one.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_fields(self.clone().table_fields())?;
        positive("gravity", self.gravity)?;
        if self.k_zmp * self.dt >= 1.0 {
            return Err(ControlError::InvalidParameter {
                name: "k_zmp",
                value: self.k_zmp,
                reason: "k_zmp * dt must be < 1 (discrete integrator stability)",
            });
        }
        Ok(())
    }

    /// LIP time constant b = sqrt(z0/g) [s].
    pub fn time_constant(&self) -> f64 {
        (self.com_height / self.gravity).sqrt()
    }
}

/// Largest number of points [`SupportPolygon::from_points`] takes (two feet × 4 corners).
pub const SUPPORT_MAX_POINTS: usize = 8;

/// Convex support polygon in the world's horizontal plane [m] (counter-clockwise vertices), fixed
/// capacity, no allocation. Empty (the default) means "unknown".
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SupportPolygon {
    vertices: [Vector2<f64>; SUPPORT_MAX_POINTS],
    len: usize,
}

fn cross(o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

impl SupportPolygon {
    /// Convex hull of the first ≤ [`SUPPORT_MAX_POINTS`] points (Andrew's monotone chain).
    pub fn from_points(points: &[Vector2<f64>]) -> Self {
        let n = points.len().min(SUPPORT_MAX_POINTS);
        let mut p = [Vector2::zeros(); SUPPORT_MAX_POINTS];
        p[..n].copy_from_slice(&points[..n]);
        let pts = &mut p[..n];
        pts.sort_unstable_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        let mut hull = [Vector2::zeros(); 2 * SUPPORT_MAX_POINTS];
        let mut k = 0;
        for &q in pts.iter() {
            while k >= 2 && cross(&hull[k - 2], &hull[k - 1], &q) <= 0.0 {
                k -= 1;
            }
            hull[k] = q;
            k += 1;
        }
        let lower = k + 1;
        for &q in pts[..n.saturating_sub(1)].iter().rev() {
            while k >= lower && cross(&hull[k - 2], &hull[k - 1], &q) <= 0.0 {
                k -= 1;
            }
            hull[k] = q;
            k += 1;
        }
        let len = if n < 3 { n } else { k - 1 };
        let mut vertices = [Vector2::zeros(); SUPPORT_MAX_POINTS];
        let len = len.min(SUPPORT_MAX_POINTS);
        vertices[..len].copy_from_slice(&hull[..len]);
        Self { vertices, len }
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Vector2<f64>] {
        &self.vertices[..self.len]
    }

    /// No vertex (unknown support).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// `p` itself if it is inside (or the polygon is empty), else the nearest point of the boundary.
    pub fn project(&self, p: Vector2<f64>) -> Vector2<f64> {
        let v = self.vertices();
        match v.len() {
            0 => return p,
            1 => return v[0],
            _ => {}
        }
        let inside =
            v.len() >= 3 && (0..v.len()).all(|i| cross(&v[i], &v[(i + 1) % v.len()], &p) >= 0.0);
        if inside {
            return p;
        }
        let mut best = v[0];
        let mut best_d = f64::INFINITY;
        for i in 0..v.len() {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            let ab = b - a;
            let l2 = ab.norm_squared();
            let s = if l2 > 0.0 {
                ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = a + ab * s;
            let d = (p - q).norm_squared();
            if d < best_d {
                best_d = d;
                best = q;
            }
        }
        best
    }
}

/// Inputs of [`ZmpComController`]; 2-D, world frame, horizontal components.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ZmpComControllerInputs {
    /// Desired ZMP r_d from the DCM controller [m].
    pub p_W_zmp_desired: Vector2<f64>,
    /// Measured ZMP r_meas (from the contact wrenches) [m].
    pub p_W_zmp: Vector2<f64>,
    /// `false` freezes the ZMP integrator (e.g. no valid contact-force measurement).
    pub zmp_valid: bool,
    /// Measured CoM position x [m].
    pub p_W_com: Vector2<f64>,
    /// Reference CoM position x_d [m].
    pub p_W_com_desired: Vector2<f64>,
    /// Support polygon of the feet in contact [m] (empty: unknown, no anti-windup projection).
    pub support: SupportPolygon,
}

/// Outputs of [`ZmpComController`]; 2-D, world frame, horizontal components.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ZmpComControllerOutput {
    /// Desired horizontal CoM acceleration ẍ_cmd [m/s²].
    pub a_W_com_desired: Vector2<f64>,
    /// Commanded ZMP r_cmd = x − b² ẍ_cmd [m].
    pub p_W_zmp_commanded: Vector2<f64>,
    /// Learnt ZMP offset u [m] (compensated model error).
    pub zmp_offset: Vector2<f64>,
}

/// ZMP–CoM controller component ([`Advanceable`]).
#[derive(Debug, Clone)]
pub struct ZmpComController {
    params: ZmpComControllerParameters,
    b: f64,
    input: Option<ZmpComControllerInputs>,
    output: ZmpComControllerOutput,
}

impl ZmpComController {
    /// Parameters in use.
    pub fn parameters(&self) -> &ZmpComControllerParameters {
        &self.params
    }

    /// Changes the gains online (e.g. walking vs standing), validated like the parameters.
    pub fn set_gains(&mut self, k_zmp: f64, k_com: f64) -> Result<(), ControlError> {
        let p = ZmpComControllerParameters {
            k_zmp,
            k_com,
            ..self.params.clone()
        };
        p.validate()?;
        self.params = p;
        Ok(())
    }

    /// Clears the learnt ZMP offset u.
    pub fn reset(&mut self) {
        self.output.zmp_offset = Vector2::zeros();
    }
}

impl Advanceable for ZmpComController {
    type Parameters = ZmpComControllerParameters;
    type Input = ZmpComControllerInputs;
    type Output = ZmpComControllerOutput;
    type Error = ControlError;

    /// Creates the controller from validated parameters; the ZMP offset starts at zero.
    fn initialise(params: ZmpComControllerParameters) -> Result<Self, ControlError> {
        params.validate()?;
        let b = params.time_constant();
        Ok(Self {
            params,
            b,
            input: None,
            output: ZmpComControllerOutput::default(),
        })
    }

    fn input_mut(&mut self) -> &mut ZmpComControllerInputs {
        self.input.get_or_insert_with(Default::default)
    }

    /// Rejects non-finite inputs, computes the commanded ZMP and CoM acceleration, then
    /// integrates the ZMP offset.
    fn advance(&mut self) -> Result<(), ControlError> {
        let i = self
            .input
            .as_ref()
            .ok_or(ControlError::InputNotSet("ZmpComControllerInputs"))?;
        finite_input("p_W_zmp_desired", &i.p_W_zmp_desired)?;
        if i.zmp_valid {
            finite_input("p_W_zmp", &i.p_W_zmp)?;
        }
        finite_input("p_W_com", &i.p_W_com)?;
        finite_input("p_W_com_desired", &i.p_W_com_desired)?;
        let p = &self.params;
        let o = &mut self.output;
        let r_nom = i.p_W_zmp_desired + p.k_com * (i.p_W_com - i.p_W_com_desired);
        o.p_W_zmp_commanded = r_nom + o.zmp_offset;
        o.a_W_com_desired = (i.p_W_com - o.p_W_zmp_commanded) / (self.b * self.b);
        if i.zmp_valid {
            let lim = p.zmp_offset_limit;
            let r_reachable = i.support.project(r_nom);
            o.zmp_offset += p.dt * p.k_zmp * (r_reachable - i.p_W_zmp);
            o.zmp_offset.apply(|u| *u = u.clamp(-lim, lim));
        }
        Ok(())
    }

    fn output(&self) -> &ZmpComControllerOutput {
        &self.output
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dcm::{DcmController, DcmControllerInputs, DcmControllerParameters};

    /// LIP reference with a sinusoidal ZMP r(t) = A sin(w t): bounded solution x = r/(1 + b²w²).
    struct Reference {
        a: Vector2<f64>,
        w: f64,
        b: f64,
    }

    impl Reference {
        /// (x_d, ẋ_d, ξ_d, ξ̇_d)
        fn at(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>, Vector2<f64>) {
            let g = 1.0 / (1.0 + self.b * self.b * self.w * self.w);
            let (s, c) = (self.w * t).sin_cos();
            let x = self.a * (g * s);
            let v = self.a * (g * self.w * c);
            let acc = -self.a * (g * self.w * self.w * s);
            (x, v, x + self.b * v, v + self.b * acc)
        }
    }

    /// Closed loop DCM controller + ZMP–CoM controller + exact LIP, where the realised ZMP is the
    /// commanded one plus a constant model error `bias`; returns the final |ξ − ξ_d|, |x − x_d|
    /// and the peak DCM error after `t_settle`.
    fn simulate(
        k_zmp: f64,
        bias: Vector2<f64>,
        dx0: Vector2<f64>,
        dv0: Vector2<f64>,
        t_end: f64,
    ) -> (f64, f64, f64) {
        let dcm_p = DcmControllerParameters::default();
        let zc_p = ZmpComControllerParameters {
            k_zmp,
            ..Default::default()
        };
        let b = dcm_p.time_constant();
        let dt = zc_p.dt;
        let mut dcm = DcmController::initialise(dcm_p).unwrap();
        let mut zc = ZmpComController::initialise(zc_p).unwrap();
        let reference = Reference {
            a: Vector2::new(0.02, 0.05),
            w: 2.0 * std::f64::consts::PI / 2.6,
            b,
        };
        let (x0, v0, _, _) = reference.at(0.0);
        let (mut x, mut v) = (x0 + dx0, v0 + dv0);
        let mut r_meas = x; // first measurement: no valid history; set equal to CoM
        let mut peak_late = 0.0_f64;
        let steps = (t_end / dt).round() as usize;
        for k in 0..steps {
            let t = k as f64 * dt;
            let (xd, _vd, xid, xidd) = reference.at(t);
            dcm.set_input(DcmControllerInputs {
                p_W_dcm: x + b * v,
                p_W_dcm_desired: xid,
                v_W_dcm_desired: xidd,
            });
            dcm.advance().unwrap();
            zc.set_input(ZmpComControllerInputs {
                p_W_zmp_desired: dcm.output().p_W_zmp_desired,
                p_W_zmp: r_meas,
                zmp_valid: k > 0,
                p_W_com: x,
                p_W_com_desired: xd,
                support: SupportPolygon::default(),
            });
            zc.advance().unwrap();
            // Plant: realised ZMP = commanded + model error; exact LIP step with r held.
            let r = x - b * b * zc.output().a_W_com_desired + bias;
            let (ch, sh) = ((dt / b).cosh(), (dt / b).sinh());
            let (x_new, v_new) = (r + (x - r) * ch + v * (b * sh), (x - r) * (sh / b) + v * ch);
            x = x_new;
            v = v_new;
            r_meas = r;
            if t > 0.75 * t_end {
                let (_, _, xid, _) = reference.at(t + dt);
                peak_late = peak_late.max((x + b * v - xid).norm());
            }
        }
        let (xd, _, xid, _) = reference.at(steps as f64 * dt);
        ((x + b * v - xid).norm(), (x - xd).norm(), peak_late)
    }

    #[test]
    fn closed_loop_stable_on_lip_after_push() {
        // Push: +0.3 m/s lateral CoM velocity (≈ 10 N·s on 33 kg), no model error.
        let (e_xi, e_x, peak) = simulate(
            3.5,
            Vector2::zeros(),
            Vector2::zeros(),
            Vector2::new(0.1, 0.3),
            8.0,
        );
        assert!(
            e_xi < 1e-3 && e_x < 1e-3 && peak < 2e-3,
            "e_xi {e_xi} e_x {e_x} peak {peak}"
        );
    }

    #[test]
    fn integral_zmp_feedback_removes_model_error() {
        let bias = Vector2::new(0.01, -0.008);
        let (e_xi, e_x, _) = simulate(3.5, bias, Vector2::new(0.01, 0.0), Vector2::zeros(), 10.0);
        assert!(
            e_xi < 1e-3 && e_x < 1e-3,
            "with k_zmp: e_xi {e_xi} e_x {e_x}"
        );
        // Without it the steady error is |d|/(k_dcm − 1 + k_com) (derived in the module doc).
        let (e_xi0, _, _) = simulate(0.0, bias, Vector2::new(0.01, 0.0), Vector2::zeros(), 10.0);
        let k = DcmControllerParameters::default().k_dcm;
        let expected = bias.norm() / (k - 1.0 + ZmpComControllerParameters::default().k_com);
        assert!(
            (e_xi0 - expected).abs() < 0.15 * expected,
            "without k_zmp: {e_xi0} vs {expected}"
        );
    }

    #[test]
    fn support_polygon_hull_and_projection() {
        let v = |x, y| Vector2::new(x, y);
        // Two feet: unit squares at x 0..1 and 2..3, the second raised by 1.
        let pts = [
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(1.0, 1.0),
            v(0.0, 1.0),
            v(2.0, 1.0),
            v(3.0, 1.0),
            v(3.0, 2.0),
            v(2.0, 2.0),
        ];
        let s = SupportPolygon::from_points(&pts);
        assert_eq!(s.vertices().len(), 6, "{:?}", s.vertices());
        assert_eq!(s.project(v(1.5, 1.0)), v(1.5, 1.0)); // between the feet: inside the hull
        assert!((s.project(v(1.5, -1.0)) - v(1.0, 0.0)).norm() < 1e-12);
        assert!((s.project(v(4.0, 1.5)) - v(3.0, 1.5)).norm() < 1e-12);
        assert!(SupportPolygon::default().project(v(7.0, 7.0)) == v(7.0, 7.0));
    }

    /// While the desired ZMP is outside the support, the offset learns only the distance from the
    /// nearest reachable point (none here: the realised ZMP is there), so it does not wind up.
    #[test]
    fn no_windup_while_the_desired_zmp_is_outside_the_support() {
        let mut zc = ZmpComController::initialise(Default::default()).unwrap();
        let foot = [
            Vector2::new(-0.05, -0.03),
            Vector2::new(0.1, -0.03),
            Vector2::new(0.1, 0.03),
            Vector2::new(-0.05, 0.03),
        ];
        let inputs = ZmpComControllerInputs {
            p_W_zmp_desired: Vector2::new(0.0, 0.2),
            p_W_zmp: Vector2::new(0.0, 0.03),
            zmp_valid: true,
            support: SupportPolygon::from_points(&foot),
            ..Default::default()
        };
        for _ in 0..2000 {
            zc.set_input(inputs);
            zc.advance().unwrap();
        }
        assert!(
            zc.output().zmp_offset.norm() < 1e-9,
            "{}",
            zc.output().zmp_offset
        );
        // Without the polygon it winds up to the clamp.
        let mut zc = ZmpComController::initialise(Default::default()).unwrap();
        for _ in 0..2000 {
            zc.set_input(ZmpComControllerInputs {
                support: SupportPolygon::default(),
                ..inputs
            });
            zc.advance().unwrap();
        }
        assert!((zc.output().zmp_offset.y - zc.parameters().zmp_offset_limit).abs() < 1e-12);
    }

    #[test]
    fn offset_is_clamped_and_parameters_validated() {
        let mut zc = ZmpComController::initialise(Default::default()).unwrap();
        let inputs = ZmpComControllerInputs {
            p_W_zmp: Vector2::new(1.0, -1.0),
            zmp_valid: true,
            ..Default::default()
        };
        for _ in 0..100_000 {
            zc.set_input(inputs);
            zc.advance().unwrap();
        }
        let lim = zc.parameters().zmp_offset_limit;
        assert!((zc.output().zmp_offset - Vector2::new(-lim, lim)).norm() < 1e-12);
        let e = ZmpComController::initialise(ZmpComControllerParameters {
            k_zmp: -1.0,
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("k_zmp"));
        let e = ZmpComController::initialise(ZmpComControllerParameters {
            dt: 0.0,
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("control_period"), "{e}");
    }
}
