//! The immutable reduced floating-base model built from a URDF.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Unit, Vector3};

use robot_description::tree::pose_of;
use robot_description::{
    frames, locate_icub_urdf, Child, ContactGeometry, LocateError, RobotDescription, TreeError,
    UrdfTree,
};

use crate::WALKING_JOINTS;

/// Everything that can go wrong while building a model or running an algorithm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Locate(#[from] LocateError),
    #[error("cannot parse URDF '{path}': {message}")]
    Urdf { path: PathBuf, message: String },
    #[error("joint '{joint}' has type {kind}, which is not supported (only revolute, continuous, prismatic and fixed)")]
    UnsupportedJointType { joint: String, kind: String },
    /// Not a tree (unknown links, two parents, no single root, loops).
    #[error(transparent)]
    Tree(#[from] TreeError),
    #[error("joint '{joint}' has a zero or non-finite axis {axis:?}")]
    BadAxis { joint: String, axis: [f64; 3] },
    #[error("joint '{0}' (requested in the reduced model) is not in the URDF")]
    UnknownJoint(String),
    #[error("joint '{0}' is fixed and cannot be an actuated or locked joint of the reduced model")]
    NotMovable(String),
    #[error("joint '{0}' is listed twice")]
    DuplicateJoint(String),
    #[error("joint '{0}' is both an actuated joint and a locked joint")]
    LockedJointIsActive(String),
    #[error("locked position of joint '{joint}' is not finite: {value}")]
    NonFiniteLockedPosition { joint: String, value: f64 },
    #[error("{what} has {got} entries, expected {expected}")]
    WrongSize {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{what} has shape {got:?}, expected {expected:?}")]
    WrongShape {
        what: &'static str,
        expected: (usize, usize),
        got: (usize, usize),
    },
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    #[error("base quaternion q[3..7] has norm {norm}, expected 1 (within 1e-3)")]
    BadQuaternion { norm: f64 },
    #[error("frame id {id} is out of range: the model has {count} frames")]
    InvalidFrameId { id: usize, count: usize },
    #[error(
        "Data was created for a different model ({data_bodies} bodies, model has {model_bodies})"
    )]
    DataMismatch {
        data_bodies: usize,
        model_bodies: usize,
    },
    #[error("forward_kinematics must be called before {0}")]
    KinematicsNotComputed(&'static str),
    #[error("frame '{0}' is not in the model")]
    UnknownFrame(String),
    #[error("frame '{0}' is a URDF link, not a frame added on another frame")]
    NotAnAddedFrame(String),
    #[error("frame '{0}' already exists in the model")]
    DuplicateFrame(String),
    #[error("placement of frame '{frame}' is not a finite rigid transform")]
    BadPlacement { frame: String },
    #[error("Data was created for a model with {data_frames} frames, the model has {model_frames} (create Data after adding frames)")]
    FrameCountMismatch {
        data_frames: usize,
        model_frames: usize,
    },
}

/// Options of the reduced model.
///
/// | name               | unit      | default                            |
/// |--------------------|-----------|------------------------------------|
/// | `joints`           | –         | [`WALKING_JOINTS`] (23 joints)     |
/// | `locked_positions` | rad or m  | empty: every other joint at 0      |
/// | `gravity`          | m/s²      | (0, 0, −g) in the world frame, g = `parameter_table::physics::GRAVITY` |
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedModelOptions {
    /// Actuated joints, in the order of `q[7..]` and `ν[6..]`.
    pub joints: Vec<String>,
    /// Positions of locked joints (any movable joint not in `joints`); unlisted ones are locked at 0.
    pub locked_positions: Vec<(String, f64)>,
    /// Gravity acceleration, world frame [m/s²].
    pub gravity: Vector3<f64>,
}

impl Default for ReducedModelOptions {
    fn default() -> Self {
        Self::walking()
    }
}

impl ReducedModelOptions {
    /// The 23 [`WALKING_JOINTS`], every other joint locked at 0, standard gravity.
    pub fn walking() -> Self {
        ReducedModelOptions {
            joints: WALKING_JOINTS.iter().map(|s| s.to_string()).collect(),
            locked_positions: Vec::new(),
            gravity: Vector3::new(0.0, 0.0, -parameter_table::physics::GRAVITY),
        }
    }
}

