//! One whole-body QP tick (assemble + clarabel data update + solve) at iCub size:
//! nv = 29, n = 23, both feet in contact, random but consistent data (tests/support).
//! Criterion reports the mean/median; the median and p99 over `SAMPLES` single ticks are printed
//! by `percentiles` (criterion does not report p99).

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, Criterion};
use walking_control::{WbcStatus, WholeBodyQp};

const N: usize = 23;
const SAMPLES: usize = 5000;

fn setup(seed: u8, contact: [bool; 2]) -> WholeBodyQp {
    let pb = support::problem(seed, N, contact);
    let mut qp = WholeBodyQp::initialise(pb.params).unwrap();
    qp.inputs_mut().clone_from(&pb.inputs);
    qp.advance().unwrap();
    assert_eq!(qp.outputs().status, WbcStatus::Solved);
    qp
}

fn bench(c: &mut Criterion) {
    let mut qp = setup(1, [true, true]);
    c.bench_function("wbc_tick_icub_double_support", |b| {
        b.iter(|| {
            qp.advance().unwrap();
            black_box(qp.outputs().joint_torques[0])
        })
    });
    let mut qp = setup(2, [true, false]);
    c.bench_function("wbc_tick_icub_single_support", |b| {
        b.iter(|| {
            qp.advance().unwrap();
            black_box(qp.outputs().joint_torques[0])
        })
    });
}

/// Median and p99 of single ticks over several random problems (double support).
fn percentiles() {
    let mut samples = Vec::with_capacity(SAMPLES);
    let mut iters = Vec::with_capacity(SAMPLES);
    let mut solver = Vec::with_capacity(SAMPLES);
    for seed in 0..10u8 {
        let mut qp = setup(seed, [true, true]);
        for _ in 0..SAMPLES / 10 {
            let t = Instant::now();
            qp.advance().unwrap();
            samples.push(t.elapsed().as_secs_f64() * 1e6);
            iters.push(qp.outputs().solver_iterations);
            solver.push(qp.outputs().solver_time * 1e6);
            assert_eq!(qp.outputs().status, WbcStatus::Solved);
        }
    }
    samples.sort_by(f64::total_cmp);
    solver.sort_by(f64::total_cmp);
    let solver_median = solver[solver.len() / 2];
    let q = |p: f64| samples[((samples.len() - 1) as f64 * p).round() as usize];
    let (nx, m) = setup(0, [true, true]).problem_size();
    println!(
        "wbc tick (nx = {nx}, m = {m}, {} samples, 10 problems): median {:.1} us, p99 {:.1} us, max {:.1} us, \
         iterations {}..{}, clarabel solve median {solver_median:.1} us",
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
    percentiles();
    Criterion::default().configure_from_args().final_summary();
}
