#![allow(non_snake_case)] // frame notation: sole_T_contact
#![allow(rustdoc::broken_intra_doc_links)] // units are written in brackets: [m]
//! The iCub robot description: the one place for
//! - the URDF lookup ([`locate_icub_urdf`]: explicit path, `$ICUB_URDF`, the project's `.venv`);
//! - the walking joint order ([`WALKING_JOINTS`]);
//! - frame names and conventions ([`frames`]);
//! - sole and contact geometry, derived from the URDF, with the contact plane defined once
//!   ([`ContactGeometry`]);
//! - the URDF tree analysis ([`UrdfTree`]).
//!
//! The controller's model (`icub_model`), the simulator's MJCF generator (`icub_dynamics`), the
//! controller and the FMU use it; the orchestration reads the same numbers from the
//! `robot-description` binary (JSON, [`Summary`]). Units: m, kg, rad. World frame z up.
//!
//! ```no_run
//! let d = robot_description::RobotDescription::load(None)?;
//! let c = d.contact();
//! assert_eq!(c.sole_to_contact(), 0.0105); // sole frames 10.5 mm above the ground
//! # Ok::<(), robot_description::DescriptionError>(())
//! ```

use std::path::{Path, PathBuf};

use serde::Serialize;

pub mod contact;
pub mod frames;
mod joints;
mod locate;
pub mod tree;

pub use contact::{ContactGeometry, Rectangle, Sole, GEOMETRY_RESOLUTION, LEFT, RIGHT};
pub use joints::WALKING_JOINTS;
pub use locate::{locate_icub_urdf, LocateError, URDF_ENV_VAR, URDF_IN_PREFIX};
pub use tree::{Child, TreeError, UrdfTree};

