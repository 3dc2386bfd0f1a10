//! Library-level physics tests of the MuJoCo iCub (no LCM).
#![allow(clippy::field_reassign_with_default)]

use icub_dynamics::{Disturbance, SimConfig, Simulator};
use robot_description::{ContactGeometry, RobotDescription};

/// The contact geometry the controller uses (robot_description, from the same URDF).
fn contact() -> ContactGeometry {
    RobotDescription::load(None)
        .expect("make venv installs icub-models")
        .contact()
        .clone()
}

/// Joint-space PD about a posture (kp 200, kd 2 as in anchor-parameters.md).
fn pd(sim: &Simulator, q_ref: &[f64], out: &mut [f64]) {
    let s = sim.state();
    for i in 0..out.len() {
        out[i] = 200.0 * (q_ref[i] - s.joint_positions[i]) - 2.0 * s.joint_velocities[i];
    }
}

fn lowest_sole_corner(sim: &Simulator) -> f64 {
    // The support rectangle's corners on the contact plane (z = -0.0105 m in the sole frame).
    let c = contact();
    let mut z = f64::INFINITY;
    for side in 0..2 {
        let (p, r) = sim.sole_pose(side);
        let s = &c.soles[side].support;
        for (x, y) in [
            (s.x[0], s.y[0]),
            (s.x[0], s.y[1]),
            (s.x[1], s.y[0]),
            (s.x[1], s.y[1]),
        ] {
            let l = [x, y, c.contact_z];
            z = z.min(p[2] + r[6] * l[0] + r[7] * l[1] + r[8] * l[2]);
        }
    }
    z
}

#[test]
fn reset_puts_both_soles_flat_on_the_ground() {
    let sim = Simulator::new(&SimConfig::default()).unwrap();
    for side in 0..2 {
        let (p, r) = sim.sole_pose(side);
        // sole z axis vertical
        assert!((r[8] - 1.0).abs() < 1e-9, "sole {side} not level: {r:?}");
        // sole frame 10.5 mm above the ground
        let h = contact().sole_to_contact();
        assert!(
            (p[2] - h).abs() < 1e-9,
            "sole {side} height {} vs {h}",
            p[2]
        );
    }
    assert!(lowest_sole_corner(&sim).abs() < 1e-9);
    assert!(
        (sim.total_mass() - 33.06).abs() < 0.01,
        "mass {}",
        sim.total_mass()
    );
}

#[test]
fn stands_5s_on_pd_weight_on_soles_no_slip_no_sink() {
    let mut sim = Simulator::new(&SimConfig::default()).unwrap();
    let q0 = sim.initial_posture().to_vec();
    let weight = sim.total_mass() * icub_dynamics::parameters::physics::GRAVITY;
    let (p_l0, _) = sim.sole_pose(0);
    let (p_r0, _) = sim.sole_pose(1);
    let mut tau = vec![0.0; q0.len()];
    let mut max_slide: f64 = 0.0;
    let mut max_sink: f64 = 0.0;
    for _ in 0..5000 {
        pd(&sim, &q0, &mut tau);
        sim.step(&tau).unwrap();
        let (p_l, _) = sim.sole_pose(0);
        let (p_r, _) = sim.sole_pose(1);
        for (a, b) in [(p_l, p_l0), (p_r, p_r0)] {
            max_slide = max_slide.max(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt());
        }
        max_sink = max_sink.max(-lowest_sole_corner(&sim));
        assert!(
            !sim.fall_status().fallen,
            "fell: {}",
            sim.fall_status().reason
        );
    }
    let s = sim.state();
    let fz = s.left_sole.force[2] + s.right_sole.force[2];
    eprintln!("fz sum {fz} weight {weight} slide {max_slide} sink {max_sink}");
    assert!(s.left_sole.in_contact && s.right_sole.in_contact);
    assert!(
        (fz - weight).abs() < 0.01 * weight,
        "normal forces {fz} N vs weight {weight} N"
    );
    assert!(max_slide < 1e-3, "feet slid {max_slide} m");
    assert!(max_sink < 1e-3, "feet sank {max_sink} m");
    // Centres of pressure from the sole wrenches (contact plane z = -0.0105 m in the sole
    // frame): inside each sole box, and their weighted mean (the ZMP) under the CoM.
    let c = contact();
    let h = c.contact_z;
    let mut zmp = [0.0; 2];
    for (side, w) in [(0usize, s.left_sole), (1, s.right_sole)] {
        let x = (h * w.force[0] - w.torque[1]) / w.force[2];
        let y = (w.torque[0] + h * w.force[1]) / w.force[2];
        let sup = &c.soles[side].support;
        assert!(x > sup.x[0] && x < sup.x[1], "side {side}: cop x {x}");
        assert!(y > sup.y[0] && y < sup.y[1], "side {side}: cop y {y}");
        let (p, r) = sim.sole_pose(side);
        let cop_w = [
            p[0] + r[0] * x + r[1] * y + r[2] * h,
            p[1] + r[3] * x + r[4] * y + r[5] * h,
        ];
        zmp[0] += cop_w[0] * w.force[2] / fz;
        zmp[1] += cop_w[1] * w.force[2] / fz;
    }
    let com = sim.com();
    eprintln!("zmp {zmp:?} com {com:?}");
    assert!(
        (zmp[0] - com[0]).abs() < 2e-3 && (zmp[1] - com[1]).abs() < 2e-3,
        "zmp {zmp:?} vs com {com:?}"
    );
    // IMU at rest: proper acceleration ~ +g along the world vertical.
    let a = s.imu.linear_acceleration;
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    assert!(
        (norm - icub_dynamics::parameters::physics::GRAVITY).abs() < 0.1,
        "imu {a:?}"
    );
}