/// Identifier of an operational frame (a URDF link) of one [`Model`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameId(pub(crate) usize);

impl FrameId {
    /// The root link's frame (always frame 0).
    pub fn default_root() -> FrameId {
        FrameId(0)
    }
    /// Index into [`Model::frames`].
    pub fn index(self) -> usize {
        self.0
    }
}

/// Kind of an actuated 1-DoF joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about `axis` (URDF revolute and continuous) [rad].
    Revolute,
    /// Translation along `axis` [m].
    Prismatic,
}

/// An operational frame rigidly attached to a body of the reduced model: a URDF link, or a
/// frame added on another frame with [`Model::add_frame`] (pinocchio's `addFrame`).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub name: String,
    /// Body index (0 = floating base).
    pub body: usize,
    /// Placement of the frame in its body's frame.
    pub body_T_frame: IsometryMatrix3<f64>,
    /// The frame it was added on (`None` for a URDF link).
    pub parent_frame: Option<FrameId>,
    /// Placement of the frame in its parent frame (in its body's frame for a URDF link).
    pub parent_T_frame: IsometryMatrix3<f64>,
}

/// The contact frames of one foot, added by [`Model::add_contact_frames`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FootFrames {
    /// The sole frame (URDF link, x forward, z up).
    pub sole: FrameId,
    /// The sole frame moved to the contact plane.
    pub contact: FrameId,
    /// Middle of the sole box's back lower edge.
    pub heel: FrameId,
    /// Middle of the sole box's front lower edge.
    pub toe: FrameId,
}

/// Limits of an actuated joint as given in the URDF (±∞ for continuous joints).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// [rad] or [m].
    pub lower: f64,
    pub upper: f64,
    /// [rad/s] or [m/s].
    pub velocity: f64,
    /// [N m] or [N].
    pub effort: f64,
}

/// Immutable floating-base kinematic tree: body 0 is the floating base (the URDF root link with
/// everything rigidly attached to it); bodies 1.. each carry one actuated joint. Bodies are in
/// topological order (parent index < child index).
///
/// Conventions (used by every algorithm of this crate):
/// - `q` (size `nq = 7 + n`): `[p_W_base (3) [m], W_R_base as quaternion (x, y, z, w), joints (n)]`,
///   joints in the order of [`Model::joint_names`] (the options' `joints`). The quaternion layout
///   is pinocchio's; the LCM messages use (w, x, y, z): see [`crate::state`].
/// - `ν` (size `nv = 6 + n`): `[v_base (3) [m/s], ω_base (3) [rad/s], joint rates (n)]`, where `v_base`
///   is the velocity of the base origin and `ω_base` the base angular velocity, both expressed in
///   the BASE frame (pinocchio's free-flyer "local" convention).
/// - Spatial 6-vectors and Jacobian rows are `[linear; angular]`.
#[derive(Debug, Clone)]
pub struct Model {
    pub(crate) nq: usize,
    pub(crate) nv: usize,
    pub(crate) parent: Vec<usize>,
    pub(crate) parent_T_joint: Vec<IsometryMatrix3<f64>>,
    pub(crate) axis: Vec<Vector3<f64>>,
    pub(crate) kind: Vec<JointKind>,
    pub(crate) q_index: Vec<usize>,
    pub(crate) v_index: Vec<usize>,
    pub(crate) mass: Vec<f64>,
    pub(crate) com: Vec<Vector3<f64>>,
    pub(crate) inertia_c: Vec<Matrix3<f64>>,
    pub(crate) frames: Vec<Frame>,
    frame_by_name: HashMap<String, usize>,
    joint_names: Vec<String>,
    joint_body: Vec<usize>,
    joint_limits: Vec<JointLimits>,
    locked: Vec<(String, f64)>,
    pub(crate) total_mass: f64,
    pub(crate) gravity: Vector3<f64>,
}

