//! Names of the URDF frames (links) the walking system uses, and their conventions.
//!
//! - `root_link` (pelvis, the floating base): x BACKWARD, y to the robot's right, z up;
//! - `l_sole`/`r_sole`: x forward, y left, z up (normal to the sole); with all joints at 0 they
//!   are rotated by π about z relative to `root_link`;
//! - `chest`: the torso frame after `torso_yaw`.

/// Left sole frame (x forward, z up), attached to `l_foot` by a fixed joint.
pub const L_SOLE: &str = "l_sole";
/// Right sole frame.
pub const R_SOLE: &str = "r_sole";
/// Pelvis, the floating base (x backward, y right, z up).
pub const ROOT_LINK: &str = "root_link";
/// Torso (chest) frame, child of torso_yaw.
pub const CHEST: &str = "chest";
/// The sole frames, `[left, right]` (indices [`crate::LEFT`], [`crate::RIGHT`]).
pub const SOLE_FRAMES: [&str; 2] = [L_SOLE, R_SOLE];
