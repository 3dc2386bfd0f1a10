//! Trajectory optimisation layer of the DCM walking controller (paper section III).
//!
//! - [`footsteps`]: footstep planner (straight line, circular path) with reachability limits.
//! - [`dcm`]: ZMP / DCM / CoM trajectory in closed form, heel-to-toe exponential ZMP in single
//!   support (eq. 2–3), smooth ZMP transfer in double support, DCM computed backwards from rest.
//! - [`swing`]: swing-foot trajectory (quintic splines, step height and apex), re-plannable from
//!   the current foot state.
//! - [`adaptation`]: step position + timing adaptation QP (eq. 9–11), solved exactly by active-set
//!   enumeration (clarabel as the reference).
//! - [`planner`]: the component the controller calls every control period.
//!
//! All positions are in the world frame `W` (z up, flat ground) unless stated otherwise; units SI.
//!
//! # Integration (what the walking-controller node calls)
//!
//! ```text
//! use walking_component::Advanceable; // initialise / set_input / advance / output
//! let mut planner = WalkingPlanner::initialise(WalkingPlannerParameters::default())?; // validates, sets the QP up
//! planner.start_walking(t0, &InitialState { W_T_left_sole, W_T_right_sole, p_W_com }, &PathShape::Straight)?;
//! // or planner.stand(t0, &initial_state)?;  PathShape::Circular { radius, direction: TurnDirection::Left }
//! every control period (any period):
//!     planner.set_input(PlannerInput { time: t, p_W_dcm }); // s; measured DCM, m, world x-y
//!     planner.advance()?;                       // no allocation of its own (clarabel: timers)
//!     let out: &PlannerOutput = planner.output(); // ξ_d, ξ̇_d, ZMP_d, CoM (p, v, a), feet, contacts, adaptation
//! planner.set_adaptation_enabled(false);        // switch the step adaptation off
//! ```
//!
//! # Derivation of eq. (2)–(9) (the extracted paper has typos; this is what the code uses)
//!
//! DCM dynamics (1): `ξ̇ = (ξ − r)/b`, `b = sqrt(z0/g)`.
//!
//! ZMP in single support of duration `T` (2): `r(t) = A e^{−t/b} + B`, with `σ = e^{T/b}`.
//! `r(0) = A + B = r1`, `r(T) = A/σ + B = r2` give (3), corrected:
//! `A = (r2 − r1) σ/(1 − σ)`, `B = r1 − A = (r1 − r2 σ)/(1 − σ)` (the paper's `B` has `r2` twice).
//!
//! ODE (4): `ξ̇ − ξ/b = −(A/b) e^{−t/b} − B/b`. Trying `ξ_p = a e^{−t/b} + B` gives
//! `−2a/b = −A/b`, so `a = A/2` and (5) is `ξ(t) = (A/2) e^{−t/b} + B + C e^{t/b}`.
//! Hence (6) `ξ(0) = A/2 + B + C` and (7) `ξ(T) = (A/2)/σ + B + C σ` are right, and eliminating
//! `C` gives (8): `ξ0 − A/2 − B = (ξ_T − A/(2σ) − B)/σ`. Substituting (3):
//! `σ(A/2 + B) − (A/(2σ) + B) = −(δ/2)(1 + σ) − r1 + r2 σ`, `δ = r2 − r1`, so
//! `ξ_T = r1 + δ/2 + σ (ξ0 − r2 + δ/2)`. With `m = (r1 + r2)/2 = r1 + δ/2 = r2 − δ/2`:
//!
//! `ξ_T = m + σ (ξ0 − m)` — the DCM lands as if the ZMP sat at the heel–toe midpoint.
//!
//! With `ξ_T = r_T + γ_T` this is (9): `γ_T + r_T + (r2 − ξ0 − δ/2) σ = r1 + δ/2` (as printed).
//! It is exact and linear in `(r_T, σ, γ_T)`. The exponential ZMP is self-similar: its
//! restriction to `[t, T]` is the same law from `r(t)` to `r2` over `T − t`. So during single
//! support the QP uses `r1 := r(t)` (current planned ZMP), `ξ0 :=` measured DCM and
//! `σ := e^{(T − t)/b}` (remaining time); tests propagate (1) numerically to check it to 1e-9.
//!
//! For a polynomial ZMP `p(τ)` (double support) the DCM is `q(τ) + C e^{τ/b}` with
//! `q = Σ_k b^k p^{(k)}` (since `q − b q̇ = p`), and the CoM (`ẋ = (ξ − x)/b`) is
//! `s(τ) + (C/2) e^{τ/b} + D e^{−τ/b}` with `s = Σ_k (−b)^k q^{(k)}`; for the exponential ZMP term
//! the CoM gets `(A/(2b)) τ e^{−τ/b}` (resonant term). Everything is evaluated in closed form,
//! so the references do not depend on the control period.
#![allow(non_snake_case)] // frame notation in names (p_W_com, W_T_sole) is the project style

pub mod adaptation;
pub mod dcm;
pub mod footsteps;
pub mod planner;
mod poly;
pub mod swing;

pub use adaptation::{
    solve_box_qp, AdaptationProblem, AdaptationResult, AdaptationSolver, AdaptationStatus, BoxQp,
    StepAdaptation, StepAdaptationParameters, StepAdaptationSetup,
};
pub use dcm::{DcmPlan, DcmState, Schedule, Segment, SegmentKind, ZmpOffsets};
pub use footsteps::{
    plan_footsteps, Foot, Footstep, FootstepPlannerParameters, PathShape, TurnDirection,
};
pub use planner::{
    FootReference, GaitPhase, InitialState, PlannerInput, PlannerOutput, WalkingPlanner,
    WalkingPlannerParameters,
};
pub use swing::{SwingParameters, SwingTrajectory};
pub use walking_component::Advanceable;

/// Errors of this crate. Each message names the offending parameter or input.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum TrajectoryError {
    /// A parameter is out of its table entry's range (names it, its range and unit).
    #[error(transparent)]
    Parameter(#[from] walking_parameters::Invalid),
    /// A component-internal parameter (not in the table) is out of its valid range, or
    /// parameters are inconsistent.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// An input (pose, time, DCM) is not finite or inconsistent.
    #[error("invalid input `{name}`: {reason}")]
    InvalidInput {
        name: &'static str,
        reason: &'static str,
    },
    /// A planned step violates a reachability limit.
    #[error(
        "step {step}: {quantity} = {value:.4} violates limit {limit:.4} (parameter `{parameter}`)"
    )]
    Reachability {
        step: usize,
        quantity: &'static str,
        value: f64,
        limit: f64,
        parameter: &'static str,
    },
    /// The QP solver could not be set up.
    #[error("step adaptation QP setup failed: {0}")]
    SolverSetup(String),
    /// A method was called in a state where it is not allowed.
    #[error("{0}")]
    NotReady(&'static str),
}

/// Returns `Err(InvalidParameter)` unless `lo <= value <= hi` and `value` is finite.
pub(crate) fn check_range(
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
) -> Result<(), TrajectoryError> {
    if !value.is_finite() || value < lo || value > hi {
        return Err(TrajectoryError::InvalidParameter {
            name,
            value,
            reason: if value.is_finite() {
                "out of range"
            } else {
                "not finite"
            },
        });
    }
    Ok(())
}

/// Wraps an angle to (−π, π].
pub(crate) fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut w = a % two_pi;
    if w > std::f64::consts::PI {
        w -= two_pi;
    } else if w <= -std::f64::consts::PI {
        w += two_pi;
    }
    w
}
