//! Recursive rigid-body algorithms (Featherstone) on the reduced floating-base model.
//!
//! Usage: call [`forward_kinematics`] (it validates `q` and `ν`), then any of the functions
//! reading the kinematic state: frame quantities, CoM, [`crba`], [`nonlinear_effects`],
//! [`gravity`], [`centroidal_momentum_matrix`]; or [`compute_all_terms`] for all of them.
//! Nothing allocates after [`Data::new`].
//!
//! Conventions (see [`Model`]): `q = [p_W_base, quat (x,y,z,w), joints]`, `ν = [v_base, ω_base, q̇]`
//! with the base velocities in the BASE frame; 6-vectors and Jacobian rows are `[linear; angular]`.
//! Internally all spatial quantities are world coordinates referred to the world origin.

use nalgebra::{
    DMatrix, DVector, IsometryMatrix3, Matrix3, Quaternion, Rotation3, Translation3,
    UnitQuaternion, Vector3, Vector6,
};

use crate::model::{FrameId, JointKind, Model, ModelError};
use crate::spatial::{Force, Inertia, Motion};

/// Frame in which a frame Jacobian, velocity or acceleration is expressed (pinocchio's
/// `ReferenceFrame`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// Spatial quantity of the frame's body in world coordinates, referred to the world origin.
    World,
    /// Expressed in the frame itself (at its origin, along its axes).
    Local,
    /// At the frame's origin, along the world axes: linear part is the velocity of the frame
    /// origin `ṗ_W_frame`, angular part is `ω` in the world frame.
    LocalWorldAligned,
}

/// Preallocated workspace for one [`Model`]. Create once, reuse every tick.
#[derive(Debug, Clone)]
pub struct Data {
    W_T_body: Vec<IsometryMatrix3<f64>>,
    s: Vec<Motion>,
    s_base: [Motion; 6],
    v: Vec<Motion>,
    a_bias: Vec<Motion>,
    inertia_w: Vec<Inertia>,
    composite: Vec<Inertia>,
    f: Vec<Force>,
    f_s: Vec<Force>,
    f_base: [Force; 6],
    com_w: Vec<Vector3<f64>>,
    sub_m: Vec<f64>,
    sub_h: Vec<Vector3<f64>>,
    kinematics_valid: bool,
    composite_valid: bool,
    mass_valid: bool,
    mass_matrix: DMatrix<f64>,
    nle: DVector<f64>,
    gravity: DVector<f64>,
    com_jacobian: DMatrix<f64>,
    ag: DMatrix<f64>,
    frame_poses: Vec<IsometryMatrix3<f64>>,
}

impl Data {
    /// Workspace sized for `model`.
    pub fn new(model: &Model) -> Data {
        let nb = model.n_bodies();
        let nv = model.nv;
        Data {
            W_T_body: vec![IsometryMatrix3::identity(); nb],
            s: vec![Motion::ZERO; nb],
            s_base: [Motion::ZERO; 6],
            v: vec![Motion::ZERO; nb],
            a_bias: vec![Motion::ZERO; nb],
            inertia_w: vec![Inertia::default(); nb],
            composite: vec![Inertia::default(); nb],
            f: vec![Force::ZERO; nb],
            f_s: vec![Force::ZERO; nb],
            f_base: [Force::ZERO; 6],
            com_w: vec![Vector3::zeros(); nb],
            sub_m: vec![0.0; nb],
            sub_h: vec![Vector3::zeros(); nb],
            kinematics_valid: false,
            composite_valid: false,
            mass_valid: false,
            mass_matrix: DMatrix::zeros(nv, nv),
            nle: DVector::zeros(nv),
            gravity: DVector::zeros(nv),
            com_jacobian: DMatrix::zeros(3, nv),
            ag: DMatrix::zeros(6, nv),
            frame_poses: vec![IsometryMatrix3::identity(); model.frames.len()],
        }
    }

    /// `W_T_body` of body `b` (0 = floating base) after [`forward_kinematics`].
    pub fn body_pose(&self, b: usize) -> Option<&IsometryMatrix3<f64>> {
        self.W_T_body.get(b)
    }

