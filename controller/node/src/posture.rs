//! Initial crouched posture by Gauss–Newton inverse kinematics on the controller's own model.
//!
//! Unknowns (both legs alike, so the posture is left/right symmetric): `x = [hip_pitch, knee,
//! ankle_pitch]` [rad]; hip/ankle roll, hip yaw and the torso are 0, the arms as configured.
//! With the base at the identity, residuals (3):
//! 1. sole pitch relative to the level pelvis: the `y` component of `log(base_R_sole_0ᵀ base_R_sole)`,
//!    base_R_sole_0 = the all-zero orientation (Rz(π)), so the pelvis is level when the sole is flat;
//! 2. CoM `x` in the sole frame minus `com_x_in_sole` (CoM over the support centre);
//! 3. CoM height above the contact plane (the plane of the left contact frame `l_sole_contact`,
//!    on the sole box's lower face, 0.0105 m below the sole frame) minus `com_height`.
//!
//! Jacobian by central differences (h = 1e-6 rad), at most 30 iterations, converged when
//! ‖residual‖ < 1e-9. Runs once at start-up (allocates).

use icub_model::{com, forward_kinematics_position, frame_pose, FootFrames, Model};
use nalgebra::{DVector, Matrix3, Rotation3, Vector3};

use crate::config::PostureConfig;
use crate::error::ControllerError;

fn joint(model: &Model, name: &str) -> Result<usize, ControllerError> {
    model
        .joint_index(name)
        .ok_or_else(|| ControllerError::Posture(format!("joint '{name}' missing in the model")))
}

/// Solves the crouched posture; returns the 23 joint positions [rad] (model joint order).
/// `left`: the left foot's frames ([`Model::add_contact_frames`]).
pub fn solve_crouched_posture(
    model: &Model,
    cfg: &PostureConfig,
    left: &FootFrames,
) -> Result<Vec<f64>, ControllerError> {
    let mut data = icub_model::Data::new(model);
    let n = model.n_joints();
    let mut s = vec![0.0; n];
    for side in ["l", "r"] {
        s[joint(model, &format!("{side}_shoulder_pitch"))?] = cfg.shoulder_pitch;
        s[joint(model, &format!("{side}_shoulder_roll"))?] = cfg.shoulder_roll;
        s[joint(model, &format!("{side}_elbow"))?] = cfg.elbow;
    }
    let idx = [
        [
            joint(model, "l_hip_pitch")?,
            joint(model, "l_knee")?,
            joint(model, "l_ankle_pitch")?,
        ],
        [
            joint(model, "r_hip_pitch")?,
            joint(model, "r_knee")?,
            joint(model, "r_ankle_pitch")?,
        ],
    ];
    // Height of the sole frame above its contact frame (the contact plane), from the model.
    let sole_height = -model.frames()[left.contact.index()]
        .parent_T_frame
        .translation
        .z;
    let mut q = model.neutral_configuration();
    let r0 = Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
    let mut residual = |x: &Vector3<f64>,
                        s: &mut Vec<f64>,
                        q: &mut DVector<f64>|
     -> Result<Vector3<f64>, ControllerError> {
        for leg in idx {
            for k in 0..3 {
                s[leg[k]] = x[k];
            }
        }
        q.rows_mut(7, n).copy_from_slice(s);
        forward_kinematics_position(model, &mut data, q)?;
        let base_T_sole = frame_pose(model, &data, left.sole)?;
        let c = com(model, &mut data)?;
        let p_sole_com = base_T_sole.rotation.inverse() * (c - base_T_sole.translation.vector);
        let e_rot = (r0.inverse() * base_T_sole.rotation).scaled_axis();
        Ok(Vector3::new(
            e_rot.y,
            p_sole_com.x - cfg.com_x_in_sole,
            p_sole_com.z + sole_height - cfg.com_height,
        ))
    };
    let mut x = Vector3::new(0.4, -0.8, -0.4);
    for _ in 0..30 {
        let r = residual(&x, &mut s, &mut q)?;
        if r.norm() < 1e-9 {
            let lim = model.joint_limits();
            for (k, &v) in s.iter().enumerate() {
                if v < lim[k].lower || v > lim[k].upper {
                    return Err(ControllerError::Posture(format!(
                        "posture.com_height = {} m needs joint '{}' = {v:.3} rad, outside its limits [{:.3}, {:.3}]",
                        cfg.com_height,
                        model.joint_names()[k],
                        lim[k].lower,
                        lim[k].upper
                    )));
                }
            }
            return Ok(s);
        }
        let h = 1e-6;
        let mut jac = Matrix3::zeros();
        for k in 0..3 {
            let mut xp = x;
            xp[k] += h;
            let mut xm = x;
            xm[k] -= h;
            let d = (residual(&xp, &mut s, &mut q)? - residual(&xm, &mut s, &mut q)?) / (2.0 * h);
            jac.set_column(k, &d);
        }
        let dx = jac.lu().solve(&(-r)).ok_or_else(|| {
            ControllerError::Posture("singular IK Jacobian (straight knees?)".to_string())
        })?;
        x += dx.map(|v| v.clamp(-0.2, 0.2));
    }
    Err(ControllerError::Posture(format!(
        "IK for posture.com_height = {} m did not converge (unreachable height?)",
        cfg.com_height
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crouched_posture_meets_its_targets() {
        let description = robot_description::RobotDescription::load(None).unwrap();
        let mut model = Model::from_description(&description, &Default::default()).unwrap();
        let feet = model.add_contact_frames(description.contact()).unwrap();
        let h = description.contact().sole_to_contact();
        let cfg = PostureConfig::default();
        let s = solve_crouched_posture(&model, &cfg, &feet[0]).unwrap();
        let k = model.joint_index("l_knee").unwrap();
        assert!(s[k] < -0.3, "knee must be bent: {}", s[k]);
        // Independent check: with the left sole flat on the ground the CoM is at the target height.
        let mut data = icub_model::Data::new(&model);
        let mut q = model.neutral_configuration();
        q.rows_mut(7, model.n_joints()).copy_from_slice(&s);
        forward_kinematics_position(&model, &mut data, &q).unwrap();
        let sole = frame_pose(&model, &data, model.frame_id("l_sole").unwrap()).unwrap();
        let c = sole.inverse() * nalgebra::Point3::from(com(&model, &mut data).unwrap());
        assert!((c.z + h - cfg.com_height).abs() < 1e-6, "{c}");
        assert!((c.x - cfg.com_x_in_sole).abs() < 1e-6, "{c}");
    }
}
