//! Whole-body QPs recorded in closed-loop walks with pushes (straight and circle, with and without
//! adaptation, 50 and 90 N), replayed against the current code.
//! `WBC_RECORD=PATH cargo test --release -p walking_controller --test wbc_recorded record -- --ignored`
//! writes the inputs and torques of every 5th tick; `WBC_RECORD=PATH … replay -- --ignored` solves
//! them again and reports the largest torque difference.
mod common;

use common::wbc_record::{push_record, read_f64, write_f64, Reader};
use common::{pushed_walk, ClosedLoop};
use walking_control::{Advanceable, WbcInputs, WbcStatus, WholeBodyQp};
use walking_controller::ControllerConfig;

fn record_path() -> std::path::PathBuf {
    std::env::var_os("WBC_RECORD")
        .map(Into::into)
        .unwrap_or_else(|| "../../target/wbc-recorded/reference.bin".into())
}

const SCENARIOS: [(bool, bool, f64); 5] = [
    (false, true, 50.0),
    (false, false, 50.0),
    (true, true, 50.0),
    (false, true, 90.0),
    (true, false, 70.0),
];

#[test]
#[ignore]
fn record() {
    let mut data = Vec::new();
    let mut count = 0;
    for (circle, adaptation, force) in SCENARIOS {
        pushed_walk(circle, adaptation, force, |cl, k| {
            if k % 5 == 0 {
                let w = cl.ctrl.wbc();
                push_record(&mut data, w.inputs(), w.output());
                count += 1;
            }
        });
    }
    write_f64(&record_path(), &data);
    eprintln!("recorded {count} QPs into {}", record_path().display());
}

/// Both solvers on every recorded QP: torque difference and objective gap.
#[test]
#[ignore]
fn compare_solvers() {
    let data = read_f64(&record_path());
    let params = ClosedLoop::new(&ControllerConfig::default())
        .ctrl
        .wbc()
        .parameters()
        .clone();
    let n = params.num_joints();
    let mut reader = Reader::new(&data);
    let mut inputs = WbcInputs::zeros(n);
    let mut a = WholeBodyQp::initialise(params.clone()).unwrap();
    let mut pc = params.clone();
    pc.solver = walking_control::WbcSolver::Clarabel;
    pc.solver_tolerance = std::env::var("TOL")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1e-10);
    pc.solver_max_iterations = 200;
    let mut c = WholeBodyQp::initialise(pc).unwrap();
    let mut k = 0;
    let (mut above, mut worst_rel) = (0, f64::NEG_INFINITY);
    let mut worst = (0.0_f64, 0usize, 0.0, 0.0, 0.0, 0.0);
    while reader.next_into(&mut inputs).is_some() {
        a.input_mut().clone_from(&inputs);
        c.input_mut().clone_from(&inputs);
        a.advance().unwrap();
        c.advance().unwrap();
        let (sa, sc) = (a.output().status, c.output().status);
        if sa != WbcStatus::Solved || sc != WbcStatus::Solved {
            eprintln!(
                "{k}: active set {sa:?} {:?}, clarabel {sc:?} {:?}",
                a.output().fault,
                c.output().fault
            );
            k += 1;
            continue;
        }
        let d = (&a.output().joint_torques - &c.output().joint_torques).amax();
        if d > 1e-6 {
            above += 1;
            let rel = (a.objective() - c.objective()) / c.objective().abs().max(1.0);
            worst_rel = worst_rel.max(rel);
        }
        if d > worst.0 {
            worst = (
                d,
                k,
                a.objective(),
                c.objective(),
                a.constraint_violation(),
                c.constraint_violation(),
            );
        }
        k += 1;
    }
    eprintln!("{above} QPs differ by > 1e-6 N·m; there the active-set objective is worse by at most {worst_rel:.3e} (relative)");
    eprintln!("{k} QPs: worst torque diff {:.3e} at {} (objective active set {:.12e} clarabel {:.12e}, violation {:.2e} {:.2e})", worst.0, worst.1, worst.2, worst.3, worst.4, worst.5);
}

