#![allow(non_snake_case)] // frame notation: W_T_body, J_W_lsole
#![allow(rustdoc::broken_intra_doc_links)] // units are written in brackets: [m], [rad/s]
//! iCub model: URDF loading, the reduced walking model and floating-base rigid-body dynamics.
//!
//! - The robot description (URDF lookup, joint order, frames, sole geometry, URDF tree analysis)
//!   lives in the `robot_description` crate; this crate builds the dynamics model on it.
//! - Model: iCubGazeboV2_5 (PyPI `icub-models`), found by [`locate_icub_urdf`]; reduced to a floating
//!   base + the 23 [`WALKING_JOINTS`] ([`ReducedModelOptions`]); every other joint locked (default 0)
//!   and its bodies' inertia merged into the parent body. Total mass 33.06 kg.
//! - `q` (nq = 30) = `[p_W_base (3) [m], W_R_base quaternion (x, y, z, w), joints (23) [rad]]`.
//! - `ν` (nv = 29) = `[v_base (3) [m/s], ω_base (3) [rad/s], q̇ (23) [rad/s]]`, base origin velocity and
//!   angular velocity expressed in the BASE (root_link) frame (pinocchio's free-flyer convention).
//!   [`state::nu_from_lcm`] builds it from the LCM world-frame velocities.
//! - 6-vectors and Jacobian rows are `[linear; angular]`; [`ReferenceFrame`] selects WORLD, LOCAL or
//!   LOCAL_WORLD_ALIGNED exactly as pinocchio.
//! - iCub frames: `root_link` (pelvis, the floating base) has x BACKWARD, y to the robot's right, z up;
//!   `l_sole`/`r_sole` have x forward, z up (normal to the sole). With all joints at 0 the soles are
//!   rotated by π about z relative to root_link, so standing with the feet aligned to the world axes
//!   means `W_R_base = Rz(π)`. `chest` is the torso frame after torso_yaw.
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
mod model;
mod spatial;
pub mod state;

pub use algorithms::{
    attached_frame_motion, centroidal_momentum, centroidal_momentum_bias,
    centroidal_momentum_matrix, com, com_jacobian, com_velocity, compute_all_terms, crba,
    forward_kinematics, forward_kinematics_position, frame_jacobian, frame_jdot_v, frame_pose,
    frame_velocity, gravity, nonlinear_effects, update_frame_placements, Data, FrameMotion,
    ReferenceFrame,
};
pub use model::{
    FootFrames, Frame, FrameId, JointKind, JointLimits, Model, ModelError, ReducedModelOptions,
};
/// The URDF lookup (re-exported from [`robot_description`], its one home).
pub use robot_description::{locate_icub_urdf, LocateError, URDF_ENV_VAR, URDF_IN_PREFIX};

/// Frame names (re-exported from [`robot_description::frames`], their one home).
pub use robot_description::frames;
/// The walking joint order (re-exported from [`robot_description`], its one home).
pub use robot_description::WALKING_JOINTS;
