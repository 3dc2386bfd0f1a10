//! Swing-foot trajectory: quintic splines in world x, y, yaw (to the target with zero final
//! velocity and acceleration) and a two-piece quintic in z through the apex (`step_height` at
//! `apex_ratio` of the swing, zero vertical velocity there and at lift-off; at touch-down the
//! foot reaches the ground moving down at `landing_velocity`, so a foot that lags its reference
//! still makes contact at the planned time instead of hovering above the ground).
//! [`SwingTrajectory::replan`] restarts every spline from the current position, velocity and
//! acceleration, so a re-plan causes no jump in position, velocity or acceleration.
//!
//! | parameter | unit | default |
//! |---|---|---|
//! | `step_height` | m | `gait.step_height` of the parameter table (0.025) |
//! | `apex_ratio` | – | 0.8 |
//! | `min_replan_time` | s | 0.02 |
//! | `landing_velocity` | m/s | `gait.swing_landing_velocity` of the parameter table |

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::footsteps::Footstep;
use crate::poly::Quintic;
use crate::{check_range, wrap_angle, TrajectoryError};
use walking_parameters::{check_fields, gait, Field};

/// Swing parameters (table in the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingParameters {
    pub step_height: f64,
    pub apex_ratio: f64,
    /// Below this remaining time a re-plan keeps the current splines (avoids huge accelerations).
    pub min_replan_time: f64,
    /// Downward speed of the sole at touch-down [m/s] (≥ 0).
    pub landing_velocity: f64,
}

impl Default for SwingParameters {
    fn default() -> Self {
        Self {
            step_height: gait::STEP_HEIGHT.default,
            apex_ratio: 0.8,
            min_replan_time: 0.02,
            landing_velocity: gait::SWING_LANDING_VELOCITY.default,
        }
    }
}

impl SwingParameters {
    /// The fields that are table parameters, with their entries.
    pub fn table_fields(&mut self) -> [Field<'_>; 2] {
        [
            Field::Real(&mut self.step_height, &gait::STEP_HEIGHT),
            Field::Real(&mut self.landing_velocity, &gait::SWING_LANDING_VELOCITY),
        ]
    }

    /// Checks every parameter (table ones against their entries); the error names the first
    /// bad one.
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        check_fields(self.clone().table_fields())?;
        check_range("apex_ratio", self.apex_ratio, 0.05, 0.95)?;
        check_range("min_replan_time", self.min_replan_time, 0.0, 1.0)?;
        Ok(())
    }
}

/// Foot state along the swing: sole pose and its derivatives (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootState {
    /// Sole position (m, world).
    pub p_W: Vector3<f64>,
    /// Yaw about world z (rad).
    pub yaw: f64,
    /// Linear velocity (m/s, world).
    pub v_W: Vector3<f64>,
    /// Yaw rate (rad/s).
    pub yaw_rate: f64,
    /// Linear acceleration (m/s², world).
    pub a_W: Vector3<f64>,
    /// Yaw acceleration (rad/s²).
    pub yaw_acc: f64,
}

impl FootState {
    /// Standing still at a footstep on ground height `z`.
    pub fn at_rest(f: &Footstep, z: f64) -> Self {
        Self {
            p_W: Vector3::new(f.p_W.x, f.p_W.y, z),
            yaw: f.yaw,
            v_W: Vector3::zeros(),
            yaw_rate: 0.0,
            a_W: Vector3::zeros(),
            yaw_acc: 0.0,
        }
    }
    /// `W_T_sole`.
    pub fn W_T_sole(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.p_W),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw),
        )
    }
}

/// Swing trajectory between lift-off `t_lift` and touch-down `t_land` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingTrajectory {
    pub t_lift: f64,
    pub t_land: f64,
    /// Start time of the current splines (lift-off, or the last re-plan).
    t_from: f64,
    /// End of the first z piece (apex, or `t_from` when re-planned after the apex).
    t_split: f64,
    x: Quintic,
    y: Quintic,
    yaw: Quintic,
    z_first: Quintic,
    z_second: Quintic,
    ground_z: f64,
    params: SwingParameters,
}

impl SwingTrajectory {
    /// Nominal swing from `from` (at rest) to `to` between `t_lift` and `t_land`, ground at `ground_z`.
    pub fn new(
        params: SwingParameters,
        from: &Footstep,
        to: &Footstep,
        t_lift: f64,
        t_land: f64,
        ground_z: f64,
    ) -> Self {
        let start = FootState::at_rest(from, ground_z);
        let mut s = Self {
            t_lift,
            t_land,
            t_from: t_lift,
            // no apex passed yet (plan_from goes up to the apex only before the last one)
            t_split: f64::INFINITY,
            x: Quintic::constant(start.p_W.x),
            y: Quintic::constant(start.p_W.y),
            yaw: Quintic::constant(start.yaw),
            z_first: Quintic::constant(ground_z),
            z_second: Quintic::constant(ground_z),
            ground_z,
            params,
        };
        s.plan_from(t_lift, &start, to, t_land);
        s
    }