#[test]
#[ignore]
fn replay() {
    let data = read_f64(&record_path());
    let params = ClosedLoop::new(&ControllerConfig::default())
        .ctrl
        .wbc()
        .parameters()
        .clone();
    let n = params.num_joints();
    let mut reader = Reader::new(&data);
    let mut inputs = WbcInputs::zeros(n);
    let (mut count, mut worst, mut fallbacks) = (0, 0.0_f64, 0);
    while let Some((status, tau)) = reader.next_into(&mut inputs) {
        // a fresh QP per record: no fallback history (the QP itself keeps no state between ticks)
        let mut qp = WholeBodyQp::initialise(params.clone()).unwrap();
        qp.input_mut().clone_from(&inputs);
        qp.advance().unwrap();
        let solved = qp.output().status == WbcStatus::Solved;
        assert_eq!(solved, status == 1.0, "record {count}: status differs");
        if solved {
            worst = worst.max((&qp.output().joint_torques - &tau).amax());
        } else {
            fallbacks += 1;
        }
        count += 1;
    }
    eprintln!(
        "replayed {count} QPs ({fallbacks} fallbacks): largest torque difference {worst:.3e} N·m"
    );
    assert!(worst < 1e-9, "largest torque difference {worst:e} N·m");
}

/// Agreement of the active-set solver with clarabel (the reference) on one QP pair with the
/// same inputs: both fall back, or both solve and the torques agree to 1e-6 N·m or the active-set
/// objective is no worse than clarabel's by 1e-8 (relative) at a feasible point. Where clarabel's
/// own point violates the constraints (> 1e-10) while the active set's does not (≤ 1e-12), clarabel's
/// objective may lie below the feasible optimum: such a QP counts as `reference_inexact` if the
/// active-set objective is within 1e-7 (relative) of clarabel's, and at most 1 in 1,000 may be.
#[derive(Debug, Default)]
struct Agreement {
    qps: usize,
    both_fallback: usize,
    torque_equal: usize,
    objective_no_worse: usize,
    torque_rows_active: usize,
    /// clarabel failed (e.g. insufficient progress) where the active set solved feasibly.
    reference_failed: usize,
    /// clarabel's point infeasible by > 1e-10, the active set's feasible, objectives within 1e-7.
    reference_inexact: usize,
    failures: Vec<String>,
}

impl Agreement {
    fn check(&mut self, what: &str, a: &WholeBodyQp, c: &WholeBodyQp) {
        self.qps += 1;
        let (sa, sc) = (a.output().status, c.output().status);
        match (sa, sc) {
            (WbcStatus::Fallback, WbcStatus::Fallback) => self.both_fallback += 1,
            (WbcStatus::Solved, WbcStatus::Solved) => {
                self.torque_rows_active += usize::from(a.output().torque_rows_used);
                let d = (&a.output().joint_torques - &c.output().joint_torques).amax();
                let (fa, fc) = (a.objective(), c.objective());
                if d <= 1e-6 {
                    self.torque_equal += 1;
                } else if fa <= fc + 1e-8 * fc.abs().max(1.0) && a.constraint_violation() <= 1e-8 {
                    self.objective_no_worse += 1;
                } else if a.constraint_violation() <= 1e-12
                    && c.constraint_violation() > 1e-10
                    && fa <= fc + 1e-7 * fc.abs().max(1.0)
                {
                    self.reference_inexact += 1;
                } else {
                    self.failures.push(format!(
                        "{what}: torques differ by {d:e}, objective {fa:e} vs {fc:e}, violation {:e} vs {:e}",
                        a.constraint_violation(),
                        c.constraint_violation()
                    ));
                }
            }
            (WbcStatus::Solved, WbcStatus::Fallback) if a.constraint_violation() <= 1e-8 => {
                self.reference_failed += 1
            }
            _ => self.failures.push(format!(
                "{what}: active set {sa:?} {:?}, clarabel {sc:?} {:?}",
                a.output().fault,
                c.output().fault
            )),
        }
    }
}