/// Motion of a 1-DoF joint about/along the unit `axis` at position `q`.
pub(crate) fn joint_motion(kind: JointKind, axis: &Vector3<f64>, q: f64) -> IsometryMatrix3<f64> {
    match kind {
        JointKind::Revolute => IsometryMatrix3::from_parts(
            Translation3::identity(),
            Rotation3::from_axis_angle(&Unit::new_unchecked(*axis), q),
        ),
        JointKind::Prismatic => {
            IsometryMatrix3::from_parts(Translation3::from(axis * q), Rotation3::identity())
        }
    }
}

/// Finite gravity; only joint types the model supports (revolute, continuous, prismatic, fixed).
fn check_inputs(robot: &urdf_rs::Robot, options: &ReducedModelOptions) -> Result<(), ModelError> {
    for (i, g) in options.gravity.iter().enumerate() {
        if !g.is_finite() {
            return Err(ModelError::NonFinite {
                what: "gravity",
                index: i,
                value: *g,
            });
        }
    }
    for j in &robot.joints {
        use urdf_rs::JointType as T;
        match j.joint_type {
            T::Revolute | T::Continuous | T::Prismatic | T::Fixed => {}
            ref other => {
                return Err(ModelError::UnsupportedJointType {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        }
    }
    Ok(())
}

#[derive(Default, Clone, Copy)]
struct Accum {
    m: f64,
    h: Vector3<f64>,
    i_o: Matrix3<f64>,
}

impl Accum {
    /// Folds link `l`'s inertia into this body (body coordinates, about the body origin);
    /// `body_T_link` places the link in the body.
    fn add_link(&mut self, l: &urdf_rs::Link, body_T_link: &IsometryMatrix3<f64>) {
        let m = l.inertial.mass.value;
        if m == 0.0 {
            return;
        }
        let body_T_inertial = body_T_link * pose_of(&l.inertial.origin);
        let it = &l.inertial.inertia;
        let i_local = Matrix3::new(
            it.ixx, it.ixy, it.ixz, it.ixy, it.iyy, it.iyz, it.ixz, it.iyz, it.izz,
        );
        let r = body_T_inertial.rotation.matrix();
        let c = body_T_inertial.translation.vector;
        self.m += m;
        self.h += c * m;
        self.i_o += r * i_local * r.transpose() + crate::spatial::shift(m, &c);
    }
}

/// The URDF limits of an actuated joint (a continuous joint has no position limits).
fn limits_of(j: &urdf_rs::Joint) -> JointLimits {
    let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (j.limit.lower, j.limit.upper)
    };
    JointLimits {
        lower,
        upper,
        velocity: j.limit.velocity,
        effort: j.limit.effort,
    }
}

impl Model {
    /// Loads the URDF at `path` and builds the reduced model described by `options`.
    pub fn from_urdf_file(path: &Path, options: &ReducedModelOptions) -> Result<Model, ModelError> {
        let robot = urdf_rs::read_file(path).map_err(|e| ModelError::Urdf {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_robot(&robot, options)
    }

    /// Builds the reduced model from URDF text.
    pub fn from_urdf_str(urdf: &str, options: &ReducedModelOptions) -> Result<Model, ModelError> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| ModelError::Urdf {
            path: PathBuf::from("<string>"),
            message: e.to_string(),
        })?;
        Self::from_robot(&robot, options)
    }

    /// The iCubGazeboV2_5 walking model ([`ReducedModelOptions::walking`]); the URDF is found
    /// with [`locate_icub_urdf`] (explicit path, `$ICUB_URDF`, the project's `.venv`).
    pub fn icub_walking(urdf_path: Option<&Path>) -> Result<Model, ModelError> {
        let path = locate_icub_urdf(urdf_path)?;
        Self::from_urdf_file(&path, &ReducedModelOptions::walking())
    }

    /// Builds the reduced model from a parsed URDF.
    pub fn from_robot(
        robot: &urdf_rs::Robot,
        options: &ReducedModelOptions,
    ) -> Result<Model, ModelError> {
        check_inputs(robot, options)?;
        let tree = UrdfTree::new(robot)?;
        Self::from_tree(robot, &tree, options)
    }

    /// Builds the reduced model from a robot description (its parsed URDF and tree analysis).
    pub fn from_description(
        description: &RobotDescription,
        options: &ReducedModelOptions,
    ) -> Result<Model, ModelError> {
        check_inputs(description.robot(), options)?;
        Self::from_tree(description.robot(), description.tree(), options)
    }

    /// Builds the reduced model from a parsed URDF and its tree analysis.
    fn from_tree(
        robot: &urdf_rs::Robot,
        tree: &UrdfTree,
        options: &ReducedModelOptions,
    ) -> Result<Model, ModelError> {
        let (active_pos, locked_at) = select_joints(robot, tree, options)?;
        let n = options.joints.len();
        let mut parent = vec![usize::MAX];
        let mut parent_T_joint = vec![IsometryMatrix3::identity()];
        let mut axis = vec![Vector3::zeros()];
        let mut kind = vec![JointKind::Revolute];
        let mut q_index = vec![usize::MAX];
        let mut v_index = vec![usize::MAX];
        let mut accum = vec![Accum::default()];
        let mut frames: Vec<Frame> = Vec::with_capacity(robot.links.len());
        let mut joint_body = vec![usize::MAX; n];
        let mut joint_limits = vec![
            JointLimits {
                lower: 0.0,
                upper: 0.0,
                velocity: 0.0,
                effort: 0.0
            };
            n
        ];
        let mut locked = Vec::new();

        // Depth-first traversal: (link, body, body_T_link).
        let mut stack = vec![(tree.root(), 0usize, IsometryMatrix3::<f64>::identity())];
        while let Some((link, body, body_T_link)) = stack.pop() {
            let l = &robot.links[link];
            frames.push(Frame {
                name: l.name.clone(),
                body,
                body_T_frame: body_T_link,
                parent_frame: None,
                parent_T_frame: body_T_link,
            });
            accum[body].add_link(l, &body_T_link);
            for &Child {
                joint: ji,
                link: child,
            } in tree.children(link).iter().rev()
            {
                let j = &robot.joints[ji];
                let body_T_joint = body_T_link * pose_of(&j.origin);
                if let Some(&k) = active_pos.get(&ji) {
                    let b = parent.len();
                    parent.push(body);
                    parent_T_joint.push(body_T_joint);
                    axis.push(axis_of(j)?);
                    kind.push(kind_of(j));
                    q_index.push(7 + k);
                    v_index.push(6 + k);
                    accum.push(Accum::default());
                    joint_body[k] = b;
                    joint_limits[k] = limits_of(j);
                    stack.push((child, b, IsometryMatrix3::identity()));
                } else if movable(j) {
                    let qv = locked_at.get(&ji).copied().unwrap_or(0.0);
                    locked.push((j.name.clone(), qv));
                    let motion = joint_motion(kind_of(j), &axis_of(j)?, qv);
                    stack.push((child, body, body_T_joint * motion));
                } else {
                    stack.push((child, body, body_T_joint));
                }
            }
        }
        let (mass, com, inertia_c) = body_inertias(&accum);
        let total_mass = mass.iter().sum();
        let frame_by_name = frames
            .iter()
            .enumerate()
            .map(|(i, f)| (f.name.clone(), i))
            .collect();
        Ok(Model {
            nq: 7 + n,
            nv: 6 + n,
            parent,
            parent_T_joint,
            axis,
            kind,
            q_index,
            v_index,
            mass,
            com,
            inertia_c,
            frames,
            frame_by_name,
            joint_names: options.joints.clone(),
            joint_body,
            joint_limits,
            locked,
            total_mass,
            gravity: options.gravity,
        })
    }

    /// Size of `q`: 7 + number of actuated joints.
    pub fn nq(&self) -> usize {
        self.nq
    }
    /// Size of `ν`: 6 + number of actuated joints.
    pub fn nv(&self) -> usize {
        self.nv
    }
    /// Number of actuated joints.
    pub fn n_joints(&self) -> usize {
        self.nv - 6
    }
    /// Number of rigid bodies (floating base + one per actuated joint).
    pub fn n_bodies(&self) -> usize {
        self.parent.len()
    }
    /// Actuated joints in the order of `q[7..]` / `ν[6..]`.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }
    /// Index `k` of an actuated joint (`q[7 + k]`, `ν[6 + k]`).
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|n| n == name)
    }
    /// URDF limits of actuated joint `k`.
    pub fn joint_limits(&self) -> &[JointLimits] {
        &self.joint_limits
    }
    /// Locked joints and the position [rad or m] each is locked at.
    pub fn locked_joints(&self) -> &[(String, f64)] {
        &self.locked
    }
    /// Body index carrying actuated joint `k`.
    pub fn joint_body(&self, k: usize) -> Option<usize> {
        self.joint_body.get(k).copied()
    }
    /// Total mass [kg].
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }
    /// Gravity acceleration, world frame [m/s²].
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }
    /// Mass [kg] of body `b` (links merged into it included).
    pub fn body_mass(&self, b: usize) -> Option<f64> {
        self.mass.get(b).copied()
    }
    /// Every URDF link as an operational frame.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }
    /// The frame of the URDF link `name` (e.g. "l_sole", "r_sole", "root_link", "chest").
    pub fn frame_id(&self, name: &str) -> Option<FrameId> {
        self.frame_by_name.get(name).map(|&i| FrameId(i))
    }
    /// Adds frame `name` rigidly attached to frame `parent` at the placement `parent_T_frame`
    /// (pinocchio's `addFrame`): it moves with `parent`'s body, and every frame algorithm
    /// ([`crate::frame_pose`], [`crate::frame_jacobian`], [`crate::frame_jdot_v`], …) serves it.
    /// Create [`crate::Data`] after adding frames.
    pub fn add_frame(
        &mut self,
        name: &str,
        parent: FrameId,
        parent_T_frame: IsometryMatrix3<f64>,
    ) -> Result<FrameId, ModelError> {
        let count = self.frames.len();
        let p = self
            .frames
            .get(parent.0)
            .ok_or(ModelError::InvalidFrameId {
                id: parent.0,
                count,
            })?;
        if self.frame_by_name.contains_key(name) {
            return Err(ModelError::DuplicateFrame(name.to_string()));
        }
        let r = parent_T_frame.rotation.matrix();
        let rigid = parent_T_frame
            .translation
            .vector
            .iter()
            .all(|x| x.is_finite())
            && r.iter().all(|x| x.is_finite())
            && (r.transpose() * r - Matrix3::identity()).norm() < 1e-9
            && r.determinant() > 0.0;
        if !rigid {
            return Err(ModelError::BadPlacement {
                frame: name.to_string(),
            });
        }
        let frame = Frame {
            name: name.to_string(),
            body: p.body,
            body_T_frame: p.body_T_frame * parent_T_frame,
            parent_frame: Some(parent),
            parent_T_frame,
        };
        self.frames.push(frame);
        self.frame_by_name.insert(name.to_string(), count);
        Ok(FrameId(count))
    }

    /// Adds the contact frames of both feet ([`frames::SOLE_CONTACT_FRAMES`],
    /// [`frames::HEEL_FRAMES`], [`frames::TOE_FRAMES`]) on the sole frames, at the placements
    /// the sole boxes give ([`robot_description::Sole::sole_T_contact`], `sole_T_heel`,
    /// `sole_T_toe`); returns them `[left, right]`.
    pub fn add_contact_frames(
        &mut self,
        contact: &ContactGeometry,
    ) -> Result<[FootFrames; 2], ModelError> {
        let mut feet = [FootFrames {
            sole: FrameId(0),
            contact: FrameId(0),
            heel: FrameId(0),
            toe: FrameId(0),
        }; 2];
        for (k, foot) in feet.iter_mut().enumerate() {
            let s = &contact.soles[k];
            let sole = self
                .frame_id(&s.frame)
                .ok_or_else(|| ModelError::UnknownFrame(s.frame.clone()))?;
            *foot = FootFrames {
                sole,
                contact: self.add_frame(
                    frames::SOLE_CONTACT_FRAMES[k],
                    sole,
                    s.sole_T_contact(),
                )?,
                heel: self.add_frame(frames::HEEL_FRAMES[k], sole, s.sole_T_heel())?,
                toe: self.add_frame(frames::TOE_FRAMES[k], sole, s.sole_T_toe())?,
            };
        }
        Ok(feet)
    }

    /// Neutral configuration: base at the world origin, identity orientation, joints at 0.
    pub fn neutral_configuration(&self) -> nalgebra::DVector<f64> {
        let mut q = nalgebra::DVector::zeros(self.nq);
        q[6] = 1.0;
        q
    }
}

