//! Sole and contact geometry, derived from the URDF's sole collision boxes.
//!
//! For each sole frame (`l_sole`, `r_sole`) the sole link is the first link at or above it
//! (through fixed joints) that has a `<box>` collision (`l_foot`, `r_foot` on iCubGazeboV2_5).
//! The box, expressed in the sole frame, must have its faces parallel to the sole frame's axes.
//! From it:
//! - the **contact plane**: the box's lower face, `z = contact_z` in the sole frame (−0.0105 m
//!   on iCubGazeboV2_5: a standing sole frame is 10.5 mm above the ground); both soles must
//!   agree, so it is one number;
//! - the **support rectangle** of each sole: the box's footprint in the sole frame's xy plane
//!   (left x ∈ [−0.0535, 0.1065] m, y ∈ [−0.031, 0.041] m; right y ∈ [−0.041, 0.031] m);
//! - the **common support rectangle**: the part common to both soles (y ∈ [−0.031, 0.031] m),
//!   one rectangle that serves either foot (the controller's CoP limits use each sole's own).
//!
//! Every length is rounded to [`GEOMETRY_RESOLUTION`] (1 nm): this removes the URDF's
//! floating-point noise (`0.003500000000000003`), far below any physical tolerance.

use nalgebra::{IsometryMatrix3, Vector3};
use serde::Serialize;

use crate::frames::SOLE_FRAMES;
use crate::tree::{pose_of, UrdfTree};
use crate::DescriptionError;

/// Resolution of the derived lengths [m]: each is rounded to a multiple of it.
pub const GEOMETRY_RESOLUTION: f64 = 1e-9;

/// Index of the left foot in `[left, right]` arrays.
pub const LEFT: usize = 0;
/// Index of the right foot in `[left, right]` arrays.
pub const RIGHT: usize = 1;

fn round(x: f64) -> f64 {
    // x·1e9 rounded to an integer, divided by the exact 1e9: the nearest double to the decimal.
    (x / GEOMETRY_RESOLUTION).round() / (1.0 / GEOMETRY_RESOLUTION).round()
}

/// An axis-aligned rectangle in a sole frame's xy plane [m].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rectangle {
    /// [min, max] along the sole frame's x (forward) [m].
    pub x: [f64; 2],
    /// [min, max] along the sole frame's y (left) [m].
    pub y: [f64; 2],
}

impl Rectangle {
    /// The part common to `self` and `other` (empty intervals keep min > max).
    pub fn intersection(&self, other: &Rectangle) -> Rectangle {
        Rectangle {
            x: [self.x[0].max(other.x[0]), self.x[1].min(other.x[1])],
            y: [self.y[0].max(other.y[0]), self.y[1].min(other.y[1])],
        }
    }
}

/// One sole: its frame, the link carrying its collision box, and the box in the sole frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sole {
    /// Sole frame (URDF link), x forward, z up (normal to the sole).
    pub frame: String,
    /// Link carrying the sole collision box.
    pub link: String,
    /// Full size of the box along the sole frame's x, y, z [m].
    pub box_size: [f64; 3],
    /// Centre of the box in the sole frame [m].
    pub box_centre: [f64; 3],
    /// z of the box's lower face (the contact plane) in the sole frame [m].
    pub contact_z: f64,
    /// Footprint of the box in the sole frame's xy plane [m].
    pub support: Rectangle,
}

/// Contact geometry of both soles ([`LEFT`], [`RIGHT`]) and the one contact plane.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactGeometry {
    /// `[left, right]`.
    pub soles: [Sole; 2],
    /// z of the contact plane in either sole frame [m] (negative: below the sole frame).
    pub contact_z: f64,
    /// Part of the support rectangles common to both soles, in the sole frame [m].
    pub common_support: Rectangle,
}

impl ContactGeometry {
    /// Derives the geometry of the [`SOLE_FRAMES`] from the URDF (see the module docs).
    pub fn from_robot(
        robot: &urdf_rs::Robot,
        tree: &UrdfTree,
    ) -> Result<ContactGeometry, DescriptionError> {
        let left = sole(robot, tree, SOLE_FRAMES[LEFT])?;
        let right = sole(robot, tree, SOLE_FRAMES[RIGHT])?;
        if left.contact_z != right.contact_z {
            return Err(DescriptionError::ContactPlanesDiffer {
                left: left.contact_z,
                right: right.contact_z,
            });
        }
        Ok(ContactGeometry {
            contact_z: left.contact_z,
            common_support: left.support.intersection(&right.support),
            soles: [left, right],
        })
    }