    /// Pose `W_T_frame` stored by the last [`update_frame_placements`]; `None` for an id of
    /// another model.
    pub fn frame_pose(&self, id: FrameId) -> Option<&IsometryMatrix3<f64>> {
        self.frame_poses.get(id.0)
    }

    /// Mass matrix of the last [`crba`] (nv × nv).
    pub fn mass_matrix(&self) -> &DMatrix<f64> {
        &self.mass_matrix
    }
    /// Bias forces of the last [`nonlinear_effects`] (nv).
    pub fn nonlinear_effects(&self) -> &DVector<f64> {
        &self.nle
    }
    /// Generalised gravity of the last [`gravity`] (nv).
    pub fn gravity(&self) -> &DVector<f64> {
        &self.gravity
    }
    /// CoM Jacobian of the last [`com_jacobian`] (3 × nv).
    pub fn com_jacobian(&self) -> &DMatrix<f64> {
        &self.com_jacobian
    }
    /// Centroidal momentum matrix of the last [`centroidal_momentum_matrix`] (6 × nv).
    pub fn centroidal_momentum_matrix(&self) -> &DMatrix<f64> {
        &self.ag
    }
}

fn check_data(model: &Model, data: &Data) -> Result<(), ModelError> {
    if data.W_T_body.len() != model.n_bodies() || data.mass_matrix.nrows() != model.nv {
        return Err(ModelError::DataMismatch {
            data_bodies: data.W_T_body.len(),
            model_bodies: model.n_bodies(),
        });
    }
    if data.frame_poses.len() != model.frames.len() {
        return Err(ModelError::FrameCountMismatch {
            data_frames: data.frame_poses.len(),
            model_frames: model.frames.len(),
        });
    }
    Ok(())
}

fn check_vector(what: &'static str, x: &DVector<f64>, expected: usize) -> Result<(), ModelError> {
    crate::state::check_slice(what, x.as_slice(), expected)
}

fn check_ready(model: &Model, data: &Data, what: &'static str) -> Result<(), ModelError> {
    check_data(model, data)?;
    if !data.kinematics_valid {
        return Err(ModelError::KinematicsNotComputed(what));
    }
    Ok(())
}

/// Rodrigues: rotation by `angle` about unit `a`.
#[rustfmt::skip]
#[inline(always)]
fn axis_rotation(a: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    Matrix3::new(
        c + t * a.x * a.x, t * a.x * a.y - s * a.z, t * a.x * a.z + s * a.y,
        t * a.y * a.x + s * a.z, c + t * a.y * a.y, t * a.y * a.z - s * a.x,
        t * a.z * a.x - s * a.y, t * a.z * a.y + s * a.x, c + t * a.z * a.z,
    )
}

