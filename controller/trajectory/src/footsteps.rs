//! Footstep planner: straight line or circular path, alternating feet, ending with the feet side
//! by side.
//!
//! The path is a centre line starting at the midpoint of the initial feet with the mean initial
//! yaw. Footstep `k = 1..N` sits at arc length `s_k = k L` (L = `step_length`), offset by
//! `± step_width/2` along the path normal, with the path heading as yaw; the closing step
//! `N + 1` puts the other foot beside footstep `N` (same `s`). So the first step moves the swing
//! foot by `L`, later ones by a stride `2L`.
//!
//! Circular path of radius `R`, turning direction `d = ±1` (left = +1):
//! `θ(s) = θ0 + d s/R`, centre `c = P0 + d R n(θ0)`, `P(s) = c − d R n(θ(s))`, with
//! `n(θ) = (−sin θ, cos θ)` the left normal.
//!
//! Reachability limits, checked for every step (landing foot expressed in the yaw frame of the
//! stance foot it steps from): forward `|x| <= max_step_length`; lateral separation
//! (towards the landing foot's side) in `[min_step_width, max_step_width]` — this also forbids
//! leg crossing; `|Δyaw| <= max_yaw_change`. Each limit holds within a tolerance
//! ([`REACH_TOLERANCE`] m, [`YAW_TOLERANCE`] rad): a path planned from the measured feet (which
//! stand a fraction of a millimetre off their planned places after a walk) is not refused for
//! it. A violation beyond the tolerance is an error naming the parameter.
//!
//! | parameter | unit | default |
//! |---|---|---|
//! | `step_length` | m | `gait.step_length` of the parameter table (0.12) |
//! | `step_width` | m | `gait.step_width` (0.15) |
//! | `max_step_length` | m | 0.16 |
//! | `min_step_width` | m | 0.13 |
//! | `max_step_width` | m | 0.25 |
//! | `max_yaw_change` | rad | 0.35 |
//! | `number_of_steps` | – | `gait.num_steps` (12) |
//! | `first_swing_foot` | – | `Foot::Right` |

use nalgebra::{Rotation2, Vector2};

use crate::{check_range, wrap_angle, TrajectoryError};
use walking_parameters::{check_fields, gait, Field};

/// Smallest distance between the feet [m]: the lower end of `gait.step_width`'s range (also
/// the adaptation's lateral bound).
pub const MIN_STEP_WIDTH: f64 = match gait::STEP_WIDTH.range.lower() {
    Some(w) => w,
    None => 0.0,
};

/// Which foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Foot {
    Left,
    Right,
}

impl Foot {
    /// The other foot.
    pub fn other(self) -> Foot {
        match self {
            Foot::Left => Foot::Right,
            Foot::Right => Foot::Left,
        }
    }
    /// +1 for the left foot, −1 for the right (sign of its lateral side).
    pub fn side(self) -> f64 {
        match self {
            Foot::Left => 1.0,
            Foot::Right => -1.0,
        }
    }
}

/// A foot placement on flat ground: sole position `p_W` (m, world x-y) and yaw (rad, about world z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footstep {
    pub foot: Foot,
    pub p_W: Vector2<f64>,
    pub yaw: f64,
}

impl Footstep {
    /// `W_R_foot` in the plane.
    pub fn rotation(&self) -> Rotation2<f64> {
        Rotation2::new(self.yaw)
    }
    /// Point given in this foot's yaw frame (m), expressed in the world frame.
    pub fn p_W_point(&self, p_F: Vector2<f64>) -> Vector2<f64> {
        self.p_W + self.rotation() * p_F
    }
}

/// Turning direction of a circular path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TurnDirection {
    Left,
    Right,
}

/// Path followed by the centre line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PathShape {
    Straight,
    /// Circle of `radius` (m, centre line) turning towards `direction`.
    Circular {
        radius: f64,
        direction: TurnDirection,
    },
}

/// Footstep planner parameters (table in the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootstepPlannerParameters {
    pub step_length: f64,
    pub step_width: f64,
    pub max_step_length: f64,
    pub min_step_width: f64,
    pub max_step_width: f64,
    pub max_yaw_change: f64,
    pub number_of_steps: usize,
    pub first_swing_foot: Foot,
}

impl Default for FootstepPlannerParameters {
    fn default() -> Self {
        Self {
            step_length: gait::STEP_LENGTH.default,
            step_width: gait::STEP_WIDTH.default,
            max_step_length: gait::STEP_LENGTH.range.declared_max().unwrap_or_default(),
            min_step_width: MIN_STEP_WIDTH,
            max_step_width: gait::STEP_WIDTH.range.declared_max().unwrap_or_default(),
            max_yaw_change: 0.35,
            number_of_steps: gait::NUM_STEPS.default_count() as usize,
            first_swing_foot: Foot::Right,
        }
    }
}

