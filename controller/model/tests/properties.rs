//! Property tests on the iCub walking model, independent of pinocchio: mass-matrix symmetry and
//! positive definiteness, finite differences of kinematics against the Jacobians and J̇ν,
//! the RNEA/CRBA consistency (Ṁ − 2C skew-symmetric), momentum, total mass, bad input.
#![allow(non_snake_case)] // frame notation: W_T_sole

mod common;

use std::sync::OnceLock;

use common::*;
use icub_model::state::integrate;
use icub_model::*;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};
use proptest::prelude::*;
use robot_description::{LEFT, RIGHT};

fn model() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| {
        let mut m = Model::icub_walking(None).unwrap();
        let description = robot_description::RobotDescription::load(None).unwrap();
        m.add_contact_frames(description.contact()).unwrap();
        m
    })
}

fn state(seed: u64) -> (DVector<f64>, DVector<f64>) {
    let mut rng = common::Rng::new(seed);
    (random_q(model(), &mut rng), random_v(model(), &mut rng))
}

/// `q ⊕ dir·h`.
fn step(q: &DVector<f64>, dir: &DVector<f64>, h: f64) -> DVector<f64> {
    let mut out = q.clone();
    integrate(model(), q, dir, h, &mut out).unwrap();
    out
}

/// Log of a rotation close to identity: `vee(R − Rᵀ)/2 = sin θ · axis` (acos-based logs lose
/// half the digits at small angles).
fn small_rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5
}