/// A QP pair (active set, clarabel) with the given parameters. The clarabel reference runs at
/// tolerance 1e-9 (100 iterations): at the shipped 1e-7 its solutions violate constraints by up
/// to ~4e-7 on some QPs, which lowers its objective below the exact optimum by ~1e-8 relative.
fn pair(mut p: walking_control::WbcParameters) -> (WholeBodyQp, WholeBodyQp) {
    p.solver = walking_control::WbcSolver::ActiveSet;
    let a = WholeBodyQp::initialise(p.clone()).unwrap();
    p.solver = walking_control::WbcSolver::Clarabel;
    p.solver_tolerance = 1e-9;
    p.solver_max_iterations = 100;
    (a, WholeBodyQp::initialise(p).unwrap())
}

fn solve_pair(qp: &mut (WholeBodyQp, WholeBodyQp), inputs: &WbcInputs) {
    qp.0.input_mut().clone_from(inputs);
    qp.1.input_mut().clone_from(inputs);
    qp.0.advance().unwrap();
    qp.1.advance().unwrap();
}

/// ≥ 10,000 QPs from two pushed walks (50 N with adaptation: walks on; 50 N without: falls):
/// every tick as the controller solved it, and every 5th tick four variants: torque limits at
/// 30 % (active torque rows), both feet in flight (degenerate: no contact), an infeasible one
/// (contact accelerations of 1e5 m/s² that bounded forces and torques cannot produce) and a
/// rank-deficient one (a zero contact Jacobian).
#[test]
fn active_set_agrees_with_clarabel_on_pushed_walks() {
    let params = ClosedLoop::new(&ControllerConfig::default())
        .ctrl
        .wbc()
        .parameters()
        .clone();
    assert_eq!(params.solver, walking_control::WbcSolver::ActiveSet);
    let mut weak = params.clone();
    weak.torque_limits.iter_mut().for_each(|t| *t *= 0.3);
    let mut reference = pair(params.clone()).1;
    let mut limited = pair(weak);
    let mut flight = pair(params.clone());
    let mut infeasible = pair(params.clone());
    let mut singular = pair(params);
    let mut agreement = Agreement::default();
    let mut infeasible_detected = 0;
    for (circle, adaptation, force) in [(false, true, 50.0), (false, false, 50.0)] {
        pushed_walk(circle, adaptation, force, |cl, k| {
            let w = cl.ctrl.wbc();
            reference.input_mut().clone_from(w.inputs());
            reference.advance().unwrap();
            agreement.check(&format!("tick {k}"), w, &reference);
            if k % 5 != 0 {
                return;
            }
            let mut inp = w.inputs().clone();
            solve_pair(&mut limited, &inp);
            agreement.check(&format!("tick {k} torque-limited"), &limited.0, &limited.1);
            for f in inp.feet.iter_mut() {
                f.contact_weight = 0.0;
            }
            solve_pair(&mut flight, &inp);
            agreement.check(&format!("tick {k} flight"), &flight.0, &flight.1);
            let mut inp = w.inputs().clone();
            for f in inp.feet.iter_mut() {
                f.contact_weight = 1.0;
                f.bias_acceleration = nalgebra::Vector6::repeat(1e5);
            }
            solve_pair(&mut infeasible, &inp);
            agreement.check(
                &format!("tick {k} infeasible"),
                &infeasible.0,
                &infeasible.1,
            );
            infeasible_detected += usize::from(infeasible.0.output().status == WbcStatus::Fallback);
            let mut inp = w.inputs().clone();
            inp.feet[0].contact_weight = 1.0;
            inp.feet[0].jacobian.fill(0.0);
            solve_pair(&mut singular, &inp);
            agreement.check(&format!("tick {k} singular"), &singular.0, &singular.1);
        });
    }
    eprintln!("{agreement:?}");
    eprintln!("infeasible variants detected by the active set: {infeasible_detected}");
    assert!(agreement.qps >= 10_000, "{} QPs", agreement.qps);
    assert!(agreement.torque_rows_active > 100, "{agreement:?}");
    assert!(agreement.both_fallback > 1000, "{agreement:?}");
    assert!(
        agreement.failures.is_empty(),
        "{} disagreements, first: {:?}",
        agreement.failures.len(),
        &agreement.failures[..agreement.failures.len().min(5)]
    );
    assert!(
        agreement.reference_inexact * 1000 <= agreement.qps,
        "{agreement:?}"
    );
    assert!(
        agreement.reference_failed * 1000 <= agreement.qps,
        "{agreement:?}"
    );
}