/// Why a robot description could not be built; each names the input at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DescriptionError {
    #[error(transparent)]
    Locate(#[from] LocateError),
    #[error("cannot parse URDF '{path}': {message}")]
    Urdf { path: PathBuf, message: String },
    #[error(transparent)]
    Tree(#[from] TreeError),
    #[error("sole frame '{0}' is not a link of the URDF")]
    UnknownSoleFrame(String),
    #[error("no link at or above sole frame '{0}' (through fixed joints) has a box collision")]
    NoSoleBox(String),
    #[error("the sole collision box of '{0}' is not parallel to the sole frame's axes")]
    SoleBoxTilted(String),
    #[error("the two sole boxes give different contact planes: z = {left} m (left), {right} m (right) in the sole frames")]
    ContactPlanesDiffer { left: f64, right: f64 },
}

/// A parsed URDF with its tree analysis and contact geometry.
#[derive(Debug, Clone)]
pub struct RobotDescription {
    path: PathBuf,
    robot: urdf_rs::Robot,
    tree: UrdfTree,
    contact: ContactGeometry,
}

impl RobotDescription {
    /// Finds the URDF ([`locate_icub_urdf`]) and loads it.
    pub fn load(explicit: Option<&Path>) -> Result<RobotDescription, DescriptionError> {
        let path = locate_icub_urdf(explicit)?;
        Self::from_file(&path)
    }

    /// Loads the URDF at `path`.
    pub fn from_file(path: &Path) -> Result<RobotDescription, DescriptionError> {
        let robot = urdf_rs::read_file(path).map_err(|e| DescriptionError::Urdf {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_robot(robot, path.to_path_buf())
    }

    /// From a parsed URDF; `path` only labels it.
    pub fn from_robot(
        robot: urdf_rs::Robot,
        path: PathBuf,
    ) -> Result<RobotDescription, DescriptionError> {
        let tree = UrdfTree::new(&robot)?;
        let contact = ContactGeometry::from_robot(&robot, &tree)?;
        Ok(RobotDescription {
            path,
            robot,
            tree,
            contact,
        })
    }

    /// Path of the URDF.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// The parsed URDF.
    pub fn robot(&self) -> &urdf_rs::Robot {
        &self.robot
    }
    /// Its tree analysis.
    pub fn tree(&self) -> &UrdfTree {
        &self.tree
    }
    /// Sole and contact geometry.
    pub fn contact(&self) -> &ContactGeometry {
        &self.contact
    }
    /// Total mass of every URDF link [kg].
    pub fn total_mass(&self) -> f64 {
        self.robot.links.iter().map(|l| l.inertial.mass.value).sum()
    }

    /// What the `robot-description` binary prints (as JSON).
    pub fn summary(&self) -> Summary {
        Summary {
            urdf: self.path.display().to_string(),
            robot: self.robot.name.clone(),
            total_mass: self.total_mass(),
            walking_joints: WALKING_JOINTS.to_vec(),
            frames: FrameNames {
                l_sole: frames::L_SOLE,
                r_sole: frames::R_SOLE,
                root_link: frames::ROOT_LINK,
                chest: frames::CHEST,
            },
            contact: self.contact.clone(),
        }
    }
}

/// Frame names, for [`Summary`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameNames {
    pub l_sole: &'static str,
    pub r_sole: &'static str,
    pub root_link: &'static str,
    pub chest: &'static str,
}

/// The description as data for other languages (the `robot-description` binary prints it as
/// JSON). Lengths [m], mass [kg].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Path of the URDF.
    pub urdf: String,
    /// `<robot name>`.
    pub robot: String,
    /// [kg].
    pub total_mass: f64,
    /// [`WALKING_JOINTS`].
    pub walking_joints: Vec<&'static str>,
    pub frames: FrameNames,
    pub contact: ContactGeometry,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icub_contact_geometry_is_derived_from_the_urdf() {
        // `make test` installs icub-models into the project's .venv before running tests.
        let d = RobotDescription::load(None).expect("make venv installs icub-models");
        let c = d.contact();
        // The values documented in dynamics/README.md ("Contact plane").
        assert_eq!(c.contact_z, -0.0105);
        assert_eq!(c.sole_to_contact(), 0.0105);
        let [l, r] = &c.soles;
        assert_eq!((l.link.as_str(), r.link.as_str()), ("l_foot", "r_foot"));
        assert_eq!(l.box_size, [0.16, 0.072, 0.001]);
        assert_eq!(l.box_centre, [0.0265, 0.005, -0.010]);
        assert_eq!(r.box_centre, [0.0265, -0.005, -0.010]);
        assert_eq!(l.support.x, [-0.0535, 0.1065]);
        assert_eq!(l.support.y, [-0.031, 0.041]);
        assert_eq!(r.support.y, [-0.041, 0.031]);
        assert_eq!(c.common_support.x, [-0.0535, 0.1065]);
        assert_eq!(c.common_support.y, [-0.031, 0.031]);
        assert!((d.total_mass() - 33.06).abs() < 0.01);
        for j in WALKING_JOINTS {
            assert!(d.tree().joint(j).is_some(), "{j}");
        }
    }

    #[test]
    fn missing_sole_geometry_is_named() {
        let text = std::fs::read_to_string(locate_icub_urdf(None).expect("make venv")).unwrap();
        let robot = |t: &str| urdf_rs::read_from_string(t).unwrap();
        let no_box = text.replacen(
            "<box size=\"0.16 0.072 0.001\"/>",
            "<sphere radius=\"0.01\"/>",
            1,
        );
        let e = RobotDescription::from_robot(robot(&no_box), "x".into()).unwrap_err();
        assert!(
            matches!(&e, DescriptionError::NoSoleBox(f) if f == "l_sole" || f == "r_sole"),
            "{e}"
        );
        let renamed = text.replace("\"l_sole\"", "\"left_sole\"");
        let e = RobotDescription::from_robot(robot(&renamed), "x".into()).unwrap_err();
        assert_eq!(e, DescriptionError::UnknownSoleFrame("l_sole".into()));
        let thick = text.replace(
            "<box size=\"0.16 0.072 0.001\"/>",
            "<box size=\"0.16 0.072 0.003\"/>",
        );
        let d = RobotDescription::from_robot(robot(&thick), "x".into()).unwrap();
        assert_eq!(
            d.contact().contact_z,
            -0.0115,
            "another URDF, another contact plane"
        );
        let e = RobotDescription::load(Some(Path::new("/nonexistent/model.urdf"))).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/model.urdf"), "{e}");
    }
}
