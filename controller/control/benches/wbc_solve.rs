//! One whole-body QP tick (assemble + solve; active set, and clarabel in both formulations) at iCub size:
//! nv = 29, n = 23, both feet in contact, random but consistent data (tests/support).
//! Criterion reports the mean/median; the median and p99 over `WBC_BENCH_SAMPLES` (default 5000) single ticks are printed
//! by `percentiles` (criterion does not report p99).

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, Criterion};
use walking_control::{Advanceable, QpFormulation, WbcSolver, WbcStatus, WholeBodyQp};

const N: usize = 23;
fn sample_count() -> usize {
    std::env::var("WBC_BENCH_SAMPLES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5000)
}

/// `formulation = None`: the active-set solver (default); `Some(f)`: clarabel with formulation f.
fn setup(seed: u8, contact: [bool; 2], formulation: Option<QpFormulation>) -> WholeBodyQp {
    let pb = support::problem(seed, N, contact);
    let mut params = pb.params;
    if let Some(f) = formulation {
        params.solver = WbcSolver::Clarabel;
        params.formulation = f;
    }
    let mut qp = WholeBodyQp::initialise(params).unwrap();
    qp.input_mut().clone_from(&pb.inputs);
    qp.advance().unwrap();
    assert_eq!(qp.output().status, WbcStatus::Solved);
    qp
}

fn bench(c: &mut Criterion) {
    let mut qp = setup(1, [true, true], None);
    c.bench_function("wbc_tick_icub_double_support_active_set", |b| {
        b.iter(|| {
            qp.advance().unwrap();
            black_box(qp.output().joint_torques[0])
        })
    });
    let mut qp = setup(2, [true, false], None);
    c.bench_function("wbc_tick_icub_single_support_active_set", |b| {
        b.iter(|| {
            qp.advance().unwrap();
            black_box(qp.output().joint_torques[0])
        })
    });
    let mut qp = setup(1, [true, true], Some(QpFormulation::NullSpace));
    c.bench_function("wbc_tick_icub_double_support", |b| {
        b.iter(|| {
            qp.advance().unwrap();
            black_box(qp.output().joint_torques[0])
        })
    });
    let mut qp = setup(2, [true, false], Some(QpFormulation::NullSpace));
    c.bench_function("wbc_tick_icub_single_support", |b| {
        b.iter(|| {
            qp.advance().unwrap();
            black_box(qp.output().joint_torques[0])
        })
    });
    let mut qp = setup(1, [true, true], Some(QpFormulation::Full));
    c.bench_function("wbc_tick_icub_double_support_full_formulation", |b| {
        b.iter(|| {
            qp.advance().unwrap();
            black_box(qp.output().joint_torques[0])
        })
    });
}

/// Median and p99 of single ticks over several random problems (double support).
fn percentiles(formulation: Option<QpFormulation>) {
    let mut samples = Vec::with_capacity(sample_count());
    let mut iters = Vec::with_capacity(sample_count());
    let mut solver = Vec::with_capacity(sample_count());
    let mut second_stage = 0usize;
    for seed in 0..10u8 {
        let mut qp = setup(seed, [true, true], formulation);
        for _ in 0..sample_count() / 10 {
            let t = Instant::now();
            qp.advance().unwrap();
            samples.push(t.elapsed().as_secs_f64() * 1e6);
            iters.push(qp.output().solver_iterations);
            solver.push(qp.output().solver_time * 1e6);
            second_stage += usize::from(qp.output().torque_rows_used);
            assert_eq!(qp.output().status, WbcStatus::Solved);
        }
    }
    samples.sort_by(f64::total_cmp);
    solver.sort_by(f64::total_cmp);
    let solver_median = solver[solver.len() / 2];
    let q = |p: f64| samples[((samples.len() - 1) as f64 * p).round() as usize];
    let (nx, m) = setup(0, [true, true], formulation).solver_problem_size();
    println!(
        "wbc tick {formulation:?} (None = active set; the solver sees {nx} variables, {m} rows; {} samples, 10 problems): median {:.1} us, p99 {:.1} us, max {:.1} us, \
         iterations {}..{}, clarabel solve median {solver_median:.1} us, \
         torque-limit rows solved in {second_stage} ticks",
        samples.len(),
        q(0.5),
        q(0.99),
        samples[samples.len() - 1],
        iters.iter().min().unwrap(),
        iters.iter().max().unwrap()
    );
}

criterion_group!(benches, bench);

fn main() {
    // WBC_BENCH_PERCENTILES_ONLY=1 skips the criterion runs (quick look at median/p99).
    if std::env::var_os("WBC_BENCH_PERCENTILES_ONLY").is_none() {
        benches();
    }
    // WBC_BENCH_FORMULATION=full|null-space restricts the percentile run to one formulation.
    let only = std::env::var("WBC_BENCH_FORMULATION").ok();
    percentiles(None);
    if only.as_deref() != Some("full") {
        percentiles(Some(QpFormulation::NullSpace));
    }
    if only.as_deref() != Some("null-space") {
        percentiles(Some(QpFormulation::Full));
    }
    Criterion::default().configure_from_args().final_summary();
}