/// Forward kinematics: poses, world-frame motion subspaces, spatial velocities and the
/// velocity-product ("drift") accelerations of every body, for `q` (size nq) and `ν` (size nv).
///
/// Errors (never panics): wrong sizes, NaN/∞ entries, base quaternion norm off 1 by more than
/// 1e-3 (it is normalised otherwise), `data` from another model. After an error `data` holds
/// no kinematic state: every function reading it returns `KinematicsNotComputed`.
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn forward_kinematics(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<(), ModelError> {
    fk(model, data, q, Some(v))
}

/// [`forward_kinematics`] with `ν = 0` (velocities and drift accelerations set to zero).
pub fn forward_kinematics_position(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
) -> Result<(), ModelError> {
    fk(model, data, q, None)
}

fn fk(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: Option<&DVector<f64>>,
) -> Result<(), ModelError> {
    check_data(model, data)?;
    data.kinematics_valid = false;
    data.composite_valid = false;
    data.mass_valid = false;
    check_vector("q", q, model.nq)?;
    if let Some(v) = v {
        check_vector("v", v, model.nv)?;
    }
    let quat = Quaternion::new(q[6], q[3], q[4], q[5]);
    let norm = quat.norm();
    if (norm - 1.0).abs() > 1e-3 {
        return Err(ModelError::BadQuaternion { norm });
    }
    let r0 = UnitQuaternion::new_unchecked(quat / norm).to_rotation_matrix();
    let p0 = Vector3::new(q[0], q[1], q[2]);
    data.W_T_body[0] = IsometryMatrix3::from_parts(Translation3::from(p0), r0);
    let rm = r0.matrix();
    for k in 0..3 {
        let col: Vector3<f64> = rm.column(k).into_owned();
        data.s_base[k] = Motion {
            ang: Vector3::zeros(),
            lin: col,
        };
        data.s_base[3 + k] = Motion {
            ang: col,
            lin: p0.cross(&col),
        };
    }
    let mut v0 = Motion::ZERO;
    if let Some(v) = v {
        for k in 0..6 {
            v0 = v0.add(&data.s_base[k].scale(v[k]));
        }
    }
    data.v[0] = v0;
    data.a_bias[0] = Motion::ZERO;
    for b in 1..model.n_bodies() {
        let lambda = model.parent[b];
        let qb = q[model.q_index[b]];
        let W_T_joint = data.W_T_body[lambda] * model.parent_T_joint[b];
        let axis = &model.axis[b];
        let r_joint = W_T_joint.rotation.matrix();
        let (pose, s) = match model.kind[b] {
            JointKind::Revolute => {
                let r = r_joint * axis_rotation(axis, qb);
                let p = W_T_joint.translation.vector;
                let w = r_joint * axis;
                (
                    IsometryMatrix3::from_parts(
                        Translation3::from(p),
                        Rotation3::from_matrix_unchecked(r),
                    ),
                    Motion {
                        ang: w,
                        lin: p.cross(&w),
                    },
                )
            }
            JointKind::Prismatic => {
                let d = r_joint * axis;
                let p = W_T_joint.translation.vector + d * qb;
                (
                    IsometryMatrix3::from_parts(Translation3::from(p), W_T_joint.rotation),
                    Motion {
                        ang: Vector3::zeros(),
                        lin: d,
                    },
                )
            }
        };
        data.W_T_body[b] = pose;
        data.s[b] = s;
        match v {
            Some(v) => {
                let sq = s.scale(v[model.v_index[b]]);
                let vb = data.v[lambda].add(&sq);
                data.a_bias[b] = data.a_bias[lambda].add(&vb.cross_motion(&sq));
                data.v[b] = vb;
            }
            None => {
                data.v[b] = Motion::ZERO;
                data.a_bias[b] = Motion::ZERO;
            }
        }
    }
    data.kinematics_valid = true;
    Ok(())
}

/// Body CoMs `p_W_com_i` and subtree masses and first moments (what CoM quantities and
/// gravity need), once per forward_kinematics.
fn ensure_mass_composites(model: &Model, data: &mut Data) {
    if data.mass_valid {
        return;
    }
    let nb = model.n_bodies();
    for b in 0..nb {
        let t = &data.W_T_body[b];
        let c = t.rotation * model.com[b] + t.translation.vector;
        data.com_w[b] = c;
        data.sub_m[b] = model.mass[b];
        data.sub_h[b] = c * model.mass[b];
    }
    for b in (1..nb).rev() {
        let p = model.parent[b];
        let (m, h) = (data.sub_m[b], data.sub_h[b]);
        data.sub_m[p] += m;
        data.sub_h[p] += h;
    }
    data.mass_valid = true;
}

/// Linear momentum `m v_O + ω × h` of a subtree (mass `m`, first moment `h`) moving with `s`.
#[inline(always)]
fn subtree_linear_momentum(m: f64, h: &Vector3<f64>, s: &Motion) -> Vector3<f64> {
    s.lin * m + s.ang.cross(h)
}

/// World inertias and subtree (composite) inertias, once per forward_kinematics.
fn ensure_composites(model: &Model, data: &mut Data) {
    if data.composite_valid {
        return;
    }
    let nb = model.n_bodies();
    for b in 0..nb {
        let t = &data.W_T_body[b];
        let r = t.rotation.matrix();
        let c = r * model.com[b] + t.translation.vector;
        let i_c = r * model.inertia_c[b] * r.transpose();
        let inertia = Inertia::from_com(model.mass[b], &c, &i_c);
        data.inertia_w[b] = inertia;
        data.composite[b] = inertia;
    }
    for b in (1..nb).rev() {
        let child = data.composite[b];
        data.composite[model.parent[b]].add_assign(&child);
    }
    for b in 1..nb {
        data.f_s[b] = data.composite[b].mul_motion(&data.s[b]);
    }
    for k in 0..6 {
        data.f_base[k] = data.composite[0].mul_motion(&data.s_base[k]);
    }
    data.composite_valid = true;
}

/// Updates and returns every frame's pose `W_T_frame` (stored in `data`, see
/// [`Data::frame_pose`]). Costs one isometry product per URDF link: prefer [`frame_pose`] for
/// the few frames a controller needs.
pub fn update_frame_placements<'a>(
    model: &Model,
    data: &'a mut Data,
) -> Result<&'a [IsometryMatrix3<f64>], ModelError> {
    check_ready(model, data, "update_frame_placements")?;
    for (pose, frame) in data.frame_poses.iter_mut().zip(model.frames.iter()) {
        *pose = data.W_T_body[frame.body] * frame.body_T_frame;
    }
    Ok(&data.frame_poses)
}