const FRAMES: [&str; 7] = [
    "l_sole",
    "r_sole",
    "chest",
    "root_link",
    frames::L_SOLE_CONTACT,
    frames::R_HEEL,
    frames::L_TOE,
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mass_matrix_is_symmetric_positive_definite(seed in any::<u64>()) {
        let m = model();
        let (q, v) = state(seed);
        let mut data = Data::new(m);
        forward_kinematics(m, &mut data, &q, &v).unwrap();
        let mm = crba(m, &mut data).unwrap().clone();
        let asym = (&mm - mm.transpose()).abs().max();
        prop_assert!(asym == 0.0, "asymmetry {asym}");
        let eig = mm.symmetric_eigenvalues();
        prop_assert!(eig.min() > 1e-6, "smallest eigenvalue {}", eig.min());
        // Top-left block: the locked robot's spatial inertia; its mass entries equal the total mass.
        for i in 0..3 {
            prop_assert!((mm[(i, i)] - m.total_mass()).abs() < 1e-12);
        }
    }

    #[test]
    fn finite_differences_of_frame_poses_match_jacobians(seed in any::<u64>()) {
        let m = model();
        let (q, _) = state(seed);
        let mut data = Data::new(m);
        forward_kinematics_position(m, &mut data, &q).unwrap();
        let mut j = DMatrix::zeros(6, m.nv());
        let h = 1e-6;
        for name in FRAMES {
            let id = m.frame_id(name).unwrap();
            forward_kinematics_position(m, &mut data, &q).unwrap();
            frame_jacobian(m, &data, id, ReferenceFrame::LocalWorldAligned, &mut j).unwrap();
            for k in 0..m.nv() {
                let mut e = DVector::zeros(m.nv());
                e[k] = 1.0;
                forward_kinematics_position(m, &mut data, &step(&q, &e, h)).unwrap();
                let plus = frame_pose(m, &data, id).unwrap();
                forward_kinematics_position(m, &mut data, &step(&q, &e, -h)).unwrap();
                let minus = frame_pose(m, &data, id).unwrap();
                let dp = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
                let dw = small_rotation_log(&(plus.rotation.matrix() * minus.rotation.matrix().transpose())) / (2.0 * h);
                let fd = Vector6::new(dp.x, dp.y, dp.z, dw.x, dw.y, dw.z);
                let err = (fd - j.column(k)).abs().max();
                prop_assert!(err < 1e-7, "{name} column {k}: fd {} vs J {}", fd.transpose(), j.column(k).transpose());
            }
        }
    }

    #[test]
    fn finite_differences_of_jacobians_match_jdot_v(seed in any::<u64>()) {
        let m = model();
        let (q, v) = state(seed);
        let mut data = Data::new(m);
        let mut jp = DMatrix::zeros(6, m.nv());
        let mut jm = DMatrix::zeros(6, m.nv());
        let h = 1e-6;
        for rf in [ReferenceFrame::LocalWorldAligned, ReferenceFrame::Local, ReferenceFrame::World] {
            for name in FRAMES {
                let id = m.frame_id(name).unwrap();
                forward_kinematics(m, &mut data, &q, &v).unwrap();
                let jdv = frame_jdot_v(m, &data, id, rf).unwrap();
                forward_kinematics_position(m, &mut data, &step(&q, &v, h)).unwrap();
                frame_jacobian(m, &data, id, rf, &mut jp).unwrap();
                forward_kinematics_position(m, &mut data, &step(&q, &v, -h)).unwrap();
                frame_jacobian(m, &data, id, rf, &mut jm).unwrap();
                let fd = (&jp - &jm) * &v / (2.0 * h);
                let err = (&fd - jdv).abs().max();
                prop_assert!(err < 1e-5 * jdv.abs().max().max(1.0), "{name} {rf:?}: fd {fd:?} vs {jdv:?}");
            }
        }
    }

    #[test]
    fn finite_differences_of_com_match_com_jacobian_and_velocity(seed in any::<u64>()) {
        let m = model();
        let (q, v) = state(seed);
        let mut data = Data::new(m);
        forward_kinematics(m, &mut data, &q, &v).unwrap();
        let jcom = com_jacobian(m, &mut data).unwrap().clone();
        let vcom = com_velocity(m, &mut data).unwrap();
        prop_assert!((&jcom * &v - vcom).norm() < 1e-12);
        let h = 1e-6;
        forward_kinematics_position(m, &mut data, &step(&q, &v, h)).unwrap();
        let plus = com(m, &mut data).unwrap();
        forward_kinematics_position(m, &mut data, &step(&q, &v, -h)).unwrap();
        let minus = com(m, &mut data).unwrap();
        prop_assert!(((plus - minus) / (2.0 * h) - vcom).norm() < 1e-7);
    }

    /// `νᵀ (Ṁ − 2C) ν = 0` with `C ν = h(q, ν) − g(q)`, Ṁ from finite differences of CRBA; and
    /// `C(q, ν) ν` is quadratic in ν.
    #[test]
    fn bias_forces_are_consistent_with_the_mass_matrix(seed in any::<u64>()) {
        let m = model();
        let (q, v) = state(seed);
        let mut data = Data::new(m);
        forward_kinematics(m, &mut data, &q, &v).unwrap();
        let cv = nonlinear_effects(m, &mut data).unwrap().clone() - gravity(m, &mut data).unwrap().clone();
        let v2 = &v * 2.0;
        forward_kinematics(m, &mut data, &q, &v2).unwrap();
        let cv2 = nonlinear_effects(m, &mut data).unwrap().clone() - gravity(m, &mut data).unwrap().clone();
        prop_assert!((&cv2 - &cv * 4.0).abs().max() < 1e-9 * cv2.abs().max().max(1.0));
        let h = 1e-6;
        forward_kinematics_position(m, &mut data, &step(&q, &v, h)).unwrap();
        let mp = crba(m, &mut data).unwrap().clone();
        forward_kinematics_position(m, &mut data, &step(&q, &v, -h)).unwrap();
        let mm = crba(m, &mut data).unwrap().clone();
        let mdot = (mp - mm) / (2.0 * h);
        let power = v.dot(&(&mdot * &v)) - 2.0 * v.dot(&cv);
        prop_assert!(power.abs() < 1e-5 * v.dot(&(&mdot * &v)).abs().max(1.0), "{power}");
    }

    #[test]
    fn centroidal_momentum_is_consistent(seed in any::<u64>()) {
        let m = model();
        let (q, v) = state(seed);
        let mut data = Data::new(m);
        forward_kinematics(m, &mut data, &q, &v).unwrap();
        let vcom = com_velocity(m, &mut data).unwrap();
        let ag = centroidal_momentum_matrix(m, &mut data).unwrap().clone();
        let h = &ag * &v;
        prop_assert!((h.fixed_rows::<3>(0) - vcom * m.total_mass()).norm() < 1e-10);
        prop_assert!((&h - centroidal_momentum(m, &mut data).unwrap()).abs().max() < 1e-10);
        // Ȧ_G ν from finite differences of A_G along ν (ν̇ = 0).
        let bias = centroidal_momentum_bias(m, &mut data).unwrap();
        let dt = 1e-6;
        forward_kinematics(m, &mut data, &step(&q, &v, dt), &v).unwrap();
        let hp = centroidal_momentum(m, &mut data).unwrap();
        forward_kinematics(m, &mut data, &step(&q, &v, -dt), &v).unwrap();
        let hm = centroidal_momentum(m, &mut data).unwrap();
        let fd = (hp - hm) / (2.0 * dt);
        prop_assert!((fd - bias).abs().max() < 1e-5 * bias.abs().max().max(1.0), "{fd} vs {bias}");
        forward_kinematics(m, &mut data, &q, &v).unwrap();
        // Kinetic energy from M equals ½ νᵀ M ν ≥ ½ m |ṗ_com|² (König).
        let mm = crba(m, &mut data).unwrap();
        prop_assert!(0.5 * v.dot(&(mm * &v)) >= 0.5 * m.total_mass() * vcom.norm_squared() - 1e-9);
    }
}

