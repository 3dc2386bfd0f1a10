//! The URDF kinematic tree: which joint connects which links, the root, the children of each
//! link. Built once per URDF; the model (`icub_model`) and the MJCF generator (`icub_dynamics`)
//! walk it instead of analysing the URDF themselves.
//!
//! Links and joints are identified by their index in `robot.links` / `robot.joints`. Children
//! are listed in URDF order.

use std::collections::HashMap;

use nalgebra::{IsometryMatrix3, Rotation3, Translation3};

/// Why a URDF is not a tree.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TreeError {
    #[error("joint '{joint}' refers to link '{link}', which is not in the URDF")]
    UnknownLink { joint: String, link: String },
    #[error("link '{link}' is the child of more than one joint")]
    LinkWithTwoParents { link: String },
    #[error("the URDF must have exactly one root link, found {found:?}")]
    RootLink { found: Vec<String> },
    #[error("links {links:?} are not connected to the root link (kinematic loop?)")]
    Disconnected { links: Vec<String> },
    #[error("link '{0}' is not in the URDF")]
    NoSuchLink(String),
    #[error("link '{descendant}' is not below link '{ancestor}' in the URDF tree")]
    NotADescendant {
        ancestor: String,
        descendant: String,
    },
}

/// A joint below a link, and the joint's child link (indices into `robot.joints`, `robot.links`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Child {
    pub joint: usize,
    pub link: usize,
}

/// Index tables of a URDF tree (no copy of the URDF; pass the same `urdf_rs::Robot` to the
/// accessors that need link or joint data).
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfTree {
    link_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
    /// Per link: the joint whose child it is (None for the root).
    parent_joint: Vec<Option<usize>>,
    /// Per joint: (parent link, child link).
    joint_links: Vec<(usize, usize)>,
    /// Per link: joints whose parent it is, URDF order.
    children: Vec<Vec<Child>>,
    root: usize,
}

impl UrdfTree {
    /// Analyses `robot`: every joint names existing links, every link has at most one parent,
    /// exactly one root, every link reachable from the root.
    pub fn new(robot: &urdf_rs::Robot) -> Result<UrdfTree, TreeError> {
        let link_index: HashMap<String, usize> = robot
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.clone(), i))
            .collect();
        let joint_index: HashMap<String, usize> = robot
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.clone(), i))
            .collect();
        let n = robot.links.len();
        let mut parent_joint: Vec<Option<usize>> = vec![None; n];
        let mut children: Vec<Vec<Child>> = vec![Vec::new(); n];
        let mut joint_links = Vec::with_capacity(robot.joints.len());
        for (ji, j) in robot.joints.iter().enumerate() {
            let find = |link: &str| {
                link_index
                    .get(link)
                    .copied()
                    .ok_or_else(|| TreeError::UnknownLink {
                        joint: j.name.clone(),
                        link: link.to_string(),
                    })
            };
            let p = find(&j.parent.link)?;
            let c = find(&j.child.link)?;
            if parent_joint[c].is_some() {
                return Err(TreeError::LinkWithTwoParents {
                    link: j.child.link.clone(),
                });
            }
            parent_joint[c] = Some(ji);
            children[p].push(Child { joint: ji, link: c });
            joint_links.push((p, c));
        }
        let roots: Vec<usize> = (0..n).filter(|&l| parent_joint[l].is_none()).collect();
        if roots.len() != 1 {
            return Err(TreeError::RootLink {
                found: roots.iter().map(|&l| robot.links[l].name.clone()).collect(),
            });
        }
        let root = roots[0];
        // Reachability from the root (a link with a parent but no path to the root is on a loop).
        let mut seen = vec![false; n];
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            seen[l] = true;
            stack.extend(children[l].iter().map(|c| c.link));
        }
        if seen.iter().any(|s| !s) {
            return Err(TreeError::Disconnected {
                links: (0..n)
                    .filter(|&l| !seen[l])
                    .map(|l| robot.links[l].name.clone())
                    .collect(),
            });
        }
        Ok(UrdfTree {
            link_index,
            joint_index,
            parent_joint,
            joint_links,
            children,
            root,
        })
    }

    /// Number of links.
    pub fn n_links(&self) -> usize {
        self.parent_joint.len()
    }
    /// The root link (index into `robot.links`).
    pub fn root(&self) -> usize {
        self.root
    }
    /// Index of the link `name`.
    pub fn link(&self, name: &str) -> Option<usize> {
        self.link_index.get(name).copied()
    }
    /// Index of the joint `name`.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joint_index.get(name).copied()
    }
    /// The joint whose child is `link` (None for the root).
    pub fn parent_joint(&self, link: usize) -> Option<usize> {
        self.parent_joint.get(link).copied().flatten()
    }
    /// Joints whose parent is `link` and their child links, in URDF order (empty for a leaf or
    /// an out-of-range index).
    pub fn children(&self, link: usize) -> &[Child] {
        self.children.get(link).map_or(&[], Vec::as_slice)
    }
    /// Parent link of `joint`.
    pub fn joint_parent(&self, joint: usize) -> Option<usize> {
        self.joint_links.get(joint).map(|l| l.0)
    }
    /// Child link of `joint`.
    pub fn joint_child(&self, joint: usize) -> Option<usize> {
        self.joint_links.get(joint).map(|l| l.1)
    }

    /// `ancestor_T_descendant` with every joint on the path at position 0 (only the joint
    /// origins), and the joints on that path (from the ancestor down). Errors when `descendant`
    /// is not below `ancestor`.
    pub fn zero_pose(
        &self,
        robot: &urdf_rs::Robot,
        ancestor: usize,
        descendant: usize,
    ) -> Result<(IsometryMatrix3<f64>, Vec<usize>), TreeError> {
        let name = |l: usize| {
            robot
                .links
                .get(l)
                .map_or_else(|| format!("#{l}"), |l| l.name.clone())
        };
        if ancestor >= self.n_links() {
            return Err(TreeError::NoSuchLink(name(ancestor)));
        }
        if descendant >= self.n_links() {
            return Err(TreeError::NoSuchLink(name(descendant)));
        }
        let mut path = Vec::new();
        let mut l = descendant;
        while l != ancestor {
            let Some(j) = self.parent_joint(l) else {
                return Err(TreeError::NotADescendant {
                    ancestor: name(ancestor),
                    descendant: name(descendant),
                });
            };
            path.push(j);
            l = self.joint_links[j].0;
        }
        path.reverse();
        let pose = path.iter().fold(IsometryMatrix3::identity(), |acc, &j| {
            acc * pose_of(&robot.joints[j].origin)
        });
        Ok((pose, path))
    }
}