fn frame_of(model: &Model, id: FrameId) -> Result<&crate::model::Frame, ModelError> {
    model.frames.get(id.0).ok_or(ModelError::InvalidFrameId {
        id: id.0,
        count: model.frames.len(),
    })
}

/// Pose `W_T_frame` of frame `id`: rotation W_R_frame, translation p_W_frame [m].
pub fn frame_pose(
    model: &Model,
    data: &Data,
    id: FrameId,
) -> Result<IsometryMatrix3<f64>, ModelError> {
    check_ready(model, data, "frame_pose")?;
    let frame = frame_of(model, id)?;
    Ok(data.W_T_body[frame.body] * frame.body_T_frame)
}

/// Expresses a world-origin spatial motion in `rf` for a frame at `pose`, `[linear; angular]`.
#[inline(always)]
fn express(m: &Motion, pose: &IsometryMatrix3<f64>, rf: ReferenceFrame) -> Vector6<f64> {
    match rf {
        ReferenceFrame::World => m.to_lin_ang(),
        ReferenceFrame::LocalWorldAligned => m.at_point(&pose.translation.vector),
        ReferenceFrame::Local => {
            let x = m.at_point(&pose.translation.vector);
            let rt = pose.rotation.matrix().transpose();
            let lin = rt * x.fixed_rows::<3>(0);
            let ang = rt * x.fixed_rows::<3>(3);
            Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
        }
    }
}

/// Spatial velocity `[linear; angular]` of frame `id` expressed in `rf`:
/// `World`: velocity of the body point at the world origin and ω, world axes [m/s, rad/s];
/// `LocalWorldAligned`: `[ṗ_W_frame; ω_W]`; `Local`: the same rotated into the frame.
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn frame_velocity(
    model: &Model,
    data: &Data,
    id: FrameId,
    rf: ReferenceFrame,
) -> Result<Vector6<f64>, ModelError> {
    let pose = frame_pose(model, data, id)?;
    let frame = frame_of(model, id)?;
    Ok(express(&data.v[frame.body], &pose, rf))
}

/// Frame Jacobian `J` (6 × nv, rows `[linear; angular]`) of frame `id` in `rf`, such that
/// `J ν` = [`frame_velocity`]`(rf)`. `j` must be 6 × nv; it is overwritten.
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    id: FrameId,
    rf: ReferenceFrame,
    j: &mut DMatrix<f64>,
) -> Result<(), ModelError> {
    let pose = frame_pose(model, data, id)?;
    let frame = frame_of(model, id)?;
    if j.shape() != (6, model.nv) {
        return Err(ModelError::WrongShape {
            what: "frame Jacobian",
            expected: (6, model.nv),
            got: j.shape(),
        });
    }
    j.as_mut_slice().fill(0.0);
    let mut b = frame.body;
    while b != 0 {
        j.set_column(model.v_index[b], &express(&data.s[b], &pose, rf));
        b = model.parent[b];
    }
    for k in 0..6 {
        j.set_column(k, &express(&data.s_base[k], &pose, rf));
    }
    Ok(())
}