#[test]
fn impulse_equals_momentum_change_without_gravity() {
    let mut cfg = SimConfig::default();
    cfg.model.gravity = [0.0, 0.0, 0.0];
    cfg.disturbances = vec![Disturbance {
        link: "root_link".into(),
        force: [50.0, -30.0, 20.0],
        torque: [0.0, 0.0, 0.0],
        start_time: 0.05,
        duration: 0.1,
    }];
    let mut sim = Simulator::new(&cfg).unwrap();
    // In the air: no contact.
    sim.set_base_offset_and_velocity([0.0, 0.0, 1.0], [0.0; 3])
        .unwrap();
    let q0 = sim.initial_posture().to_vec();
    let mut tau = vec![0.0; q0.len()];
    let p0 = sim.linear_momentum().unwrap();
    let mut impulse = [0.0; 3];
    for _ in 0..300 {
        let f = sim.active_disturbance_force();
        for k in 0..3 {
            impulse[k] += f[k] * sim.timestep();
        }
        pd(&sim, &q0, &mut tau);
        sim.step(&tau).unwrap();
        assert_eq!(sim.mujoco().ncon(), 0);
    }
    let p1 = sim.linear_momentum().unwrap();
    let expected = [5.0, -3.0, 2.0];
    for k in 0..3 {
        assert!(
            (impulse[k] - expected[k]).abs() < 1e-9,
            "scheduled impulse {impulse:?}"
        );
        let dp = p1[k] - p0[k];
        assert!(
            (dp - expected[k]).abs() <= 0.005 * expected[k].abs(),
            "axis {k}: dp {dp} vs impulse {}",
            expected[k]
        );
    }
}

#[test]
fn strong_push_makes_pd_robot_fall() {
    let mut cfg = SimConfig::default();
    cfg.disturbances = vec![Disturbance {
        link: "root_link".into(),
        force: [0.0, 400.0, 0.0],
        torque: [0.0; 3],
        start_time: 0.2,
        duration: 0.1,
    }];
    let mut sim = Simulator::new(&cfg).unwrap();
    let q0 = sim.initial_posture().to_vec();
    let mut tau = vec![0.0; q0.len()];
    let mut fell_at = None;
    for k in 0..3000 {
        pd(&sim, &q0, &mut tau);
        sim.step(&tau).unwrap();
        if sim.fall_status().fallen {
            fell_at = Some(k);
            break;
        }
    }
    assert!(
        fell_at.is_some(),
        "a 40 N s push did not topple the PD robot"
    );
    assert!(!sim.fall_status().reason.is_empty());
    eprintln!("fell at tick {fell_at:?}: {}", sim.fall_status().reason);
}