    fn plan_from(&mut self, t: f64, st: &FootState, to: &Footstep, t_land: f64) {
        let t_rem = (t_land - t).max(0.0);
        self.t_from = t;
        self.t_land = t_land;
        self.x = Quintic::new(st.p_W.x, st.v_W.x, st.a_W.x, to.p_W.x, 0.0, 0.0, t_rem);
        self.y = Quintic::new(st.p_W.y, st.v_W.y, st.a_W.y, to.p_W.y, 0.0, 0.0, t_rem);
        let yaw_target = st.yaw + wrap_angle(to.yaw - st.yaw);
        self.yaw = Quintic::new(st.yaw, st.yaw_rate, st.yaw_acc, yaw_target, 0.0, 0.0, t_rem);
        let t_apex = self.t_lift + self.params.apex_ratio * (t_land - self.t_lift);
        let apex_z = self.ground_z + self.params.step_height;
        let v_land = -self.params.landing_velocity;
        // Up to the apex unless the foot has passed the last planned one: a re-plan that delays
        // the touch-down never sends a descending foot back up to a later apex.
        if t_apex - t > 1e-3 && t < self.t_split {
            self.t_split = t_apex;
            self.z_first = Quintic::new(st.p_W.z, st.v_W.z, st.a_W.z, apex_z, 0.0, 0.0, t_apex - t);
            self.z_second = Quintic::new(
                apex_z,
                0.0,
                0.0,
                self.ground_z,
                v_land,
                0.0,
                t_land - t_apex,
            );
        } else {
            self.t_split = t;
            self.z_first = Quintic::constant(st.p_W.z);
            self.z_second = Quintic::new(
                st.p_W.z,
                st.v_W.z,
                st.a_W.z,
                self.ground_z,
                v_land,
                0.0,
                t_rem,
            );
        }
    }

    /// Re-plans from the state at time `t` to a new target and touch-down time. Skipped (returns
    /// `false`) when less than `min_replan_time` remains either before the old or the new touch-down.
    pub fn replan(&mut self, t: f64, to: &Footstep, t_land: f64) -> bool {
        if self.t_land - t < self.params.min_replan_time || t_land - t < self.params.min_replan_time
        {
            return false;
        }
        let st = self.evaluate(t);
        self.plan_from(t, &st, to, t_land);
        true
    }