/// `J̇ ν` of frame `id` in `rf` (`[linear; angular]`), i.e. the frame acceleration when `ν̇ = 0`,
/// such that `d/dt (J_rf ν) = J_rf ν̇ + J̇_rf ν`:
/// `LocalWorldAligned`: classical acceleration `[p̈_W_frame; ω̇_W]` [m/s², rad/s²] (use this for
/// contact constraints); `World`: spatial acceleration at the world origin; `Local`: spatial
/// acceleration in the frame (pinocchio's `getFrameAcceleration(LOCAL)`).
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn frame_jdot_v(
    model: &Model,
    data: &Data,
    id: FrameId,
    rf: ReferenceFrame,
) -> Result<Vector6<f64>, ModelError> {
    let pose = frame_pose(model, data, id)?;
    let frame = frame_of(model, id)?;
    let a = &data.a_bias[frame.body];
    match rf {
        ReferenceFrame::LocalWorldAligned => {
            let v = &data.v[frame.body];
            let p = &pose.translation.vector;
            let pdot = v.lin + v.ang.cross(p);
            let pddot = a.lin + a.ang.cross(p) + v.ang.cross(&pdot);
            Ok(Vector6::new(
                pddot.x, pddot.y, pddot.z, a.ang.x, a.ang.y, a.ang.z,
            ))
        }
        _ => Ok(express(a, &pose, rf)),
    }
}

/// Pose, velocity and acceleration of a frame, all along the world axes at the frame's origin
/// (LOCAL_WORLD_ALIGNED), e.g. a reference trajectory of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameMotion {
    /// `W_T_frame`.
    pub pose: IsometryMatrix3<f64>,
    /// `[ṗ_W_frame; ω_W]` [m/s, rad/s].
    pub velocity: Vector6<f64>,
    /// Classical acceleration `[p̈_W_frame; ω̇_W]` [m/s², rad/s²].
    pub acceleration: Vector6<f64>,
}

/// Motion of frame `id` when its parent frame (the frame it was added on, [`Model::add_frame`])
/// moves with `parent`: `W_T_frame = W_T_parent parent_T_frame`, and with
/// `r = W_R_parent p_parent_frame`: `v = v_parent + ω × r`, `a = a_parent + α × r + ω × (ω × r)`,
/// ω and α unchanged. Serves references given for a parent frame (e.g. a planned sole
/// trajectory) as references of a frame on it. Error if `id` is not an added frame.
pub fn attached_frame_motion(
    model: &Model,
    id: FrameId,
    parent: &FrameMotion,
) -> Result<FrameMotion, ModelError> {
    let frame = frame_of(model, id)?;
    if frame.parent_frame.is_none() {
        return Err(ModelError::NotAnAddedFrame(frame.name.clone()));
    }
    let placement = &frame.parent_T_frame;
    let r = parent.pose.rotation * placement.translation.vector;
    let w = parent.velocity.fixed_rows::<3>(3).into_owned();
    let alpha = parent.acceleration.fixed_rows::<3>(3).into_owned();
    let v = parent.velocity.fixed_rows::<3>(0) + w.cross(&r);
    let a = parent.acceleration.fixed_rows::<3>(0) + alpha.cross(&r) + w.cross(&w.cross(&r));
    Ok(FrameMotion {
        pose: parent.pose * placement,
        velocity: Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z),
        acceleration: Vector6::new(a.x, a.y, a.z, alpha.x, alpha.y, alpha.z),
    })
}

/// Centre of mass `p_W_com` [m], world frame.
pub fn com(model: &Model, data: &mut Data) -> Result<Vector3<f64>, ModelError> {
    check_ready(model, data, "com")?;
    ensure_mass_composites(model, data);
    Ok(data.sub_h[0] / model.total_mass)
}

/// CoM velocity `ṗ_W_com` [m/s], world frame.
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn com_velocity(model: &Model, data: &mut Data) -> Result<Vector3<f64>, ModelError> {
    check_ready(model, data, "com_velocity")?;
    ensure_mass_composites(model, data);
    let mut l = Vector3::zeros();
    for b in 0..model.n_bodies() {
        let v = &data.v[b];
        l += (v.lin + v.ang.cross(&data.com_w[b])) * model.mass[b];
    }
    Ok(l / model.total_mass)
}

