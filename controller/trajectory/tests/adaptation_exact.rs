//! The exact active-set enumeration of the step adaptation QP against clarabel on 10⁵ random
//! problems of the 5-variable form (9)–(11), infeasible ones (crossed bounds) included.
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::Vector2;
use walking_trajectory::{solve_box_qp, BoxQp};

/// xorshift64*: deterministic uniform samples in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

struct Problem {
    w: [f64; 3],
    u_nom: Vector2<f64>,
    g_nom: Vector2<f64>,
    sigma_nom: f64,
    e: Vector2<f64>,
    ub: [[f64; 2]; 2],
    sb: [f64; 2],
}

fn random_problem(r: &mut Rng) -> Problem {
    let w = [
        10f64.powf(r.range(-2.0, 2.0)),
        10f64.powf(r.range(-1.0, 3.0)),
        10f64.powf(r.range(-3.0, 1.0)),
    ];
    let u_nom = Vector2::new(r.range(-0.5, 0.5), r.range(-0.5, 0.5));
    let g_nom = Vector2::new(r.range(-0.3, 0.3), r.range(-0.3, 0.3));
    let sigma_nom = r.range(1.0, 30.0);
    let e = Vector2::new(r.range(-0.3, 0.3), r.range(-0.3, 0.3));
    let mut ub = [[0.0; 2]; 2];
    for (k, b) in ub.iter_mut().enumerate() {
        let c = u_nom[k] + r.range(-0.05, 0.05); // box not always around the nominal
        *b = [c - r.range(0.0, 0.1), c + r.range(0.0, 0.1)];
        if r.next() < 0.03 {
            b.swap(0, 1); // crossed: infeasible (when not equal)
        }
    }
    let mut sb = [sigma_nom * r.range(0.3, 1.0), sigma_nom * r.range(1.0, 2.0)];
    let x = r.next();
    if x < 0.1 {
        let c = 0.5 * (sb[0] + sb[1]);
        sb = [c * (1.0 - 1e-6), c * (1.0 + 1e-6)]; // pinned timing (tolerance 0)
    } else if x < 0.13 {
        sb.swap(0, 1);
    }
    Problem {
        w,
        u_nom,
        g_nom,
        sigma_nom,
        e,
        ub,
        sb,
    }
}

/// clarabel on x = [u, σ, g]: u + g − σ e = 0 (zero cone), bounds on u and σ.
fn clarabel(p: &Problem) -> Result<[f64; 5], SolverStatus> {
    let [a1, a2, a3] = p.w;
    let pm = CscMatrix::new(
        5,
        5,
        vec![0, 1, 2, 3, 4, 5],
        vec![0, 1, 2, 3, 4],
        vec![2.0 * a1, 2.0 * a1, 2.0 * a3, 2.0 * a2, 2.0 * a2],
    );
    let q = [
        -2.0 * a1 * p.u_nom.x,
        -2.0 * a1 * p.u_nom.y,
        -2.0 * a3 * p.sigma_nom,
        -2.0 * a2 * p.g_nom.x,
        -2.0 * a2 * p.g_nom.y,
    ];
    let a = CscMatrix::new(
        8,
        5,
        vec![0, 3, 6, 10, 11, 12],
        vec![0, 2, 4, 1, 3, 5, 0, 1, 6, 7, 0, 1],
        vec![
            1.0, 1.0, -1.0, 1.0, 1.0, -1.0, -p.e.x, -p.e.y, 1.0, -1.0, 1.0, 1.0,
        ],
    );
    let b = [
        0.0,
        0.0,
        p.ub[0][1],
        p.ub[1][1],
        -p.ub[0][0],
        -p.ub[1][0],
        p.sb[1],
        -p.sb[0],
    ];
    let cones = [
        SupportedConeT::ZeroConeT(2),
        SupportedConeT::NonnegativeConeT(6),
    ];
    let settings = DefaultSettings::<f64> {
        verbose: false,
        max_iter: 200,
        tol_gap_abs: 1e-13,
        tol_gap_rel: 1e-13,
        tol_feas: 1e-13,
        tol_ktratio: 1e-10,
        ..DefaultSettings::default()
    };
    let mut s = DefaultSolver::new(&pm, &q, &a, &b, &cones, settings)
        .map_err(|_| SolverStatus::Unsolved)?;
    s.solve();
    match s.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let x = &s.solution.x;
            Ok([x[0], x[1], x[2], x[3], x[4]])
        }
        st => Err(st),
    }
}

