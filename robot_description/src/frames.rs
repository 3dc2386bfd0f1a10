//! Names of the URDF frames (links) the walking system uses, and their conventions.
//!
//! - `root_link` (pelvis, the floating base): x BACKWARD, y to the robot's right, z up;
//! - `l_sole`/`r_sole`: x forward, y left, z up (normal to the sole); with all joints at 0 they
//!   are rotated by π about z relative to `root_link`;
//! - `chest`: the torso frame after `torso_yaw`;
//! - contact points, frames the controller's model adds on the sole frames (not URDF links; their
//!   placements come from the sole boxes, [`crate::ContactGeometry`]), each with the sole frame's
//!   axes and on the contact plane: `l_sole_contact`/`r_sole_contact` under the sole origin,
//!   `l_heel`/`r_heel` and `l_toe`/`r_toe` at the middle of the box's back and front lower edges.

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
/// Left contact frame: `l_sole` moved down to the contact plane, same axes.
pub const L_SOLE_CONTACT: &str = "l_sole_contact";
/// Right contact frame.
pub const R_SOLE_CONTACT: &str = "r_sole_contact";
/// Left heel point: middle of the sole box's back lower edge, `l_sole` axes.
pub const L_HEEL: &str = "l_heel";
/// Right heel point.
pub const R_HEEL: &str = "r_heel";
/// Left toe point: middle of the sole box's front lower edge, `l_sole` axes.
pub const L_TOE: &str = "l_toe";
/// Right toe point.
pub const R_TOE: &str = "r_toe";
/// The contact frames, `[left, right]`.
pub const SOLE_CONTACT_FRAMES: [&str; 2] = [L_SOLE_CONTACT, R_SOLE_CONTACT];
/// The heel points, `[left, right]`.
pub const HEEL_FRAMES: [&str; 2] = [L_HEEL, R_HEEL];
/// The toe points, `[left, right]`.
pub const TOE_FRAMES: [&str; 2] = [L_TOE, R_TOE];