#[test]
fn total_mass_is_the_urdf_mass() {
    let m = model();
    let robot = urdf_rs::read_file(locate_icub_urdf(None).unwrap()).unwrap();
    let urdf_mass: f64 = robot.links.iter().map(|l| l.inertial.mass.value).sum();
    assert!((m.total_mass() - urdf_mass).abs() < 1e-12);
    assert!((m.total_mass() - 33.06).abs() < 0.005, "{}", m.total_mass());
    let body_sum: f64 = (0..m.n_bodies()).map(|b| m.body_mass(b).unwrap()).sum();
    assert!((body_sum - urdf_mass).abs() < 1e-12);
}

#[test]
fn walking_model_has_the_expected_structure() {
    let m = model();
    assert_eq!((m.nq(), m.nv(), m.n_bodies()), (30, 29, 24));
    assert_eq!(m.joint_names(), WALKING_JOINTS.map(String::from).as_slice());
    for name in ["l_sole", "r_sole", "root_link", "chest", "l_foot", "r_foot"] {
        assert!(m.frame_id(name).is_some(), "{name}");
    }
    assert_eq!(m.locked_joints().len(), 32 - 23);
    // root_link has x backward, y to the right; the soles have x forward. With the base turned by
    // π about z (soles aligned with the world), the soles are below the pelvis, the left at +y.
    let mut data = Data::new(m);
    let mut q = m.neutral_configuration();
    q[5] = 1.0; // quaternion (0, 0, 1, 0): π about z
    q[6] = 0.0;
    forward_kinematics_position(m, &mut data, &q).unwrap();
    let l = frame_pose(m, &data, m.frame_id("l_sole").unwrap()).unwrap();
    let r = frame_pose(m, &data, m.frame_id("r_sole").unwrap()).unwrap();
    assert!(l.translation.z < -0.4 && r.translation.z < -0.4);
    assert!(l.translation.y > 0.03 && r.translation.y < -0.03);
    assert!(
        (l.rotation.matrix() - Matrix3::identity()).abs().max() < 1e-9,
        "{}",
        l.rotation.matrix()
    );
    let stored =
        update_frame_placements(m, &mut data).unwrap()[m.frame_id("l_sole").unwrap().index()];
    assert_eq!(stored, l);
}