/// CoM Jacobian `J_com` (3 × nv), world frame: `ṗ_W_com = J_com ν`.
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn com_jacobian<'a>(model: &Model, data: &'a mut Data) -> Result<&'a DMatrix<f64>, ModelError> {
    check_ready(model, data, "com_jacobian")?;
    ensure_mass_composites(model, data);
    let inv_m = 1.0 / model.total_mass;
    let (m0, h0) = (data.sub_m[0], data.sub_h[0]);
    for k in 0..6 {
        let col = subtree_linear_momentum(m0, &h0, &data.s_base[k]) * inv_m;
        data.com_jacobian.set_column(k, &col);
    }
    for b in 1..model.n_bodies() {
        let col = subtree_linear_momentum(data.sub_m[b], &data.sub_h[b], &data.s[b]) * inv_m;
        data.com_jacobian.set_column(model.v_index[b], &col);
    }
    Ok(&data.com_jacobian)
}

/// Centroidal momentum matrix `A_G` (6 × nv): `[l; k_G] = A_G ν`, linear momentum `l` [kg m/s]
/// and angular momentum about the CoM `k_G` [kg m²/s], both along the world axes (pinocchio's
/// `ccrba` `Ag`).
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn centroidal_momentum_matrix<'a>(
    model: &Model,
    data: &'a mut Data,
) -> Result<&'a DMatrix<f64>, ModelError> {
    check_ready(model, data, "centroidal_momentum_matrix")?;
    ensure_composites(model, data);
    let c = data.composite[0].h / model.total_mass;
    let col = |f: &Force| {
        let k = f.ang - c.cross(&f.lin);
        Vector6::new(f.lin.x, f.lin.y, f.lin.z, k.x, k.y, k.z)
    };
    for k in 0..6 {
        let x = col(&data.f_base[k]);
        data.ag.set_column(k, &x);
    }
    for b in 1..model.n_bodies() {
        let x = col(&data.f_s[b]);
        data.ag.set_column(model.v_index[b], &x);
    }
    Ok(&data.ag)
}

/// Centroidal momentum `h_G = A_G ν = [l; k_G]` (linear momentum [kg m/s]; angular momentum
/// about the CoM [kg m²/s]; world axes).
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn centroidal_momentum(model: &Model, data: &mut Data) -> Result<Vector6<f64>, ModelError> {
    check_ready(model, data, "centroidal_momentum")?;
    ensure_composites(model, data);
    let mut h = Force::ZERO;
    for b in 0..model.n_bodies() {
        h.add_assign(&data.inertia_w[b].mul_motion(&data.v[b]));
    }
    let c = data.composite[0].h / model.total_mass;
    let k = h.ang - c.cross(&h.lin);
    Ok(Vector6::new(h.lin.x, h.lin.y, h.lin.z, k.x, k.y, k.z))
}

/// `Ȧ_G ν`: rate of the centroidal momentum when `ν̇ = 0` (`ḣ_G = A_G ν̇ + Ȧ_G ν`), `[l̇; k̇_G]`
/// [N, N m], world axes, about the CoM. Gravity is not included (`ḣ_G` = external wrench only
/// when gravity is added as `[m g; 0]`).
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn centroidal_momentum_bias(
    model: &Model,
    data: &mut Data,
) -> Result<Vector6<f64>, ModelError> {
    check_ready(model, data, "centroidal_momentum_bias")?;
    ensure_composites(model, data);
    // d/dt Σ I_i v_i = Σ (I_i a_i + v_i ×* I_i v_i) about the world origin; k̇_G = k̇_O − c × l̇
    // because ċ × l = 0.
    let mut dh = Force::ZERO;
    for b in 0..model.n_bodies() {
        let inertia = &data.inertia_w[b];
        let v = &data.v[b];
        dh.add_assign(&inertia.mul_motion(&data.a_bias[b]));
        dh.add_assign(&v.cross_force(&inertia.mul_motion(v)));
    }
    let c = data.composite[0].h / model.total_mass;
    let k = dh.ang - c.cross(&dh.lin);
    Ok(Vector6::new(dh.lin.x, dh.lin.y, dh.lin.z, k.x, k.y, k.z))
}

