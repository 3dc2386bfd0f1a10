//! Whole-walk checks of the ZMP / DCM / CoM plan (straight and circular).
mod common;
use common::*;
use nalgebra::Vector2;
use walking_trajectory::dcm::SegmentKind;
use walking_trajectory::Advanceable;
use walking_trajectory::{PathShape, TurnDirection, WalkingPlanner, WalkingPlannerParameters};

fn planner(path: PathShape) -> WalkingPlanner {
    let mut p = WalkingPlanner::initialise(WalkingPlannerParameters::default()).unwrap();
    p.start_walking(0.0, &initial_state(), &path).unwrap();
    p
}

fn paths() -> [PathShape; 3] {
    [
        PathShape::Straight,
        PathShape::Circular {
            radius: 1.0,
            direction: TurnDirection::Left,
        },
        PathShape::Circular {
            radius: 0.8,
            direction: TurnDirection::Right,
        },
    ]
}

#[test]
fn zmp_boundary_conditions_heel_to_toe() {
    for path in paths() {
        let p = planner(path);
        let zmp = p.parameters().zmp;
        let c = p.contacts();
        for s in &p.dcm_plan().segments {
            if let SegmentKind::SingleSupport { step } = s.kind {
                let heel = zmp.p_W_heel(&c[step]);
                let toe = zmp.p_W_toe(&c[step]);
                assert!((s.zmp(0.0).0 - heel).norm() < 1e-12, "r(0) = r1");
                assert!((s.zmp(s.duration).0 - toe).norm() < 1e-12, "r(T) = r2");
                // heel behind, toe in front of the sole origin, in the stance yaw frame
                let rel = c[step].rotation().inverse() * (heel - c[step].p_W);
                assert!(rel.x < 0.0);
                // the ZMP moves monotonically from heel to toe
                let mut last = -1.0;
                for i in 0..=50 {
                    let r = s.zmp(s.duration * i as f64 / 50.0).0;
                    let prog = (r - heel).dot(&(toe - heel)) / (toe - heel).norm_squared();
                    assert!(prog >= last - 1e-12 && prog <= 1.0 + 1e-12);
                    last = prog;
                }
            }
        }
    }
}

#[test]
fn dcm_ode_residual_on_dense_grid_and_rk4_per_segment() {
    for path in paths() {
        let p = planner(path);
        let plan = p.dcm_plan();
        let b = plan.b;
        let t_end = plan.segments.last().unwrap().t0 + 3.0;
        let n = (t_end / 1e-3) as usize;
        let mut worst: f64 = 0.0;
        for i in 0..=n {
            let s = plan.evaluate(i as f64 * 1e-3);
            worst = worst.max((s.v_W_dcm - (s.p_W_dcm - s.p_W_zmp) / b).norm());
            // CoM ODE ẋ = (ξ − x)/b
            worst = worst.max((s.v_W_com - (s.p_W_dcm - s.p_W_com) / b).norm());
        }
        assert!(worst <= 1e-9, "analytic residual {worst}");
        // finite differences of the evaluated DCM against (1)
        for i in 1..n {
            let t = i as f64 * 1e-3 + 3e-4;
            let h = 1e-5;
            let (a, c) = (plan.evaluate(t - h), plan.evaluate(t + h));
            if a.segment != c.segment {
                continue;
            }
            let fd = (c.p_W_dcm - a.p_W_dcm) / (2.0 * h);
            let s = plan.evaluate(t);
            assert!(
                (fd - (s.p_W_dcm - s.p_W_zmp) / b).norm() < 1e-6,
                "fd residual at {t}"
            );
        }
        // independent RK4 propagation of (1) through each finite segment
        for s in plan.segments.iter().filter(|s| s.duration.is_finite()) {
            let xi_end = rk4_dcm(s.dcm(0.0).0, b, s.duration, 4000, |tau| s.zmp(tau).0);
            assert!((xi_end - s.dcm(s.duration).0).norm() < 1e-9, "{:?}", s.kind);
        }
    }
}

#[test]
fn continuity_at_every_boundary() {
    for path in paths() {
        let p = planner(path);
        let segs = &p.dcm_plan().segments;
        for w in segs.windows(2) {
            let (a, c) = (&w[0], &w[1]);
            assert!((a.t_end() - c.t0).abs() < 1e-12);
            let (ta, tc) = (a.duration, 0.0);
            assert!(
                (a.dcm(ta).0 - c.dcm(tc).0).norm() < 1e-9,
                "DCM {:?}->{:?}",
                a.kind,
                c.kind
            );
            assert!((a.dcm(ta).1 - c.dcm(tc).1).norm() < 1e-9, "DCM rate");
            assert!((a.zmp(ta).0 - c.zmp(tc).0).norm() < 1e-9, "ZMP");
            assert!(
                (a.zmp(ta).1 - c.zmp(tc).1).norm() < 1e-8,
                "ZMP rate (C1 nominal)"
            );
            assert!((a.com(ta).0 - c.com(tc).0).norm() < 1e-9, "CoM");
            assert!((a.com(ta).1 - c.com(tc).1).norm() < 1e-9, "CoM velocity");
        }
    }
}

#[test]
fn starts_at_rest_and_com_converges_to_final_rest_point() {
    for path in paths() {
        let p = planner(path);
        let plan = p.dcm_plan();
        let x0 = initial_state().p_W_com.xy();
        let s0 = plan.evaluate(0.0);
        assert!((s0.p_W_dcm - x0).norm() < 1e-10 && (s0.p_W_com - x0).norm() < 1e-12);
        assert!(s0.v_W_com.norm() < 1e-9 && s0.v_W_dcm.norm() < 1e-9);
        let c = p.contacts();
        let rf = 0.5 * (c[c.len() - 1].p_W + c[c.len() - 2].p_W);
        let t_hold = plan.segments.last().unwrap().t0;
        let s = plan.evaluate(t_hold);
        assert!((s.p_W_dcm - rf).norm() < 1e-12 && s.v_W_dcm.norm() < 1e-12);
        let late = plan.evaluate(t_hold + 6.0);
        assert!(
            (late.p_W_com - rf).norm() < 1e-9 && late.v_W_com.norm() < 1e-9,
            "{}",
            (late.p_W_com - rf).norm()
        );
        assert!(late.p_W_com.iter().all(|v| v.is_finite()));
        // the walk goes somewhere
        assert!((rf - x0).norm() > 0.3);
    }
}

#[test]
fn zmp_stays_near_the_feet() {
    // ZMP within 12 cm of some contact of the walk at every instant (no wild excursions
    // of the initial quartic or the Hermite transfers).
    for path in paths() {
        let p = planner(path);
        let c = p.contacts();
        let plan = p.dcm_plan();
        let t_end = plan.segments.last().unwrap().t0;
        let mut t = 0.0;
        while t < t_end {
            let r = plan.evaluate(t).p_W_zmp;
            let d = c
                .iter()
                .map(|f| (f.p_W - r).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(d < 0.12, "t = {t}: ZMP {r:?} is {d} from every foot");
            t += 0.01;
        }
        let _ = Vector2::<f64>::zeros();
    }
}
