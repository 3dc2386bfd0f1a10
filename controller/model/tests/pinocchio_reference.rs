//! Comparison with pinocchio (PyPI `pin`, run through scripts/pinocchio_reference.py with the
//! project's .venv Python) on the same URDF and the same reduced model, at random
//! configurations and velocities. Tolerance: |ours − pin| ≤ 1e-9 · max(1, |pin|).

mod common;

use common::*;
use icub_model::*;
use nalgebra::{DMatrix, DVector};

const TOL: f64 = 1e-9;
/// URDF links, then the contact frames the model adds on the soles (pinocchio: `addFrame`).
const FRAMES: [&str; 10] = [
    "l_sole",
    "r_sole",
    "root_link",
    "chest",
    frames::L_SOLE_CONTACT,
    frames::R_SOLE_CONTACT,
    frames::L_HEEL,
    frames::R_HEEL,
    frames::L_TOE,
    frames::R_TOE,
];

/// The model with the contact frames of the iCub sole boxes added.
fn with_contact_frames(mut model: Model) -> Model {
    let description = robot_description::RobotDescription::load(None).unwrap();
    model.add_contact_frames(description.contact()).unwrap();
    model
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

fn check(what: &str, cfg: usize, ours: &[f64], reference: Option<&Vec<f64>>, worst: &mut f64) {
    let reference = reference.unwrap_or_else(|| panic!("pinocchio did not print {what}"));
    assert_eq!(ours.len(), reference.len(), "{what}: size");
    for (i, (a, b)) in ours.iter().zip(reference).enumerate() {
        let err = (a - b).abs() / b.abs().max(1.0);
        *worst = worst.max(err);
        assert!(
            err <= TOL,
            "config {cfg}: {what}[{i}] = {a}, pinocchio {b} (scaled error {err:e})"
        );
    }
}

fn compare(
    model: &Model,
    urdf: &std::path::Path,
    locked: &[(String, f64)],
    n_configs: usize,
    seed: u64,
) {
    let mut rng = Rng::new(seed);
    let configs: Vec<(DVector<f64>, DVector<f64>)> = (0..n_configs)
        .map(|_| (random_q(model, &mut rng), random_v(model, &mut rng)))
        .collect();
    let req = request_with_frames(
        urdf,
        model.joint_names(),
        locked,
        &FRAMES,
        &configs,
        &added_frames(model),
    );
    let (header, blocks) = parse_blocks(&run_script("pinocchio_reference.py", &req));
    assert_eq!(blocks.len(), n_configs);
    let mut worst = 0.0f64;
    check(
        "total_mass",
        0,
        &[model.total_mass()],
        header.get("total_mass"),
        &mut worst,
    );

    let mut data = Data::new(model);
    let mut j = DMatrix::zeros(6, model.nv());
    for (c, ((q, v), r)) in configs.iter().zip(&blocks).enumerate() {
        forward_kinematics(model, &mut data, q, v).unwrap();
        check(
            "M",
            c,
            &row_major(crba(model, &mut data).unwrap()),
            r.get("M"),
            &mut worst,
        );
        check(
            "nle",
            c,
            nonlinear_effects(model, &mut data).unwrap().as_slice(),
            r.get("nle"),
            &mut worst,
        );
        check(
            "g",
            c,
            gravity(model, &mut data).unwrap().as_slice(),
            r.get("g"),
            &mut worst,
        );
        check(
            "Jcom",
            c,
            &row_major(com_jacobian(model, &mut data).unwrap()),
            r.get("Jcom"),
            &mut worst,
        );
        check(
            "com",
            c,
            com(model, &mut data).unwrap().as_slice(),
            r.get("com"),
            &mut worst,
        );
        check(
            "vcom",
            c,
            com_velocity(model, &mut data).unwrap().as_slice(),
            r.get("vcom"),
            &mut worst,
        );
        check(
            "Ag",
            c,
            &row_major(centroidal_momentum_matrix(model, &mut data).unwrap()),
            r.get("Ag"),
            &mut worst,
        );
        check(
            "hg",
            c,
            centroidal_momentum(model, &mut data).unwrap().as_slice(),
            r.get("hg"),
            &mut worst,
        );
        check(
            "dhg",
            c,
            centroidal_momentum_bias(model, &mut data)
                .unwrap()
                .as_slice(),
            r.get("dhg"),
            &mut worst,
        );
        for name in FRAMES {
            let id = model.frame_id(name).unwrap();
            let pose = frame_pose(model, &data, id).unwrap();
            check(
                &format!("pos_{name}"),
                c,
                pose.translation.vector.as_slice(),
                r.get(&format!("pos_{name}")),
                &mut worst,
            );
            check(
                &format!("rot_{name}"),
                c,
                &row_major(&DMatrix::from_column_slice(
                    3,
                    3,
                    pose.rotation.matrix().as_slice(),
                )),
                r.get(&format!("rot_{name}")),
                &mut worst,
            );
            for (key, rf) in [
                ("lwa", ReferenceFrame::LocalWorldAligned),
                ("local", ReferenceFrame::Local),
                ("world", ReferenceFrame::World),
            ] {
                frame_jacobian(model, &data, id, rf, &mut j).unwrap();
                check(
                    &format!("J_{key}_{name}"),
                    c,
                    &row_major(&j),
                    r.get(&format!("J_{key}_{name}")),
                    &mut worst,
                );
                let vel = frame_velocity(model, &data, id, rf).unwrap();
                check(
                    &format!("vel_{key}_{name}"),
                    c,
                    vel.as_slice(),
                    r.get(&format!("vel_{key}_{name}")),
                    &mut worst,
                );
                let jdv = frame_jdot_v(model, &data, id, rf).unwrap();
                check(
                    &format!("jdotv_{key}_{name}"),
                    c,
                    jdv.as_slice(),
                    r.get(&format!("jdotv_{key}_{name}")),
                    &mut worst,
                );
            }
        }
    }
    eprintln!("{n_configs} configurations: worst scaled error {worst:e}");
}

#[test]
fn walking_model_matches_pinocchio_at_120_random_states() {
    let urdf = locate_icub_urdf(None).unwrap();
    let model = with_contact_frames(Model::icub_walking(Some(&urdf)).unwrap());
    compare(&model, &urdf, &[], 120, 1);
}

#[test]
fn custom_joint_list_and_locked_positions_match_pinocchio() {
    let urdf = locate_icub_urdf(None).unwrap();
    // Different order, fewer joints (arms locked), non-zero locked positions.
    let joints: Vec<String> = [
        "r_ankle_roll",
        "r_ankle_pitch",
        "r_knee",
        "r_hip_yaw",
        "r_hip_roll",
        "r_hip_pitch",
        "l_hip_pitch",
        "l_hip_roll",
        "l_hip_yaw",
        "l_knee",
        "l_ankle_pitch",
        "l_ankle_roll",
        "torso_yaw",
        "torso_roll",
        "torso_pitch",
        "neck_pitch",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let locked = vec![
        ("l_elbow".to_string(), 0.8),
        ("r_shoulder_roll".to_string(), 0.4),
        ("l_shoulder_pitch".to_string(), -0.6),
        ("neck_yaw".to_string(), 0.3),
        ("r_wrist_prosup".to_string(), -0.5),
    ];
    let options = ReducedModelOptions {
        joints,
        locked_positions: locked.clone(),
        ..ReducedModelOptions::walking()
    };
    let model = with_contact_frames(Model::from_urdf_file(&urdf, &options).unwrap());
    assert_eq!(model.nv(), 6 + 16);
    compare(&model, &urdf, &locked, 30, 2);
}

/// A small tree with every supported joint type, non-aligned axes, fixed chains and massless
/// links; written to a temporary file so pinocchio reads the same text.
pub const MIXED_URDF: &str = r#"<?xml version="1.0"?>
<robot name="mixed">
  <link name="base"><inertial><origin xyz="0.01 0.02 -0.03" rpy="0.1 0.2 0.3"/><mass value="3.0"/>
    <inertia ixx="0.05" ixy="0.001" ixz="-0.002" iyy="0.04" iyz="0.003" izz="0.03"/></inertial></link>
  <link name="a"><inertial><origin xyz="0.1 0 0.05" rpy="0 0.4 0"/><mass value="1.2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.015"/></inertial></link>
  <link name="a_tip"><inertial><origin xyz="0 0.03 0" rpy="0 0 0"/><mass value="0.3"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="b"><inertial><origin xyz="0 0 -0.1" rpy="0 0 0"/><mass value="0.8"/>
    <inertia ixx="0.004" ixy="0.0002" ixz="0" iyy="0.005" iyz="0" izz="0.003"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.02 0 0" rpy="0.3 0 0"/><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.002"/></inertial></link>
  <link name="d"><inertial><origin xyz="0 0.05 0" rpy="0 0 0"/><mass value="0.4"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
  <link name="sensor"/>
  <link name="tool"/>
  <joint name="j_rev" type="revolute"><origin xyz="0.1 0.05 0.2" rpy="0.5 -0.2 1.0"/>
    <axis xyz="0.6 0 0.8"/><parent link="base"/><child link="a"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="5"/></joint>
  <joint name="j_fix" type="fixed"><origin xyz="0.2 0 0" rpy="0 0 0.7"/><parent link="a"/><child link="a_tip"/></joint>
  <joint name="j_pri" type="prismatic"><origin xyz="0 -0.1 0" rpy="0 0.3 0"/>
    <axis xyz="0 0.8 -0.6"/><parent link="a_tip"/><child link="b"/>
    <limit lower="-0.2" upper="0.2" effort="50" velocity="1"/></joint>
  <joint name="j_cont" type="continuous"><origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><parent link="b"/><child link="c"/></joint>
  <joint name="j_locked" type="revolute"><origin xyz="0 0.1 0" rpy="0.2 0 0"/>
    <axis xyz="1 0 0"/><parent link="base"/><child link="d"/>
    <limit lower="-1" upper="1" effort="10" velocity="5"/></joint>
  <joint name="j_sensor" type="fixed"><origin xyz="0 0 0.1" rpy="0 0 0"/><parent link="d"/><child link="sensor"/></joint>
  <joint name="j_tool" type="fixed"><origin xyz="0.05 0 -0.05" rpy="0.1 0.2 0.3"/><parent link="c"/><child link="tool"/></joint>
</robot>
"#;

#[test]
fn urdf_with_every_supported_joint_type_matches_pinocchio() {
    let path = std::env::temp_dir().join(format!("icub_model_mixed_{}.urdf", std::process::id()));
    std::fs::write(&path, MIXED_URDF).unwrap();
    let joints: Vec<String> = ["j_cont", "j_rev", "j_pri"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let locked = vec![("j_locked".to_string(), 0.4)];
    let options = ReducedModelOptions {
        joints,
        locked_positions: locked.clone(),
        ..ReducedModelOptions::walking()
    };
    let mut model = Model::from_urdf_file(&path, &options).unwrap();
    assert_eq!((model.nq(), model.nv(), model.n_bodies()), (10, 9, 4));
    // A rotated, offset frame on a fixed-joint link, and a frame on that added frame.
    let tool = model.frame_id("tool").unwrap();
    let tip = nalgebra::IsometryMatrix3::new(
        nalgebra::Vector3::new(0.03, -0.02, 0.07),
        nalgebra::Vector3::new(0.4, -0.3, 0.9),
    );
    let tip = model.add_frame("tool_tip", tool, tip).unwrap();
    model
        .add_frame(
            "tool_tip_side",
            tip,
            nalgebra::IsometryMatrix3::translation(0.0, 0.05, 0.0),
        )
        .unwrap();
    // compare() looks these frames up: map them onto this model's links.
    let mut rng = Rng::new(3);
    let configs: Vec<(DVector<f64>, DVector<f64>)> = (0..50)
        .map(|_| (random_q(&model, &mut rng), random_v(&model, &mut rng)))
        .collect();
    let frames = ["tool", "sensor", "base", "b", "tool_tip", "tool_tip_side"];
    let req = request_with_frames(
        &path,
        model.joint_names(),
        &locked,
        &frames,
        &configs,
        &added_frames(&model),
    );
    let (header, blocks) = parse_blocks(&run_script("pinocchio_reference.py", &req));
    let _ = std::fs::remove_file(&path);
    let mut worst = 0.0;
    check(
        "total_mass",
        0,
        &[model.total_mass()],
        header.get("total_mass"),
        &mut worst,
    );
    let mut data = Data::new(&model);
    let mut j = DMatrix::zeros(6, model.nv());
    for (c, ((q, v), r)) in configs.iter().zip(&blocks).enumerate() {
        forward_kinematics(&model, &mut data, q, v).unwrap();
        check(
            "M",
            c,
            &row_major(crba(&model, &mut data).unwrap()),
            r.get("M"),
            &mut worst,
        );
        check(
            "nle",
            c,
            nonlinear_effects(&model, &mut data).unwrap().as_slice(),
            r.get("nle"),
            &mut worst,
        );
        check(
            "Jcom",
            c,
            &row_major(com_jacobian(&model, &mut data).unwrap()),
            r.get("Jcom"),
            &mut worst,
        );
        check(
            "Ag",
            c,
            &row_major(centroidal_momentum_matrix(&model, &mut data).unwrap()),
            r.get("Ag"),
            &mut worst,
        );
        for name in frames {
            let id = model.frame_id(name).unwrap();
            frame_jacobian(&model, &data, id, ReferenceFrame::LocalWorldAligned, &mut j).unwrap();
            check(
                &format!("J_lwa_{name}"),
                c,
                &row_major(&j),
                r.get(&format!("J_lwa_{name}")),
                &mut worst,
            );
            let jdv = frame_jdot_v(&model, &data, id, ReferenceFrame::LocalWorldAligned).unwrap();
            check(
                &format!("jdotv_lwa_{name}"),
                c,
                jdv.as_slice(),
                r.get(&format!("jdotv_lwa_{name}")),
                &mut worst,
            );
        }
    }
    eprintln!("mixed URDF: worst scaled error {worst:e}");
}