    /// Height of the sole frames above the contact plane [m] (0.0105 on iCubGazeboV2_5).
    pub fn sole_to_contact(&self) -> f64 {
        -self.contact_z
    }

    /// The contact frame in the sole frame: the sole frame moved to the contact plane
    /// (translation (0, 0, `contact_z`), same axes).
    pub fn sole_T_contact(&self) -> IsometryMatrix3<f64> {
        IsometryMatrix3::translation(0.0, 0.0, self.contact_z)
    }
}

impl Sole {
    /// The contact frame in the sole frame: the sole origin moved to the contact plane, same
    /// axes (translation (0, 0, `contact_z`)).
    pub fn sole_T_contact(&self) -> IsometryMatrix3<f64> {
        IsometryMatrix3::translation(0.0, 0.0, self.contact_z)
    }

    /// The heel point in the sole frame: middle of the box's back lower edge
    /// (x = `support.x[0]`, y = box centre, z = `contact_z`), same axes.
    pub fn sole_T_heel(&self) -> IsometryMatrix3<f64> {
        IsometryMatrix3::translation(self.support.x[0], self.box_centre[1], self.contact_z)
    }

    /// The toe point in the sole frame: middle of the box's front lower edge
    /// (x = `support.x[1]`, y = box centre, z = `contact_z`), same axes.
    pub fn sole_T_toe(&self) -> IsometryMatrix3<f64> {
        IsometryMatrix3::translation(self.support.x[1], self.box_centre[1], self.contact_z)
    }
}

fn sole(robot: &urdf_rs::Robot, tree: &UrdfTree, frame: &str) -> Result<Sole, DescriptionError> {
    let frame_link = tree
        .link(frame)
        .ok_or_else(|| DescriptionError::UnknownSoleFrame(frame.to_string()))?;
    // The first link at or above the sole frame, through fixed joints, with a box collision.
    let mut link = frame_link;
    let (link, size, link_T_box) = loop {
        let boxed = robot.links[link]
            .collision
            .iter()
            .find_map(|c| match &c.geometry {
                urdf_rs::Geometry::Box { size } => Some((size.0, pose_of(&c.origin))),
                _ => None,
            });
        if let Some((size, pose)) = boxed {
            break (link, size, pose);
        }
        match tree.parent_joint(link) {
            Some(j) if robot.joints[j].joint_type == urdf_rs::JointType::Fixed => {
                link = tree
                    .joint_parent(j)
                    .ok_or_else(|| DescriptionError::NoSoleBox(frame.to_string()))?;
            }
            _ => return Err(DescriptionError::NoSoleBox(frame.to_string())),
        }
    };
    let (link_T_frame, _) = tree.zero_pose(robot, link, frame_link)?;
    let frame_T_box = link_T_frame.inverse() * link_T_box;
    let r = frame_T_box.rotation.matrix().abs();
    // Faces parallel to the sole axes: |R| is a permutation matrix.
    let permutation = (0..3).all(|i| {
        let row = r.row(i);
        let big = row.iter().filter(|v| (**v - 1.0).abs() < 1e-9).count();
        let small = row.iter().filter(|v| v.abs() < 1e-9).count();
        big == 1 && small == 2
    });
    if !permutation {
        return Err(DescriptionError::SoleBoxTilted(frame.to_string()));
    }
    let extent = r * Vector3::from(size); // full size along the sole axes
    let c = frame_T_box.translation.vector;
    let lo = c - extent / 2.0;
    let hi = c + extent / 2.0;
    Ok(Sole {
        frame: frame.to_string(),
        link: robot.links[link].name.clone(),
        box_size: [round(extent.x), round(extent.y), round(extent.z)],
        box_centre: [round(c.x), round(c.y), round(c.z)],
        contact_z: round(lo.z),
        support: Rectangle {
            x: [round(lo.x), round(hi.x)],
            y: [round(lo.y), round(hi.y)],
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_gives_the_nearest_double_of_the_decimal() {
        assert_eq!(round(0.0265 - 0.08), -0.0535);
        assert_eq!(round(0.03 - 0.003500000000000003), 0.0265);
        assert_eq!(round(-0.0105 + 1e-17), -0.0105);
    }

    #[test]
    fn intersection_is_the_common_part() {
        let a = Rectangle {
            x: [-1.0, 2.0],
            y: [-0.5, 1.0],
        };
        let b = Rectangle {
            x: [0.0, 3.0],
            y: [-1.0, 0.5],
        };
        assert_eq!(
            a.intersection(&b),
            Rectangle {
                x: [0.0, 2.0],
                y: [-0.5, 0.5]
            }
        );
    }
}