impl FootstepPlannerParameters {
    /// The fields that are table parameters, with their entries.
    pub fn table_fields(&mut self) -> [Field<'_>; 3] {
        [
            Field::Real(&mut self.step_length, &gait::STEP_LENGTH),
            Field::Real(&mut self.step_width, &gait::STEP_WIDTH),
            Field::Size(&mut self.number_of_steps, &gait::NUM_STEPS),
        ]
    }

    /// Checks every parameter (table ones against their entries); the error names the first
    /// bad one.
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        check_fields(self.clone().table_fields())?;
        check_range("max_step_length", self.max_step_length, 1e-3, 1.0)?;
        check_range("min_step_width", self.min_step_width, 0.0, 1.0)?;
        check_range(
            "max_step_width",
            self.max_step_width,
            self.min_step_width,
            1.0,
        )?;
        check_range(
            "step_width",
            self.step_width,
            self.min_step_width,
            self.max_step_width,
        )?;
        check_range(
            "max_yaw_change",
            self.max_yaw_change,
            0.0,
            std::f64::consts::FRAC_PI_2,
        )?;
        Ok(())
    }
}

/// Plans the contact sequence `C_0 .. C_{K+1}` (K = `number_of_steps + 1` steps):
/// `C_0` is the initial pose of the first swing foot, `C_1` the initial stance foot, `C_{k+1}`
/// the landing of step `k` (stance `C_k`, swing from `C_{k−1}`). The last contact is beside
/// `C_K`. Allocates (planning time only).
pub fn plan_footsteps(
    params: &FootstepPlannerParameters,
    path: &PathShape,
    left_initial: &Footstep,
    right_initial: &Footstep,
) -> Result<Vec<Footstep>, TrajectoryError> {
    params.validate()?;
    for (name, f) in [
        ("left_initial", left_initial),
        ("right_initial", right_initial),
    ] {
        if !(f.p_W.iter().all(|v| v.is_finite()) && f.yaw.is_finite()) {
            return Err(TrajectoryError::InvalidInput {
                name,
                reason: "pose not finite",
            });
        }
    }
    let p0 = 0.5 * (left_initial.p_W + right_initial.p_W);
    let theta0 = (left_initial.yaw.sin() + right_initial.yaw.sin())
        .atan2(left_initial.yaw.cos() + right_initial.yaw.cos());
    let lateral = (Rotation2::new(theta0).inverse() * (left_initial.p_W - right_initial.p_W)).y;
    if lateral <= 0.0 {
        return Err(TrajectoryError::InvalidInput {
            name: "left_initial",
            reason: "left foot is not on the left of the right foot",
        });
    }
    let normal = |th: f64| Vector2::new(-th.sin(), th.cos());
    let centre_line = |s: f64| -> Result<(Vector2<f64>, f64), TrajectoryError> {
        match *path {
            PathShape::Straight => Ok((p0 + s * Vector2::new(theta0.cos(), theta0.sin()), theta0)),
            PathShape::Circular { radius, direction } => {
                let d = if direction == TurnDirection::Left {
                    1.0
                } else {
                    -1.0
                };
                let th = theta0 + d * s / radius;
                let centre = p0 + d * radius * normal(theta0);
                Ok((centre - d * radius * normal(th), th))
            }
        }
    };
    if let PathShape::Circular { radius, .. } = *path {
        check_range("radius", radius, params.step_width, 1e6)?;
    }
    let n = params.number_of_steps;
    let first = params.first_swing_foot;
    let (swing0, stance0) = match first {
        Foot::Left => (*left_initial, *right_initial),
        Foot::Right => (*right_initial, *left_initial),
    };
    let mut contacts = Vec::with_capacity(n + 3);
    contacts.push(swing0);
    contacts.push(stance0);
    let mut foot = first;
    for k in 1..=(n + 1) {
        let s = (k.min(n)) as f64 * params.step_length;
        let (c, th) = centre_line(s)?;
        contacts.push(Footstep {
            foot,
            p_W: c + foot.side() * 0.5 * params.step_width * normal(th),
            yaw: th,
        });
        foot = foot.other();
    }
    check_reachability(params, &contacts)?;
    Ok(contacts)
}

/// Tolerance of the step length and width limits (m): measured feet are off their planned
/// places by a fraction of a millimetre (foot slip, touch-down error).
pub const REACH_TOLERANCE: f64 = 0.002;
/// Tolerance of the yaw-change limit (rad).
pub const YAW_TOLERANCE: f64 = 0.005;