/// A URDF `<origin xyz rpy>` as an isometry: translation `xyz` [m], rotation
/// R = Rz(yaw) Ry(pitch) Rx(roll) (URDF convention; nalgebra's `from_euler_angles(roll, pitch, yaw)`).
pub fn pose_of(p: &urdf_rs::Pose) -> IsometryMatrix3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    IsometryMatrix3::from_parts(
        Translation3::new(x, y, z),
        Rotation3::from_euler_angles(r, pi, ya),
    )
}

/// True for joints that move (revolute, continuous, prismatic); fixed, floating and planar
/// joints are not single-DoF movable joints.
pub fn is_movable(kind: &urdf_rs::JointType) -> bool {
    matches!(
        kind,
        urdf_rs::JointType::Revolute
            | urdf_rs::JointType::Continuous
            | urdf_rs::JointType::Prismatic
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(text: &str) -> urdf_rs::Robot {
        urdf_rs::read_from_string(text).expect("test URDF parses")
    }

    const CHAIN: &str = r#"<robot name="t">
      <link name="a"/><link name="b"/><link name="c"/>
      <joint name="ab" type="revolute"><parent link="a"/><child link="b"/><origin xyz="1 0 0"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="bc" type="fixed"><parent link="b"/><child link="c"/><origin xyz="0 2 0" rpy="0 0 1.5707963267948966"/></joint>
    </robot>"#;

    #[test]
    fn chain_is_analysed() {
        let r = robot(CHAIN);
        let t = UrdfTree::new(&r).unwrap();
        assert_eq!(t.root(), 0);
        assert_eq!(t.children(0), &[Child { joint: 0, link: 1 }]);
        assert_eq!(t.parent_joint(2), Some(1));
        assert_eq!(t.joint_child(1), Some(2));
        let (p, path) = t.zero_pose(&r, 0, 2).unwrap();
        assert_eq!(path, vec![0, 1]);
        assert!((p.translation.vector - nalgebra::Vector3::new(1.0, 2.0, 0.0)).norm() < 1e-15);
        let e = t.zero_pose(&r, 2, 0).unwrap_err();
        assert!(e.to_string().contains("'a' is not below link 'c'"), "{e}");
    }

    #[test]
    fn malformed_trees_are_named() {
        let two_roots = CHAIN.replace(
            r#"<joint name="bc" type="fixed"><parent link="b"/><child link="c"/>"#,
            r#"<joint name="bc" type="fixed"><parent link="b"/><child link="b2"/>"#,
        );
        let e = UrdfTree::new(&robot(&two_roots)).unwrap_err();
        assert_eq!(
            e,
            TreeError::UnknownLink {
                joint: "bc".into(),
                link: "b2".into()
            }
        );
        let no_joint = r#"<robot name="t"><link name="a"/><link name="b"/></robot>"#;
        let e = UrdfTree::new(&robot(no_joint)).unwrap_err();
        assert!(matches!(e, TreeError::RootLink { found } if found == ["a", "b"]));
        let twice = CHAIN.replace(
            r#"<parent link="b"/><child link="c"/>"#,
            r#"<parent link="a"/><child link="b"/>"#,
        );
        let e = UrdfTree::new(&robot(&twice)).unwrap_err();
        assert_eq!(e, TreeError::LinkWithTwoParents { link: "b".into() });
        let looped = r#"<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
          <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
          <joint name="cb" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#;
        let e = UrdfTree::new(&robot(looped)).unwrap_err();
        assert!(
            matches!(&e, TreeError::Disconnected { links } if links == &["b", "c"]),
            "{e}"
        );
    }
}
