//! Runs the one-tick workload many times, for profilers (`valgrind --tool=callgrind`, `perf`).
//! Usage: `cargo run --release -p icub_model --example profile_tick -- [ticks]`
use icub_model::*;
use nalgebra::{DMatrix, DVector};

fn main() -> Result<(), ModelError> {
    let ticks: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000);
    let model = Model::icub_walking(None)?;
    let mut data = Data::new(&model);
    let mut q = model.neutral_configuration();
    for k in 0..model.n_joints() {
        q[7 + k] = 0.1 * (k as f64).sin();
    }
    let v = DVector::from_fn(model.nv(), |i, _| 0.3 * (i as f64).cos());
    let l = model.frame_id("l_sole").unwrap_or(FrameId::default_root());
    let r = model.frame_id("r_sole").unwrap_or(FrameId::default_root());
    let lwa = ReferenceFrame::LocalWorldAligned;
    let mut jl = DMatrix::zeros(6, model.nv());
    let mut jr = DMatrix::zeros(6, model.nv());
    let mut acc = 0.0;
    let start = std::time::Instant::now();
    for _ in 0..ticks {
        compute_all_terms(&model, &mut data, &q, &v)?;
        frame_jacobian(&model, &data, l, lwa, &mut jl)?;
        frame_jacobian(&model, &data, r, lwa, &mut jr)?;
        acc += frame_jdot_v(&model, &data, l, lwa)?[0] + frame_jdot_v(&model, &data, r, lwa)?[0];
        acc += data.mass_matrix()[(0, 0)];
    }
    println!(
        "{ticks} ticks, {:.3} us per tick ({acc:e})",
        start.elapsed().as_secs_f64() * 1e6 / ticks as f64
    );
    Ok(())
}
