//! Fallback torques `τ = α τ_0 + (1 − α)(−D ṡ)`, α = max(0, 1 − t/T_b) (see the
//! [module documentation](super)); always finite and within ±τ_max.

use nalgebra::{DVector, Vector6};

use super::io::{WbcFault, WbcInputs, WbcOutputs, WbcStatus};
use super::parameters::WbcParameters;
use super::NUM_FEET;

/// Fallback state: torques τ_0 output before the first failing tick and the time t in fallback [s].
pub(super) struct Fallback {
    start: DVector<f64>,
    time: f64,
}

impl Fallback {
    pub fn new(n: usize) -> Self {
        Self {
            start: DVector::zeros(n),
            time: 0.0,
        }
    }

    /// A solved tick ends the fallback.
    pub fn reset(&mut self) {
        self.time = 0.0;
    }

    /// Writes the fallback torques of this tick into `out` and records `fault`.
    pub fn apply(
        &mut self,
        p: &WbcParameters,
        inputs: &WbcInputs,
        out: &mut WbcOutputs,
        fault: WbcFault,
    ) {
        if out.status != WbcStatus::Fallback {
            self.start.copy_from(&out.joint_torques);
            self.time = 0.0;
        } else {
            self.time += p.dt;
        }
        let alpha = (1.0 - self.time / p.fallback_blend_time).max(0.0);
        let nu = &inputs.generalized_velocity;
        for j in 0..p.num_joints() {
            let qd = if j + 6 < nu.len() && nu[6 + j].is_finite() {
                nu[6 + j]
            } else {
                0.0
            };
            let start = if self.start[j].is_finite() {
                self.start[j]
            } else {
                0.0
            };
            let tau = alpha * start - (1.0 - alpha) * p.fallback_damping * qd;
            let lim = p.torque_limits[j];
            out.joint_torques[j] = if tau.is_finite() {
                tau.clamp(-lim, lim)
            } else {
                0.0
            };
        }
        out.generalized_acceleration.fill(0.0);
        out.contact_wrenches = [Vector6::zeros(); NUM_FEET];
        out.contact_wrenches_world = [Vector6::zeros(); NUM_FEET];
        out.status = WbcStatus::Fallback;
        out.fault = Some(fault);
        out.consecutive_faults = out.consecutive_faults.saturating_add(1);
        out.solver_iterations = 0;
        out.solver_time = 0.0;
        out.torque_rows_used = false;
    }
}