    /// Foot state at time `t` (clamped to the swing interval).
    pub fn evaluate(&self, t: f64) -> FootState {
        let tau = t - self.t_from;
        let (x, vx, ax) = self.x.eval(tau);
        let (y, vy, ay) = self.y.eval(tau);
        let (yaw, wz, az) = self.yaw.eval(tau);
        let (z, vz, azz) = if t < self.t_split {
            self.z_first.eval(tau)
        } else {
            self.z_second.eval(t - self.t_split)
        };
        FootState {
            p_W: Vector3::new(x, y, z),
            yaw,
            v_W: Vector3::new(vx, vy, vz),
            yaw_rate: wz,
            a_W: Vector3::new(ax, ay, azz),
            yaw_acc: az,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Foot;
    use nalgebra::Vector2;

    /// A footstep of `foot` at (x, y) [m] with `yaw` [rad], world frame.
    fn step(foot: Foot, x: f64, y: f64, yaw: f64) -> Footstep {
        Footstep {
            foot,
            p_W: Vector2::new(x, y),
            yaw,
        }
    }

    /// A re-plan after the apex that delays the touch-down keeps the foot low (never above its
    /// height at the re-plan, never more than 3 mm above its lowest point since), and still lands
    /// on the new target at the new time; before, it went back up to a later apex (25 mm).
    #[test]
    fn a_delaying_replan_after_the_apex_does_not_go_back_up_to_the_apex() {
        let p = SwingParameters::default();
        let from = step(Foot::Right, 0.0, -0.075, 0.0);
        let to = step(Foot::Right, 0.2, -0.075, 0.0);
        let mut s = SwingTrajectory::new(p, &from, &to, 1.0, 1.56, 0.0);
        let t = 1.0 + 0.9 * 0.56; // past the apex (0.8)
        let z0 = s.evaluate(t).p_W.z;
        assert!(s.evaluate(t).v_W.z < 0.0);
        let to2 = step(Foot::Right, 0.25, -0.2, 0.0);
        assert!(s.replan(t, &to2, 1.66));
        // (the stretched quintic dips and rises again by 1.9 mm here: bounded by 3 mm)
        let mut z_min = z0;
        for k in 1..=200 {
            let tk = t + (1.66 - t) * f64::from(k) / 200.0;
            let z = s.evaluate(tk).p_W.z;
            assert!(
                z <= z0 + 1e-12,
                "above the re-plan height at {tk}: {z0} -> {z}"
            );
            assert!(z <= z_min + 3e-3, "rises at {tk}: {z_min} -> {z}");
            z_min = z_min.min(z);
        }
        let e = s.evaluate(1.66);
        assert!((e.p_W - Vector3::new(0.25, -0.2, 0.0)).norm() < 1e-12);
        // before the apex a delaying re-plan still goes up to the (later) apex
        let mut s = SwingTrajectory::new(p, &from, &to, 1.0, 1.56, 0.0);
        assert!(s.replan(1.2, &to2, 1.66));
        let apex = s.evaluate(1.0 + 0.8 * 0.66);
        assert!((apex.p_W.z - p.step_height).abs() < 1e-12);
    }

    #[test]
    fn nominal_swing_boundary_and_apex() {
        let p = SwingParameters::default();
        let from = step(Foot::Right, 0.0, -0.075, 0.0);
        let to = step(Foot::Right, 0.2, -0.075, 0.1);
        let s = SwingTrajectory::new(p, &from, &to, 1.0, 1.7, 0.0);
        let a = s.evaluate(1.0);
        assert!((a.p_W - Vector3::new(0.0, -0.075, 0.0)).norm() < 1e-12 && a.v_W.norm() < 1e-12);
        let apex = s.evaluate(1.0 + 0.8 * 0.7);
        assert!((apex.p_W.z - 0.025).abs() < 1e-12 && apex.v_W.z.abs() < 1e-12);
        let e = s.evaluate(1.7);
        assert!((e.p_W - Vector3::new(0.2, -0.075, 0.0)).norm() < 1e-12 && e.v_W.norm() < 1e-9);
        assert!((e.yaw - 0.1).abs() < 1e-12);
        // Just before touch-down: on the ground, moving down at the landing velocity.
        let l = s.evaluate(1.7 - 1e-9);
        assert!(l.p_W.z.abs() < 1e-9, "z {}", l.p_W.z);
        assert!(
            (l.v_W.z + p.landing_velocity).abs() < 1e-6,
            "v_z {}",
            l.v_W.z
        );
        assert!(l.v_W.xy().norm() < 1e-6);
    }

    /// A capture step: the target jumps 10–25 cm sideways and the landing comes 0.1–0.3 s early,
    /// at any time of the swing; the re-planned foot lands exactly there, then, on the ground
    /// moving down at the landing velocity, and stays above the ground on the way.
    #[test]
    fn replanned_capture_step_lands_on_target_at_the_new_time() {
        let p = SwingParameters::default();
        let from = step(Foot::Right, 0.0, -0.075, 0.0);
        let to = step(Foot::Right, 0.12, -0.075, 0.0);
        let (t_lift, t_land) = (1.0, 1.56);
        for jump in [0.10, 0.25] {
            for early in [0.1, 0.3] {
                for share in [0.1, 0.3, 0.5] {
                    let t_re = t_lift + share * (t_land - t_lift);
                    let new_land = t_land - early;
                    if new_land - t_re < 0.05 {
                        continue;
                    }
                    let mut s = SwingTrajectory::new(p, &from, &to, t_lift, t_land, 0.0);
                    let target = Footstep {
                        p_W: Vector2::new(0.10, -0.075 - jump),
                        ..to
                    };
                    assert!(s.replan(t_re, &target, new_land));
                    let l = s.evaluate(new_land - 1e-9);
                    assert!(
                        (l.p_W.xy() - target.p_W).norm() < 1e-6,
                        "{jump} {early} {share}"
                    );
                    assert!(l.p_W.z.abs() < 1e-6 && (l.v_W.z + p.landing_velocity).abs() < 1e-5);
                    let n = 200;
                    for i in 0..n {
                        let t = t_re + (new_land - t_re) * i as f64 / n as f64;
                        assert!(s.evaluate(t).p_W.z > -1e-9, "below ground at {t}");
                    }
                }
            }
        }
    }

    #[test]
    fn replan_is_continuous_in_position_velocity_acceleration() {
        let p = SwingParameters::default();
        let from = step(Foot::Left, 0.0, 0.075, 0.0);
        let to = step(Foot::Left, 0.2, 0.075, 0.0);
        for t_re in [1.2, 1.65] {
            let mut s = SwingTrajectory::new(p, &from, &to, 1.0, 1.7, 0.0);
            let before = s.evaluate(t_re);
            let new_to = Footstep {
                p_W: Vector2::new(0.25, 0.12),
                ..to
            };
            assert!(s.replan(t_re, &new_to, 1.6 + (t_re - 1.2)));
            let after = s.evaluate(t_re);
            assert!((before.p_W - after.p_W).norm() < 1e-12);
            assert!((before.v_W - after.v_W).norm() < 1e-10);
            assert!((before.a_W - after.a_W).norm() < 1e-8);
            let land = s.evaluate(s.t_land);
            assert!(
                (land.p_W - Vector3::new(0.25, 0.12, 0.0)).norm() < 1e-10 && land.v_W.norm() < 1e-8
            );
        }
    }
}
