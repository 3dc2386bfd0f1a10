#![allow(non_snake_case)] // frame notation: world_T_body, J_W_lsole
#![allow(rustdoc::broken_intra_doc_links)] // units are written in brackets: [m], [rad/s]
//! iCub model: URDF loading, the reduced walking model and floating-base rigid-body dynamics.
//!
//! - Model: iCubGazeboV2_5 (PyPI `icub-models`), found by [`locate_icub_urdf`]; reduced to a floating
//!   base + the 23 [`WALKING_JOINTS`] ([`ReducedModelOptions`]); every other joint locked (default 0)
//!   and its bodies' inertia merged into the parent body. Total mass 33.06 kg.
//! - `q` (nq = 30) = `[p_W_base (3) [m], world_R_base quaternion (x, y, z, w), joints (23) [rad]]`.
//! - `ν` (nv = 29) = `[v_base (3) [m/s], ω_base (3) [rad/s], q̇ (23) [rad/s]]`, base origin velocity and
//!   angular velocity expressed in the BASE (root_link) frame (pinocchio's free-flyer convention).
//!   [`state::nu_from_lcm`] builds it from the LCM world-frame velocities.
//! - 6-vectors and Jacobian rows are `[linear; angular]`; [`ReferenceFrame`] selects WORLD, LOCAL or
//!   LOCAL_WORLD_ALIGNED exactly as pinocchio.
//! - iCub frames: `root_link` (pelvis, the floating base) has x BACKWARD, y to the robot's right, z up;
//!   `l_sole`/`r_sole` have x forward, z up (normal to the sole). With all joints at 0 the soles are
//!   rotated by π about z relative to root_link, so standing with the feet aligned to the world axes
//!   means `world_R_base = Rz(π)`. `chest` is the torso frame after torso_yaw.
//! - Verified against pinocchio 4.1.0 to ~1e-13 (tests/pinocchio_reference.rs).
//!
//! ```no_run
//! use icub_model::*;
//! let model = Model::icub_walking(None)?;          // iCubGazeboV2_5, 23 walking joints
//! let mut data = Data::new(&model);                // preallocated workspace
//! let l_sole = model.frame_id("l_sole").unwrap();
//! let q = model.neutral_configuration();           // [p_W_base, quat (x,y,z,w), joints]
//! let nu = nalgebra::DVector::zeros(model.nv());   // [v_base, ω_base (BASE frame), q̇]
//! compute_all_terms(&model, &mut data, &q, &nu)?;
//! let mut j = nalgebra::DMatrix::zeros(6, model.nv());
//! frame_jacobian(&model, &data, l_sole, ReferenceFrame::LocalWorldAligned, &mut j)?;
//! let jdot_v = frame_jdot_v(&model, &data, l_sole, ReferenceFrame::LocalWorldAligned)?;
//! let m = data.mass_matrix();
//! # Ok::<(), ModelError>(())
//! ```

mod algorithms;
mod locate;
mod model;
mod spatial;
pub mod state;

pub use algorithms::{
    centroidal_momentum, centroidal_momentum_bias, centroidal_momentum_matrix, com, com_jacobian,
    com_velocity, compute_all_terms, crba, forward_kinematics, forward_kinematics_position,
    frame_jacobian, frame_jdot_v, frame_pose, frame_velocity, gravity, nonlinear_effects,
    update_frame_placements, Data, ReferenceFrame,
};
pub use locate::{locate_icub_urdf, LocateError, URDF_ENV_VAR, URDF_IN_PREFIX};
pub use model::{Frame, FrameId, JointKind, JointLimits, Model, ModelError, ReducedModelOptions};

/// Names of the frames the walking controller uses.
pub mod frames {
    /// Left sole frame (x forward, z up), attached to l_foot by a fixed joint.
    pub const L_SOLE: &str = "l_sole";
    /// Right sole frame.
    pub const R_SOLE: &str = "r_sole";
    /// Pelvis, the floating base (x backward, y right, z up).
    pub const ROOT_LINK: &str = "root_link";
    /// Torso (chest) frame, child of torso_yaw.
    pub const CHEST: &str = "chest";
}

/// The 23 joints the iCub walking controllers actuate, in the order used by every
/// joint vector of the system (LCM messages, the model's generalised coordinates after
/// the floating base, torque commands).
#[rustfmt::skip]
pub const WALKING_JOINTS: [&str; 23] = [
    "torso_pitch", "torso_roll", "torso_yaw",
    "l_shoulder_pitch", "l_shoulder_roll", "l_shoulder_yaw", "l_elbow",
    "r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow",
    "l_hip_pitch", "l_hip_roll", "l_hip_yaw", "l_knee", "l_ankle_pitch", "l_ankle_roll",
    "r_hip_pitch", "r_hip_roll", "r_hip_yaw", "r_knee", "r_ankle_pitch", "r_ankle_roll",
];