/// Joint-space mass matrix `M(q)` (nv × nv, symmetric positive definite) by the composite
/// rigid-body algorithm, for the `ν` convention of [`Model`] (kinetic energy `½ νᵀ M ν`).
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn crba<'a>(model: &Model, data: &'a mut Data) -> Result<&'a DMatrix<f64>, ModelError> {
    check_ready(model, data, "crba")?;
    ensure_composites(model, data);
    // Entries outside the ancestor pattern are zero since Data::new and never written.
    let m = &mut data.mass_matrix;
    for b in 1..model.n_bodies() {
        let f = &data.f_s[b];
        let i = model.v_index[b];
        m[(i, i)] = data.s[b].dot(f);
        let mut j = model.parent[b];
        while j != 0 {
            let x = data.s[j].dot(f);
            let jv = model.v_index[j];
            m[(jv, i)] = x;
            m[(i, jv)] = x;
            j = model.parent[j];
        }
        for k in 0..6 {
            let x = data.s_base[k].dot(f);
            m[(k, i)] = x;
            m[(i, k)] = x;
        }
    }
    for k in 0..6 {
        for l in 0..=k {
            let x = data.s_base[l].dot(&data.f_base[k]);
            m[(l, k)] = x;
            m[(k, l)] = x;
        }
    }
    Ok(&data.mass_matrix)
}

/// Bias forces `h(q, ν) = C(q, ν) ν + g(q)` (nv) by RNEA with `ν̇ = 0`: Coriolis, centrifugal
/// and gravity terms, so that `M ν̇ + h = [0₆; τ] + Σ Jᵀ f`. The first 6 entries are the base
/// wrench `[force; torque about the base origin]` in the BASE frame [N, N m].
///
/// `ν` convention: base velocities in the BASE frame (see [`Model`]).
pub fn nonlinear_effects<'a>(
    model: &Model,
    data: &'a mut Data,
) -> Result<&'a DVector<f64>, ModelError> {
    check_ready(model, data, "nonlinear_effects")?;
    ensure_composites(model, data);
    let a_g = Motion {
        ang: Vector3::zeros(),
        lin: -model.gravity,
    };
    let nb = model.n_bodies();
    for b in 0..nb {
        let inertia = &data.inertia_w[b];
        let v = &data.v[b];
        let a = data.a_bias[b].add(&a_g);
        let mut f = inertia.mul_motion(&a);
        f.add_assign(&v.cross_force(&inertia.mul_motion(v)));
        data.f[b] = f;
    }
    for b in (1..nb).rev() {
        let fb = data.f[b];
        data.nle[model.v_index[b]] = data.s[b].dot(&fb);
        data.f[model.parent[b]].add_assign(&fb);
    }
    for k in 0..6 {
        data.nle[k] = data.s_base[k].dot(&data.f[0]);
    }
    Ok(&data.nle)
}

/// Generalised gravity `g(q)` (nv): [`nonlinear_effects`] with `ν = 0`. First 6 entries: base
/// wrench in the BASE frame [N, N m].
pub fn gravity<'a>(model: &Model, data: &'a mut Data) -> Result<&'a DVector<f64>, ModelError> {
    check_ready(model, data, "gravity")?;
    ensure_mass_composites(model, data);
    let a = -model.gravity;
    let wrench = |m: f64, h: &Vector3<f64>| Force {
        ang: h.cross(&a),
        lin: a * m,
    };
    for b in 1..model.n_bodies() {
        data.gravity[model.v_index[b]] = data.s[b].dot(&wrench(data.sub_m[b], &data.sub_h[b]));
    }
    let f0 = wrench(data.sub_m[0], &data.sub_h[0]);
    for k in 0..6 {
        data.gravity[k] = data.s_base[k].dot(&f0);
    }
    Ok(&data.gravity)
}

/// Everything the whole-body controller needs per tick, sharing one kinematic pass:
/// forward kinematics, [`crba`], [`nonlinear_effects`], [`gravity`], [`com_jacobian`],
/// [`centroidal_momentum_matrix`]. Read the results from `data`'s accessors; frame quantities
/// with [`frame_pose`], [`frame_jacobian`], [`frame_jdot_v`].
pub fn compute_all_terms(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<(), ModelError> {
    forward_kinematics(model, data, q, v)?;
    crba(model, data)?;
    nonlinear_effects(model, data)?;
    gravity(model, data)?;
    com_jacobian(model, data)?;
    centroidal_momentum_matrix(model, data)?;
    Ok(())
}