/// Checks every step of a contact sequence against the reachability limits, within
/// [`REACH_TOLERANCE`] and [`YAW_TOLERANCE`] (see module doc).
pub fn check_reachability(
    params: &FootstepPlannerParameters,
    contacts: &[Footstep],
) -> Result<(), TrajectoryError> {
    for k in 1..contacts.len().saturating_sub(1) {
        let stance = &contacts[k];
        let land = &contacts[k + 1];
        let d = stance.rotation().inverse() * (land.p_W - stance.p_W);
        if d.x.abs() > params.max_step_length + REACH_TOLERANCE {
            return Err(TrajectoryError::Reachability {
                step: k,
                quantity: "forward step length",
                value: d.x.abs(),
                limit: params.max_step_length,
                parameter: "max_step_length",
            });
        }
        let lat = land.foot.side() * d.y;
        if lat < params.min_step_width - REACH_TOLERANCE {
            return Err(TrajectoryError::Reachability {
                step: k,
                quantity: "lateral separation",
                value: lat,
                limit: params.min_step_width,
                parameter: "min_step_width",
            });
        }
        if lat > params.max_step_width + REACH_TOLERANCE {
            return Err(TrajectoryError::Reachability {
                step: k,
                quantity: "lateral separation",
                value: lat,
                limit: params.max_step_width,
                parameter: "max_step_width",
            });
        }
        let dyaw = wrap_angle(land.yaw - stance.yaw).abs();
        if dyaw > params.max_yaw_change + YAW_TOLERANCE {
            return Err(TrajectoryError::Reachability {
                step: k,
                quantity: "yaw change",
                value: dyaw,
                limit: params.max_yaw_change,
                parameter: "max_yaw_change",
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feet() -> (Footstep, Footstep) {
        (
            Footstep {
                foot: Foot::Left,
                p_W: Vector2::new(0.0, 0.075),
                yaw: 0.0,
            },
            Footstep {
                foot: Foot::Right,
                p_W: Vector2::new(0.0, -0.075),
                yaw: 0.0,
            },
        )
    }

    #[test]
    fn straight_path_alternates_and_ends_side_by_side() {
        let (l, r) = feet();
        let p = FootstepPlannerParameters::default();
        let c = plan_footsteps(&p, &PathShape::Straight, &l, &r).unwrap();
        assert_eq!(c.len(), p.number_of_steps + 3);
        assert_eq!(c[0].foot, Foot::Right);
        for k in 1..c.len() {
            assert_ne!(c[k].foot, c[k - 1].foot);
        }
        let last = c[c.len() - 1];
        let prev = c[c.len() - 2];
        assert!((last.p_W.x - prev.p_W.x).abs() < 1e-12);
        assert!(((prev.p_W - last.p_W).norm() - p.step_width).abs() < 1e-12);
        assert!((c[2].p_W.x - p.step_length).abs() < 1e-12 && (c[2].p_W.y + 0.075).abs() < 1e-12);
        assert!((prev.p_W.x - p.number_of_steps as f64 * p.step_length).abs() < 1e-12);
    }

    #[test]
    fn circular_path_stays_on_circle() {
        let (l, r) = feet();
        let p = FootstepPlannerParameters {
            number_of_steps: 12,
            ..Default::default()
        };
        let radius = 0.8;
        let c = plan_footsteps(
            &p,
            &PathShape::Circular {
                radius,
                direction: TurnDirection::Left,
            },
            &l,
            &r,
        )
        .unwrap();
        let centre = Vector2::new(0.0, radius);
        for f in &c[2..] {
            let expected = radius - f.foot.side() * 0.5 * p.step_width;
            assert!(((f.p_W - centre).norm() - expected).abs() < 1e-12);
        }
        // heading grows by L/R per step
        assert!((c[3].yaw - 2.0 * p.step_length / radius).abs() < 1e-12);
        let cr = plan_footsteps(
            &p,
            &PathShape::Circular {
                radius,
                direction: TurnDirection::Right,
            },
            &l,
            &r,
        )
        .unwrap();
        assert!(cr[5].yaw < 0.0 && cr[5].p_W.y < 0.0);
    }

    #[test]
    fn reachability_violations_name_the_parameter() {
        let (l, r) = feet();
        let p = FootstepPlannerParameters {
            step_length: 0.15,
            max_step_length: 0.1,
            ..Default::default()
        };
        match plan_footsteps(&p, &PathShape::Straight, &l, &r) {
            Err(TrajectoryError::Reachability { parameter, .. }) => {
                assert_eq!(parameter, "max_step_length")
            }
            other => panic!("{other:?}"),
        }
        let p = FootstepPlannerParameters {
            step_length: 0.10,
            max_yaw_change: 0.1,
            ..Default::default()
        };
        match plan_footsteps(
            &p,
            &PathShape::Circular {
                radius: 0.5,
                direction: TurnDirection::Left,
            },
            &l,
            &r,
        ) {
            Err(TrajectoryError::Reachability { parameter, .. }) => {
                assert_eq!(parameter, "max_yaw_change")
            }
            other => panic!("{other:?}"),
        }
        let p = FootstepPlannerParameters {
            step_width: 0.1,
            ..Default::default()
        };
        match p.validate() {
            Err(TrajectoryError::Parameter(e)) => assert_eq!(e.parameter, "gait.step_width"),
            other => panic!("{other:?}"),
        }
    }
}