#[test]
fn bad_input_gives_errors_not_panics() {
    let m = model();
    let mut data = Data::new(m);
    let (q, v) = state(7);
    let id = m.frame_id("l_sole").unwrap();
    let mut j = DMatrix::zeros(6, m.nv());
    // Before any forward kinematics.
    assert!(matches!(
        crba(m, &mut data),
        Err(ModelError::KinematicsNotComputed(_))
    ));
    assert!(matches!(
        frame_jacobian(m, &data, id, ReferenceFrame::Local, &mut j),
        Err(ModelError::KinematicsNotComputed(_))
    ));
    for i in [0, 4, 10, m.nq() - 1] {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            forward_kinematics(m, &mut data, &q, &v).unwrap();
            let mut qb = q.clone();
            qb[i] = bad;
            let err = forward_kinematics(m, &mut data, &qb, &v).unwrap_err();
            assert!(
                matches!(err, ModelError::NonFinite { what: "q", index, .. } if index == i),
                "{err}"
            );
            // A failed call invalidates the previous state.
            assert!(com(m, &mut data).is_err());
        }
    }
    for i in [0, 5, m.nv() - 1] {
        let mut vb = v.clone();
        vb[i] = f64::NAN;
        forward_kinematics(m, &mut data, &q, &v).unwrap();
        assert!(matches!(
            forward_kinematics(m, &mut data, &q, &vb),
            Err(ModelError::NonFinite { what: "v", .. })
        ));
        assert!(matches!(
            nonlinear_effects(m, &mut data),
            Err(ModelError::KinematicsNotComputed(_))
        ));
    }
    let short = DVector::zeros(m.nq() - 1);
    assert!(matches!(
        forward_kinematics(m, &mut data, &short, &v),
        Err(ModelError::WrongSize { what: "q", .. })
    ));
    assert!(matches!(
        forward_kinematics(m, &mut data, &q, &DVector::zeros(3)),
        Err(ModelError::WrongSize { what: "v", .. })
    ));
    let mut qz = q.clone();
    qz.fixed_rows_mut::<4>(3).fill(0.0);
    assert!(matches!(
        forward_kinematics(m, &mut data, &qz, &v),
        Err(ModelError::BadQuaternion { .. })
    ));
    // Valid again; then wrong output shape, foreign frame id, foreign Data.
    forward_kinematics(m, &mut data, &q, &v).unwrap();
    let mut wrong = DMatrix::zeros(6, m.nv() + 1);
    assert!(matches!(
        frame_jacobian(m, &data, id, ReferenceFrame::Local, &mut wrong),
        Err(ModelError::WrongShape { .. })
    ));
    let small = Model::from_urdf_str(
        &std::fs::read_to_string(locate_icub_urdf(None).unwrap()).unwrap(),
        &ReducedModelOptions {
            joints: vec!["l_knee".into()],
            ..ReducedModelOptions::walking()
        },
    )
    .unwrap();
    let mut small_data = Data::new(&small);
    assert!(matches!(
        crba(&small, &mut data),
        Err(ModelError::DataMismatch { .. })
    ));
    let _ = &mut small_data;
    let tiny_urdf = r#"<robot name="t"><link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <link name="b"/><joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let tiny = Model::from_urdf_str(
        tiny_urdf,
        &ReducedModelOptions {
            joints: vec!["j".into()],
            ..ReducedModelOptions::walking()
        },
    )
    .unwrap();
    let mut tiny_data = Data::new(&tiny);
    forward_kinematics_position(&tiny, &mut tiny_data, &tiny.neutral_configuration()).unwrap();
    assert!(matches!(
        frame_pose(&tiny, &tiny_data, id),
        Err(ModelError::InvalidFrameId { .. })
    ));
    assert!(matches!(
        frame_jdot_v(&tiny, &tiny_data, id, ReferenceFrame::World),
        Err(ModelError::InvalidFrameId { .. })
    ));
}