#[test]
fn deterministic_given_same_commands() {
    let run = || {
        let mut sim = Simulator::new(&SimConfig::default()).unwrap();
        let q0 = sim.initial_posture().to_vec();
        let mut tau = vec![0.0; q0.len()];
        let mut trace = Vec::new();
        for k in 0..500 {
            pd(&sim, &q0, &mut tau);
            tau[0] += (k as f64 * 0.01).sin();
            sim.step(&tau).unwrap();
            let s = sim.state();
            trace.extend(s.joint_positions.iter().map(|v| v.to_bits()));
            trace.extend(s.left_sole.force.iter().map(|v| v.to_bits()));
        }
        trace
    };
    assert_eq!(run(), run());
}

#[test]
fn bad_inputs_are_named() {
    let mut sim = Simulator::new(&SimConfig::default()).unwrap();
    let mut tau = vec![0.0; 23];
    tau[14] = f64::NAN;
    let err = sim.step(&tau).unwrap_err().to_string();
    assert!(err.contains("l_knee"), "{err}");
    assert_eq!(sim.state().tick, 0);
    let err = sim
        .add_disturbance(&Disturbance {
            link: "pelvis_x".into(),
            force: [1.0; 3],
            torque: [0.0; 3],
            start_time: 0.0,
            duration: 0.1,
        })
        .unwrap_err()
        .to_string();
    assert!(err.contains("pelvis_x"), "{err}");
    let mut cfg = SimConfig::default();
    cfg.model.urdf = Some("/nonexistent/model.urdf".into());
    let err = Simulator::new(&cfg).err().unwrap().to_string();
    assert!(err.contains("/nonexistent/model.urdf"), "{err}");
}

#[test]
fn fall_is_detected_by_non_sole_ground_contact() {
    let mut cfg = SimConfig::default();
    cfg.fall_height = 0.0; // only the contact criterion can fire
    cfg.disturbances = vec![Disturbance {
        link: "root_link".into(),
        force: [0.0, 400.0, 0.0],
        torque: [0.0; 3],
        start_time: 0.2,
        duration: 0.1,
    }];
    let mut sim = Simulator::new(&cfg).unwrap();
    let q0 = sim.initial_posture().to_vec();
    let mut tau = vec![0.0; q0.len()];
    for _ in 0..4000 {
        pd(&sim, &q0, &mut tau);
        sim.step(&tau).unwrap();
        if sim.fall_status().fallen {
            break;
        }
    }
    let f = sim.fall_status();
    assert!(f.fallen && f.reason.contains("touches the ground"), "{f:?}");
    eprintln!("{}", f.reason);
}

#[test]
fn disturbances_are_bounded_and_expired_ones_pruned() {
    use icub_dynamics::sim::MAX_ACTIVE_DISTURBANCES;
    let mut sim = Simulator::new(&SimConfig::default()).unwrap();
    sim.reset(None).unwrap();
    let push = |f: [f64; 3], start: f64, duration: f64| Disturbance {
        link: "root_link".into(),
        force: f,
        torque: [0.0; 3],
        start_time: start,
        duration,
    };
    for (d, what) in [
        (push([1e5, 0.0, 0.0], 0.0, 0.1), "force"),
        (push([0.0; 3], 0.0, 1e300), "duration"),
        (push([0.0; 3], 1e300, 0.1), "start"),
        (push([0.0; 3], 0.0, -1.0), "duration"),
    ] {
        let e = sim.add_disturbance(&d).unwrap_err().to_string();
        assert!(e.contains(what) && e.contains("root_link"), "{e}");
    }
    assert_eq!(sim.active_disturbances(), 0, "rejected ones change nothing");
    for _ in 0..MAX_ACTIVE_DISTURBANCES {
        sim.add_disturbance(&push([1.0, 0.0, 0.0], 0.0, 0.002))
            .unwrap();
    }
    let e = sim
        .add_disturbance(&push([1.0, 0.0, 0.0], 0.0, 0.002))
        .unwrap_err()
        .to_string();
    assert!(e.contains("16"), "{e}");
    let zero = vec![0.0; sim.joint_names().len()];
    sim.step(&zero).unwrap();
    assert_eq!(sim.active_disturbances(), MAX_ACTIVE_DISTURBANCES);
    sim.step(&zero).unwrap();
    assert_eq!(
        sim.active_disturbances(),
        0,
        "expired after 2 steps: pruned"
    );
    sim.add_disturbance(&push([1.0, 0.0, 0.0], 0.0, 0.1))
        .unwrap();
}
