//! Criterion benchmark of every algorithm on 100 random iCub walking states, beside pinocchio
//! timed in the same run on the same states (scripts/pinocchio_timing.py via the project's
//! .venv Python; set ICUB_BENCH_NO_PINOCCHIO=1 to skip it).
//!
//! Each Rust row includes the forward kinematics the algorithm needs (pinocchio's functions do
//! their own). After criterion's report a table prints the medians and p99 (computed from
//! criterion's samples, one sample = mean time per call over a batch that cycles through the
//! states) and pinocchio's median with the measured Python call overhead subtracted.
//!
//! Run: `cargo bench -p icub_model --bench dynamics` ("ratio" = icub_model median / pinocchio's
//! median minus overhead; the target is ≤ 2, and ≤ 20 µs for one_tick).

#[path = "../tests/common/mod.rs"]
mod common;

use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::*;
use criterion::{criterion_group, Criterion};
use icub_model::*;
use nalgebra::{DMatrix, DVector};

const N_STATES: usize = 100;
const SAMPLE_SIZE: usize = 100;

type Samples = Vec<(&'static str, Vec<f64>)>;
static SAMPLES: Mutex<Samples> = Mutex::new(Vec::new());

fn states(model: &Model) -> Vec<(DVector<f64>, DVector<f64>)> {
    let mut rng = Rng::new(42);
    (0..N_STATES)
        .map(|_| (random_q(model, &mut rng), random_v(model, &mut rng)))
        .collect()
}

/// Benchmarks `f` over the states with criterion, recording each sample's time per call [ns].
fn bench<F>(
    c: &mut Criterion,
    name: &'static str,
    states: &[(DVector<f64>, DVector<f64>)],
    mut f: F,
) where
    F: FnMut(&DVector<f64>, &DVector<f64>),
{
    let mut recorded: Vec<f64> = Vec::new();
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for i in 0..iters as usize {
                let (q, v) = &states[i % states.len()];
                f(std::hint::black_box(q), std::hint::black_box(v));
            }
            let elapsed = start.elapsed();
            recorded.push(elapsed.as_nanos() as f64 / iters as f64);
            elapsed
        })
    });
    // Criterion's measurement samples are the last SAMPLE_SIZE calls (warm-up comes first).
    let n = recorded.len().min(SAMPLE_SIZE);
    let tail = recorded.split_off(recorded.len() - n);
    if let Ok(mut s) = SAMPLES.lock() {
        s.push((name, tail));
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = (p / 100.0 * (sorted.len() - 1) as f64).round() as usize;
    sorted[rank.min(sorted.len() - 1)]
}

fn algorithms(c: &mut Criterion) {
    let model = Model::icub_walking(None).expect("iCub URDF (make venv)");
    let st = states(&model);
    let mut data = Data::new(&model);
    let l = model.frame_id("l_sole").unwrap();
    let r = model.frame_id("r_sole").unwrap();
    let lwa = ReferenceFrame::LocalWorldAligned;
    let mut jl = DMatrix::zeros(6, model.nv());
    let mut jr = DMatrix::zeros(6, model.nv());

    bench(c, "forward_kinematics", &st, |q, v| {
        forward_kinematics(&model, &mut data, q, v).unwrap()
    });
    bench(c, "crba", &st, |q, _| {
        forward_kinematics_position(&model, &mut data, q).unwrap();
        std::hint::black_box(crba(&model, &mut data).unwrap());
    });
    bench(c, "nonlinear_effects", &st, |q, v| {
        forward_kinematics(&model, &mut data, q, v).unwrap();
        std::hint::black_box(nonlinear_effects(&model, &mut data).unwrap());
    });
    bench(c, "gravity", &st, |q, _| {
        forward_kinematics_position(&model, &mut data, q).unwrap();
        std::hint::black_box(gravity(&model, &mut data).unwrap());
    });
    bench(c, "sole_jacobians", &st, |q, _| {
        forward_kinematics_position(&model, &mut data, q).unwrap();
        frame_jacobian(&model, &data, l, lwa, &mut jl).unwrap();
        frame_jacobian(&model, &data, r, lwa, &mut jr).unwrap();
    });
    bench(c, "sole_jdot_v", &st, |q, v| {
        forward_kinematics(&model, &mut data, q, v).unwrap();
        std::hint::black_box(frame_jdot_v(&model, &data, l, lwa).unwrap());
        std::hint::black_box(frame_jdot_v(&model, &data, r, lwa).unwrap());
    });
    bench(c, "com_jacobian", &st, |q, _| {
        forward_kinematics_position(&model, &mut data, q).unwrap();
        std::hint::black_box(com(&model, &mut data).unwrap());
        std::hint::black_box(com_jacobian(&model, &mut data).unwrap());
    });
    bench(c, "centroidal_momentum_matrix", &st, |q, v| {
        forward_kinematics(&model, &mut data, q, v).unwrap();
        std::hint::black_box(centroidal_momentum_matrix(&model, &mut data).unwrap());
    });
    // One controller tick: FK, M, h, g, CoM + J_com, A_G, both sole Jacobians and J̇ν.
    bench(c, "one_tick", &st, |q, v| {
        compute_all_terms(&model, &mut data, q, v).unwrap();
        std::hint::black_box(com(&model, &mut data).unwrap());
        frame_jacobian(&model, &data, l, lwa, &mut jl).unwrap();
        frame_jacobian(&model, &data, r, lwa, &mut jr).unwrap();
        std::hint::black_box(frame_jdot_v(&model, &data, l, lwa).unwrap());
        std::hint::black_box(frame_jdot_v(&model, &data, r, lwa).unwrap());
    });
    bench(c, "update_frame_placements_all", &st, |q, _| {
        forward_kinematics_position(&model, &mut data, q).unwrap();
        std::hint::black_box(update_frame_placements(&model, &mut data).unwrap());
    });
}