#[test]
fn lcm_state_conversions_round_trip() {
    use icub_model::state::*;
    let m = model();
    let (q, v) = state(11);
    let (p_dot, omega) = base_world_velocity(m, &q, &v).unwrap();
    let wxyz = [q[6], q[3], q[4], q[5]];
    let mut q2 = DVector::zeros(m.nq());
    let mut v2 = DVector::zeros(m.nv());
    q_from_lcm(m, &[q[0], q[1], q[2]], &wxyz, &q.as_slice()[7..], &mut q2).unwrap();
    nu_from_lcm(
        m,
        &wxyz,
        p_dot.as_slice(),
        omega.as_slice(),
        &v.as_slice()[6..],
        &mut v2,
    )
    .unwrap();
    assert!((&q2 - &q).norm() < 1e-12);
    assert!((&v2 - &v).norm() < 1e-12);
    // The world velocities are those of the root_link frame in LOCAL_WORLD_ALIGNED.
    let mut data = Data::new(m);
    forward_kinematics(m, &mut data, &q, &v).unwrap();
    let vel = frame_velocity(
        m,
        &data,
        m.frame_id("root_link").unwrap(),
        ReferenceFrame::LocalWorldAligned,
    )
    .unwrap();
    assert!((vel.fixed_rows::<3>(0) - p_dot).norm() < 1e-12);
    assert!((vel.fixed_rows::<3>(3) - omega).norm() < 1e-12);
    // Bad input.
    assert!(nu_from_lcm(
        m,
        &wxyz,
        &[f64::NAN, 0.0, 0.0],
        omega.as_slice(),
        &v.as_slice()[6..],
        &mut v2
    )
    .is_err());
    assert!(q_from_lcm(m, &[0.0; 3], &[1.0, 0.0, 0.0, 0.0], &[0.0; 5], &mut q2).is_err());
}

