#![allow(dead_code, non_snake_case)]
use nalgebra::{Isometry3, Vector2, Vector3};
use walking_trajectory::{Advanceable, PlannerInput};
use walking_trajectory::{Foot, GaitPhase, InitialState, PlannerOutput, WalkingPlanner};

pub fn initial_state() -> InitialState {
    InitialState {
        W_T_left_sole: Isometry3::translation(0.0, 0.075, 0.0),
        W_T_right_sole: Isometry3::translation(0.0, -0.075, 0.0),
        p_W_com: Vector3::new(0.01, 0.0, 0.53),
    }
}

/// Exponential heel-to-toe ZMP of eq. (2) with coefficients from (3) (corrected B), written
/// independently of the crate: r(0) = r1, r(T) = r2.
pub fn zmp_exp(r1: Vector2<f64>, r2: Vector2<f64>, t_ss: f64, b: f64, tau: f64) -> Vector2<f64> {
    let s = (t_ss / b).exp();
    let a = (r2 - r1) * s / (1.0 - s);
    let bb = (r1 - r2 * s) / (1.0 - s);
    a * (-tau / b).exp() + bb
}

/// RK4 integration of ξ̇ = (ξ − r(τ))/b from ξ0 over [0, T] with n steps.
pub fn rk4_dcm(
    xi0: Vector2<f64>,
    b: f64,
    t: f64,
    n: usize,
    r: impl Fn(f64) -> Vector2<f64>,
) -> Vector2<f64> {
    let h = t / n as f64;
    let f = |tau: f64, xi: Vector2<f64>| (xi - r(tau)) / b;
    let mut xi = xi0;
    for i in 0..n {
        let tau = i as f64 * h;
        let k1 = f(tau, xi);
        let k2 = f(tau + 0.5 * h, xi + 0.5 * h * k1);
        let k3 = f(tau + 0.5 * h, xi + 0.5 * h * k2);
        let k4 = f(tau + h, xi + h * k3);
        xi += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    xi
}

/// Linear inverted pendulum "robot" tracking the planner with the DCM controller
/// r = r_d + (1 + k b)(ξ − ξ_d), the ZMP clamped to the stance sole
/// (x in [-0.05, 0.10], y in [-0.035, 0.035] in the sole frame) in single support.
pub struct Lipm {
    pub xi: Vector2<f64>,
    pub b: f64,
    pub k: f64,
}

impl Lipm {
    pub fn step(&mut self, out: &PlannerOutput, dt: f64) {
        let mut r = out.p_W_zmp + (1.0 + self.k * self.b) * (self.xi - out.p_W_dcm);
        if let GaitPhase::SingleSupport { .. } = out.phase {
            let st = out.stance_footstep;
            let rel = st.rotation().inverse() * (r - st.p_W);
            let c = Vector2::new(rel.x.clamp(-0.05, 0.10), rel.y.clamp(-0.035, 0.035));
            r = st.p_W_point(c);
        }
        // exact ZOH integration of ξ̇ = (ξ − r)/b
        self.xi = r + (self.xi - r) * (dt / self.b).exp();
    }
}

/// Runs the planner with a LIPM from its current time until `t_end` (ticks at `t_now + dt`, ...);
/// `push(t) -> Δξ` adds a DCM jump after the tick at `t`. Returns the maximum |ξ − ξ_d| seen.
pub fn closed_loop(
    planner: &mut WalkingPlanner,
    sim: &mut Lipm,
    t_end: f64,
    dt: f64,
    push: impl Fn(f64) -> Vector2<f64>,
) -> f64 {
    let mut t = planner.output().time;
    let mut max_err: f64 = 0.0;
    while t < t_end {
        planner.set_input(PlannerInput {
            time: t,
            p_W_dcm: sim.xi,
        });
        planner.advance().unwrap();
        let out = *planner.output();
        max_err = max_err.max((sim.xi - out.p_W_dcm).norm());
        sim.step(&out, dt);
        sim.xi += push(t);
        t += dt;
    }
    max_err
}

/// LIPM starting at the planner's current desired DCM.
pub fn lipm_for(planner: &WalkingPlanner) -> Lipm {
    Lipm {
        xi: planner.output().p_W_dcm,
        b: planner.parameters().b(),
        k: 1.1,
    }
}

/// Final rest point: midpoint of the last two contacts.
pub fn rest_point(planner: &WalkingPlanner) -> Vector2<f64> {
    let c = planner.contacts();
    0.5 * (c[c.len() - 1].p_W + c[c.len() - 2].p_W)
}

pub fn stance_of(out: &PlannerOutput) -> Option<(usize, Foot)> {
    match out.phase {
        GaitPhase::SingleSupport { step, stance } => Some((step, stance)),
        _ => None,
    }
}