fn movable(j: &urdf_rs::Joint) -> bool {
    j.joint_type != urdf_rs::JointType::Fixed
}

fn kind_of(j: &urdf_rs::Joint) -> JointKind {
    match j.joint_type {
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        _ => JointKind::Revolute,
    }
}

/// The joint's unit axis (joint frame); a zero or non-finite axis is an error.
fn axis_of(j: &urdf_rs::Joint) -> Result<Vector3<f64>, ModelError> {
    let a = Vector3::from(j.axis.xyz.0);
    let norm = a.norm();
    if norm.is_finite() && norm > 1e-12 {
        Ok(a / norm)
    } else {
        Err(ModelError::BadAxis {
            joint: j.name.clone(),
            axis: j.axis.xyz.0,
        })
    }
}

/// URDF joint index → position in `options.joints` of the actuated joints, and URDF joint index
/// → position [rad or m] of the locked ones; unknown, fixed, duplicate or non-finite entries are
/// errors.
#[allow(clippy::type_complexity)]
fn select_joints(
    robot: &urdf_rs::Robot,
    tree: &UrdfTree,
    options: &ReducedModelOptions,
) -> Result<(HashMap<usize, usize>, HashMap<usize, f64>), ModelError> {
    // Actuated joints.
    let mut active_pos: HashMap<usize, usize> = HashMap::new();
    for (k, name) in options.joints.iter().enumerate() {
        let ji = tree
            .joint(name)
            .ok_or_else(|| ModelError::UnknownJoint(name.clone()))?;
        if !movable(&robot.joints[ji]) {
            return Err(ModelError::NotMovable(name.clone()));
        }
        if active_pos.insert(ji, k).is_some() {
            return Err(ModelError::DuplicateJoint(name.clone()));
        }
    }
    // Locked positions.
    let mut locked_at: HashMap<usize, f64> = HashMap::new();
    for (name, value) in &options.locked_positions {
        let ji = tree
            .joint(name)
            .ok_or_else(|| ModelError::UnknownJoint(name.clone()))?;
        if !movable(&robot.joints[ji]) {
            return Err(ModelError::NotMovable(name.clone()));
        }
        if active_pos.contains_key(&ji) {
            return Err(ModelError::LockedJointIsActive(name.clone()));
        }
        if !value.is_finite() {
            return Err(ModelError::NonFiniteLockedPosition {
                joint: name.clone(),
                value: *value,
            });
        }
        if locked_at.insert(ji, *value).is_some() {
            return Err(ModelError::DuplicateJoint(name.clone()));
        }
    }
    Ok((active_pos, locked_at))
}

/// Per body: mass [kg], CoM (body frame) [m] and rotational inertia about the CoM (body frame)
/// [kg m²], from the accumulated link inertias.
fn body_inertias(accum: &[Accum]) -> (Vec<f64>, Vec<Vector3<f64>>, Vec<Matrix3<f64>>) {
    let nb = accum.len();
    let mut mass = Vec::with_capacity(nb);
    let mut com = Vec::with_capacity(nb);
    let mut inertia_c = Vec::with_capacity(nb);
    for a in accum {
        let c = if a.m > 0.0 {
            a.h / a.m
        } else {
            Vector3::zeros()
        };
        mass.push(a.m);
        com.push(c);
        inertia_c.push(a.i_o - crate::spatial::shift(a.m, &c));
    }
    (mass, com, inertia_c)
}
