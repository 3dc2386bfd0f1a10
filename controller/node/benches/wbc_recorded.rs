//! Whole-body QP solve time on QPs recorded from pushed walks (straight and circle, 50 N lateral
//! push at step 4, with adaptation; every 3rd tick): double support, single support, contact
//! switches (a contact weight strictly between 0 and 1), and the same QPs with torque limits at
//! 30 % (torque-limit rows active). Both solvers in the same run: the active set (default) and
//! clarabel (the old path). Prints median and p99 per class (and the solver iterations: active-set
//! changes, or interior-point iterations), and for the active set the median and p99 of the least
//! of three identical passes per QP (drops preemptions on a loaded machine); criterion times one
//! pass.
//! `cargo bench -p walking_controller --bench wbc_recorded`
#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Instant;

use criterion::Criterion;
use walking_control::{Advanceable, WbcInputs, WbcParameters, WbcSolver, WholeBodyQp};
use walking_controller::ControllerConfig;

fn class(i: &WbcInputs) -> usize {
    let w = [i.feet[0].contact_weight, i.feet[1].contact_weight];
    if w.iter().any(|&c| c > 1e-4 && c < 1.0 - 1e-9) {
        2 // contact switch
    } else if w.iter().all(|&c| c >= 1.0 - 1e-9) {
        0 // double support
    } else {
        1 // single support
    }
}

const CLASSES: [&str; 4] = [
    "double support",
    "single support",
    "contact switch",
    "torque limits 30 %",
];

fn q(s: &mut [f64], p: f64) -> f64 {
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * p).round() as usize]
}

/// Times `advance` on every recorded QP in order (the active set warm-starts from the previous).
fn time_all(
    params: &WbcParameters,
    recorded: &[WbcInputs],
    samples: &mut [Vec<f64>; 4],
    iterations: &mut [Vec<f64>; 4],
    limited: bool,
) {
    let mut qp = WholeBodyQp::initialise(params.clone()).unwrap();
    for inp in recorded {
        qp.input_mut().clone_from(inp);
        let t = Instant::now();
        qp.advance().unwrap();
        let us = t.elapsed().as_secs_f64() * 1e6;
        black_box(qp.output().joint_torques[0]);
        let k = if limited { 3 } else { class(inp) };
        samples[k].push(us);
        iterations[k].push(f64::from(qp.output().solver_iterations));
    }
}

fn main() {
    let mut recorded = Vec::new();
    for circle in [false, true] {
        common::pushed_walk(circle, true, 50.0, |cl, k| {
            if k % 3 == 0 {
                recorded.push(cl.ctrl.wbc().inputs().clone());
            }
        });
    }
    let base = common::ClosedLoop::new(&ControllerConfig::default())
        .ctrl
        .wbc()
        .parameters()
        .clone();
    let mut results = Vec::new();
    let mut best: [Vec<f64>; 4] = Default::default();
    for solver in [WbcSolver::ActiveSet, WbcSolver::Clarabel] {
        let mut p = base.clone();
        p.solver = solver;
        let mut weak = p.clone();
        weak.torque_limits.iter_mut().for_each(|t| *t *= 0.3);
        let mut samples: [Vec<f64>; 4] = Default::default();
        let mut iterations: [Vec<f64>; 4] = Default::default();
        time_all(&p, &recorded, &mut samples, &mut iterations, false);
        time_all(&weak, &recorded, &mut samples, &mut iterations, true);
        if solver == WbcSolver::ActiveSet {
            // Two more identical passes (same order, so the same warm starts): per QP the least
            // of the three times, which drops the preemptions of a loaded machine.
            for _ in 0..2 {
                let mut again: [Vec<f64>; 4] = Default::default();
                let mut it: [Vec<f64>; 4] = Default::default();
                time_all(&p, &recorded, &mut again, &mut it, false);
                time_all(&weak, &recorded, &mut again, &mut it, true);
                for (b, a) in best.iter_mut().zip(&again) {
                    if b.is_empty() {
                        b.clone_from(a);
                    } else {
                        b.iter_mut().zip(a).for_each(|(x, &y)| *x = x.min(y));
                    }
                }
            }
            for (b, s) in best.iter_mut().zip(&samples) {
                b.iter_mut().zip(s).for_each(|(x, &y)| *x = x.min(y));
            }
        }
        let mut all: Vec<f64> = samples.iter().flatten().copied().collect();
        let (med, p99) = (q(&mut all, 0.5), q(&mut all, 0.99));
        println!(
            "wbc {solver:?}: {} QPs, median {med:.1} us, p99 {p99:.1} us",
            all.len()
        );
        for (k, s) in samples.iter_mut().enumerate() {
            if !s.is_empty() {
                let it = &mut iterations[k];
                let mean_it = it.iter().sum::<f64>() / it.len() as f64;
                println!(
                    "  {:<20} {:>5} QPs: median {:.1} us, p99 {:.1} us; iterations mean {:.1}, p99 {:.0}",
                    CLASSES[k],
                    s.len(),
                    q(s, 0.5),
                    q(s, 0.99),
                    mean_it,
                    q(it, 0.99)
                );
            }
        }
        results.push((med, p99));
        if solver == WbcSolver::ActiveSet {
            let mut all: Vec<f64> = best.iter().flatten().copied().collect();
            println!(
                "  best of 3 passes per QP: median {:.1} us, p99 {:.1} us",
                q(&mut all, 0.5),
                q(&mut all, 0.99)
            );
            for (k, s) in best.iter_mut().enumerate() {
                if !s.is_empty() {
                    println!(
                        "  {:<20} {:>5} QPs: best of 3: median {:.1} us, p99 {:.1} us",
                        CLASSES[k],
                        s.len(),
                        q(s, 0.5),
                        q(s, 0.99)
                    );
                }
            }
        }
    }
    println!(
        "ratio clarabel / active set (same run): median {:.1}x, p99 {:.1}x",
        results[1].0 / results[0].0,
        results[1].1 / results[0].1
    );
    let mut c = Criterion::default().configure_from_args();
    let mut qp = WholeBodyQp::initialise(base).unwrap();
    let mut k = 0;
    c.bench_function("wbc_active_set_recorded", |b| {
        b.iter(|| {
            k = (k + 1) % recorded.len();
            qp.input_mut().clone_from(&recorded[k]);
            qp.advance().unwrap();
            black_box(qp.output().joint_torques[0])
        })
    });
    c.final_summary();
}