/// Pinocchio's timings: version, call overhead [ns], per algorithm (name, Python calls, median ns, p99 ns).
struct PinTimings {
    version: String,
    overhead: f64,
    rows: Vec<(String, usize, f64, f64)>,
}

fn pinocchio(model: &Model, st: &[(DVector<f64>, DVector<f64>)]) -> Option<PinTimings> {
    if std::env::var_os("ICUB_BENCH_NO_PINOCCHIO").is_some() {
        return None;
    }
    let urdf = locate_icub_urdf(None).ok()?;
    let req = request(&urdf, model.joint_names(), &[], &["l_sole", "r_sole"], st);
    let out = run_script("pinocchio_timing.py", &req);
    let mut overhead = f64::NAN;
    let mut version = String::new();
    let mut rows = Vec::new();
    for line in out.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.as_slice() {
            ["overhead", x] => overhead = x.parse().ok()?,
            ["version", x] => version = x.to_string(),
            ["algo", name, calls, med, p99] => rows.push((
                name.to_string(),
                calls.parse().ok()?,
                med.parse().ok()?,
                p99.parse().ok()?,
            )),
            _ => {}
        }
    }
    Some(PinTimings {
        version,
        overhead,
        rows,
    })
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(SAMPLE_SIZE).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    targets = algorithms
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    let model = Model::icub_walking(None).expect("iCub URDF (make venv)");
    let pin = pinocchio(&model, &states(&model));
    let samples = SAMPLES.lock().map(|s| s.clone()).unwrap_or_default();
    let version = pin
        .as_ref()
        .map(|p| p.version.as_str())
        .unwrap_or("(not run)");
    println!(
        "\nicub_model vs pinocchio {version} on {N_STATES} random states (nv = {}), per call:",
        model.nv()
    );
    if let Some(p) = &pin {
        println!("pinocchio Python call overhead (pin.isNormalized): {:.0} ns per call, subtracted below", p.overhead);
    }
    println!(
        "{:<28} {:>12} {:>10} {:>17} {:>13} {:>15} {:>7}",
        "algorithm",
        "median [us]",
        "p99 [us]",
        "pin raw med [us]",
        "pin p99 [us]",
        "pin-ovh [us]",
        "ratio"
    );
    for (name, mut s) in samples {
        s.sort_by(|a, b| a.total_cmp(b));
        let med = percentile(&s, 50.0) / 1e3;
        let p99 = percentile(&s, 99.0) / 1e3;
        let reference = pin.as_ref().and_then(|p| {
            p.rows
                .iter()
                .find(|r| r.0 == name)
                .map(|r| (r.2 / 1e3, r.3 / 1e3, (r.2 - r.1 as f64 * p.overhead) / 1e3))
        });
        match reference {
            Some((raw, raw99, net)) => {
                println!("{name:<28} {med:>12.3} {p99:>10.3} {raw:>17.3} {raw99:>13.3} {net:>15.3} {:>7.2}", med / net)
            }
            None => println!(
                "{name:<28} {med:>12.3} {p99:>10.3} {:>17} {:>13} {:>15} {:>7}",
                "-", "-", "-", "-"
            ),
        }
    }
}