/// KKT conditions of the box QP at z (gradient Hz + c: zero on free variables, ≥ 0 at a lower
/// bound, ≤ 0 at an upper bound), to 1e-9 relative to the gradient's scale.
fn kkt(qp: &BoxQp, z: &[f64; 3]) -> bool {
    (0..3).all(|i| {
        let g: f64 = qp.c[i] + (0..3).map(|j| qp.h[i][j] * z[j]).sum::<f64>();
        let scale =
            1e-9 * (1.0 + qp.c[i].abs() + (0..3).map(|j| (qp.h[i][j] * z[j]).abs()).sum::<f64>());
        let at_lo = z[i] <= qp.lo[i];
        let at_hi = z[i] >= qp.hi[i];
        (at_lo && g >= -scale) || (at_hi && g <= scale) || g.abs() <= scale
    })
}

#[test]
fn enumeration_equals_clarabel_on_1e5_random_problems() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut solved, mut infeasible, mut worst) = (0, 0, 0.0_f64);
    let (mut reference_inaccurate, mut pinned) = (0, 0);
    for k in 0..100_000 {
        let p = random_problem(&mut rng);
        let qp = BoxQp::from_adaptation(p.w, p.u_nom, p.g_nom, p.sigma_nom, p.e, p.ub, p.sb);
        let exact = solve_box_qp(&qp);
        match (exact, clarabel(&p)) {
            (None, Err(SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible)) => {
                infeasible += 1
            }
            (Some(z), Ok(x)) => {
                solved += 1;
                // g = σ e − u from (9)
                let g = [z[2] * p.e.x - z[0], z[2] * p.e.y - z[1]];
                let ours = [z[0], z[1], z[2], g[0], g[1]];
                let d = (0..5)
                    .map(|i| (ours[i] - x[i]).abs() / x[i].abs().max(1.0))
                    .fold(0.0, f64::max);
                if d > 1e-9 {
                    // clarabel stops at its tolerance: accept only if our objective is not worse
                    let zc = [x[0], x[1], x[2].clamp(qp.lo[2], qp.hi[2])];
                    let zc = [
                        zc[0].clamp(qp.lo[0], qp.hi[0]),
                        zc[1].clamp(qp.lo[1], qp.hi[1]),
                        zc[2],
                    ];
                    let (fo, fc) = (qp.objective(&z), qp.objective(&zc));
                    assert!(
                        fo <= fc + 1e-12 * fc.abs().max(1.0),
                        "problem {k}: difference {d:e}, objective {fo:e} vs clarabel {fc:e}"
                    );
                    assert!(kkt(&qp, &z), "problem {k}: KKT conditions fail at {z:?}");
                    pinned += usize::from(p.sb[1] - p.sb[0] < 1e-5 * p.sb[0]);
                    reference_inaccurate += 1;
                }
                worst = worst.max(d);
            }
            (e, c) => panic!("problem {k}: enumeration {e:?}, clarabel {c:?}"),
        }
    }
    eprintln!(
        "{solved} solved, {infeasible} infeasible; largest difference {worst:.2e} (relative to max(1, |x|)); \
         {reference_inaccurate} above 1e-9 ({pinned} with σ pinned), where clarabel's point is no \
         better and ours satisfies the KKT conditions"
    );
    assert!(infeasible > 1000);
    assert!(
        reference_inaccurate * 200 <= solved,
        "{reference_inaccurate}"
    );
}