#[test]
fn urdf_errors_name_the_offender() {
    let text = std::fs::read_to_string(locate_icub_urdf(None).unwrap()).unwrap();
    let floating = text.replacen(
        r#"<joint name="l_hip_pitch" type="revolute">"#,
        r#"<joint name="l_hip_pitch" type="floating">"#,
        1,
    );
    let err = Model::from_urdf_str(&floating, &ReducedModelOptions::walking()).unwrap_err();
    assert!(
        matches!(&err, ModelError::UnsupportedJointType { joint, .. } if joint == "l_hip_pitch"),
        "{err}"
    );
    assert!(err.to_string().contains("l_hip_pitch"));
    let planar = text.replacen(
        r#"<joint name="neck_yaw" type="revolute">"#,
        r#"<joint name="neck_yaw" type="planar">"#,
        1,
    );
    let err = Model::from_urdf_str(&planar, &ReducedModelOptions::walking()).unwrap_err();
    assert!(err.to_string().contains("neck_yaw"), "{err}");
    let opts = |joints: &[&str], locked: &[(&str, f64)]| ReducedModelOptions {
        joints: joints.iter().map(|s| s.to_string()).collect(),
        locked_positions: locked.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
        ..ReducedModelOptions::walking()
    };
    let e = Model::from_urdf_str(&text, &opts(&["l_knee", "nope"], &[])).unwrap_err();
    assert_eq!(e, ModelError::UnknownJoint("nope".into()));
    let e = Model::from_urdf_str(&text, &opts(&["l_sole_fixed_joint"], &[])).unwrap_err();
    assert_eq!(e, ModelError::NotMovable("l_sole_fixed_joint".into()));
    let e = Model::from_urdf_str(&text, &opts(&["l_knee", "l_knee"], &[])).unwrap_err();
    assert_eq!(e, ModelError::DuplicateJoint("l_knee".into()));
    let e = Model::from_urdf_str(&text, &opts(&["l_knee"], &[("l_knee", 0.1)])).unwrap_err();
    assert_eq!(e, ModelError::LockedJointIsActive("l_knee".into()));
    let e = Model::from_urdf_str(&text, &opts(&["l_knee"], &[("neck_yaw", f64::NAN)])).unwrap_err();
    assert!(matches!(e, ModelError::NonFiniteLockedPosition { .. }));
    let e = Model::from_urdf_file(
        std::path::Path::new("/nonexistent.urdf"),
        &ReducedModelOptions::walking(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("/nonexistent.urdf"));
    let e = Model::icub_walking(Some(std::path::Path::new("/nonexistent/model.urdf"))).unwrap_err();
    assert!(matches!(e, ModelError::Locate(_)));
}

#[test]
fn locked_position_moves_the_carried_mass() {
    // Locking l_elbow at 1.2 instead of 0 moves the CoM but not the total mass.
    let urdf = locate_icub_urdf(None).unwrap();
    let mut opts = ReducedModelOptions::walking();
    let base = Model::from_urdf_file(&urdf, &opts).unwrap();
    opts.joints.retain(|j| j != "l_elbow");
    opts.locked_positions.push(("l_elbow".into(), 1.2));
    let bent = Model::from_urdf_file(&urdf, &opts).unwrap();
    assert_eq!(bent.nv(), base.nv() - 1);
    assert!((bent.total_mass() - base.total_mass()).abs() < 1e-12);
    let mut d0 = Data::new(&base);
    let mut d1 = Data::new(&bent);
    let mut q0 = base.neutral_configuration();
    q0[7 + base.joint_index("l_elbow").unwrap()] = 1.2;
    forward_kinematics_position(&base, &mut d0, &q0).unwrap();
    forward_kinematics_position(&bent, &mut d1, &bent.neutral_configuration()).unwrap();
    let c0 = com(&base, &mut d0).unwrap();
    let c1 = com(&bent, &mut d1).unwrap();
    assert!((c0 - c1).norm() < 1e-12, "{c0} vs {c1}");
    forward_kinematics_position(&base, &mut d0, &base.neutral_configuration()).unwrap();
    assert!((com(&base, &mut d0).unwrap() - c1).norm() > 1e-4);
}

/// The contact frames are the sole frames moved to the sole boxes' lower faces: their poses,
/// Jacobians and J̇ν equal the sole frame's moved rigidly by the URDF placements
/// (`v_c = v_s + ω × r`, `a_c = a_s + α × r + ω × (ω × r)`, `r = W_R_sole p_sole_c`).
#[test]
fn contact_frames_are_the_sole_frames_moved_rigidly() {
    let m = model();
    let description = robot_description::RobotDescription::load(None).unwrap();
    let contact = description.contact();
    let mut data = Data::new(m);
    let mut j_s = DMatrix::zeros(6, m.nv());
    let mut j_c = DMatrix::zeros(6, m.nv());
    for seed in 0..8 {
        let (q, v) = state(seed);
        forward_kinematics(m, &mut data, &q, &v).unwrap();
        for k in [LEFT, RIGHT] {
            let sole_frame = &contact.soles[k];
            let sole = m.frame_id(frames::SOLE_FRAMES[k]).unwrap();
            let W_T_sole = frame_pose(m, &data, sole).unwrap();
            let rf = ReferenceFrame::LocalWorldAligned;
            frame_jacobian(m, &data, sole, rf, &mut j_s).unwrap();
            let a_s = frame_jdot_v(m, &data, sole, rf).unwrap();
            let w = (&j_s * &v).fixed_rows::<3>(3).into_owned();
            for (name, sole_T_point) in [
                (frames::SOLE_CONTACT_FRAMES[k], sole_frame.sole_T_contact()),
                (frames::HEEL_FRAMES[k], sole_frame.sole_T_heel()),
                (frames::TOE_FRAMES[k], sole_frame.sole_T_toe()),
            ] {
                let id = m.frame_id(name).unwrap();
                let W_T_point = frame_pose(m, &data, id).unwrap();
                let expected = W_T_sole * sole_T_point;
                assert!(
                    (W_T_point.to_homogeneous() - expected.to_homogeneous())
                        .abs()
                        .max()
                        < 1e-14,
                    "{name}"
                );
                let r = W_T_sole.rotation * sole_T_point.translation.vector;
                frame_jacobian(m, &data, id, rf, &mut j_c).unwrap();
                for col in 0..m.nv() {
                    let ang = Vector3::new(j_s[(3, col)], j_s[(4, col)], j_s[(5, col)]);
                    let lin =
                        Vector3::new(j_s[(0, col)], j_s[(1, col)], j_s[(2, col)]) + ang.cross(&r);
                    for i in 0..3 {
                        assert!(
                            (j_c[(i, col)] - lin[i]).abs() < 1e-13,
                            "{name} J[{i},{col}]"
                        );
                        assert_eq!(j_c[(3 + i, col)], j_s[(3 + i, col)], "{name}");
                    }
                }
                let alpha = a_s.fixed_rows::<3>(3).into_owned();
                let a_lin = a_s.fixed_rows::<3>(0) + alpha.cross(&r) + w.cross(&w.cross(&r));
                let a_c = frame_jdot_v(m, &data, id, rf).unwrap();
                assert!(
                    (a_c.fixed_rows::<3>(0) - a_lin).abs().max() < 1e-11,
                    "{name} J̇ν"
                );
                assert!(
                    (a_c.fixed_rows::<3>(3) - alpha).abs().max() < 1e-13,
                    "{name} J̇ν"
                );
                // The same motion from the sole's through attached_frame_motion.
                let sole_motion = FrameMotion {
                    pose: W_T_sole,
                    velocity: frame_velocity(m, &data, sole, rf).unwrap(),
                    acceleration: a_s,
                };
                let moved = attached_frame_motion(m, id, &sole_motion).unwrap();
                let v_c = frame_velocity(m, &data, id, rf).unwrap();
                assert!(
                    (moved.pose.to_homogeneous() - W_T_point.to_homogeneous())
                        .abs()
                        .max()
                        < 1e-14
                );
                assert!(
                    (moved.velocity - v_c).abs().max() < 1e-12,
                    "{name} velocity"
                );
                assert!(
                    (moved.acceleration - a_c).abs().max() < 1e-11,
                    "{name} acceleration"
                );
            }
        }
    }
    // A standing sole: the contact frame is on the ground 10.5 mm below it, heel behind, toe ahead.
    let c = contact.soles[LEFT].sole_T_contact().translation.vector;
    assert_eq!(c, Vector3::new(0.0, 0.0, -0.0105));
    assert_eq!(contact.soles[LEFT].sole_T_heel().translation.x, -0.0535);
    assert_eq!(contact.soles[LEFT].sole_T_toe().translation.x, 0.1065);
}

#[test]
fn add_frame_rejects_bad_frames() {
    let mut m = Model::icub_walking(None).unwrap();
    let sole = m.frame_id("l_sole").unwrap();
    let one = nalgebra::IsometryMatrix3::translation(0.0, 0.0, 0.1);
    assert_eq!(
        m.add_frame("l_foot", sole, one).unwrap_err(),
        ModelError::DuplicateFrame("l_foot".into())
    );
    let count = m.frames().len();
    assert!(matches!(
        m.add_frame(
            "x",
            FrameId::default_root(),
            nalgebra::IsometryMatrix3::translation(f64::NAN, 0.0, 0.0)
        ),
        Err(ModelError::BadPlacement { .. })
    ));
    let stale = Data::new(&m);
    let id = m.add_frame("x", sole, one).unwrap();
    assert_eq!((id.index(), m.frames().len()), (count, count + 1));
    assert_eq!(m.frames()[id.index()].parent_frame, Some(sole));
    // A Data created before the frame was added is refused.
    let mut stale = stale;
    let q = m.neutral_configuration();
    assert!(matches!(
        forward_kinematics_position(&m, &mut stale, &q),
        Err(ModelError::FrameCountMismatch { .. })
    ));
    let mut data = Data::new(&m);
    forward_kinematics_position(&m, &mut data, &q).unwrap();
    let p = frame_pose(&m, &data, id).unwrap();
    let s = frame_pose(&m, &data, sole).unwrap();
    assert!(
        (p.translation.vector - (s * nalgebra::Point3::new(0.0, 0.0, 0.1)).coords).norm() < 1e-15
    );
    assert_eq!(
        update_frame_placements(&m, &mut data).unwrap()[id.index()],
        p
    );
}
