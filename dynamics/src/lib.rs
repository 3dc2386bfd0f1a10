//! MuJoCo simulator of the iCub for the walking controller (issue 4).
//!
//! - [`mjcf`]: MJCF generated from the URDF with exact inertias (contact model documented there);
//! - [`ffi`]: the safe owner of MuJoCo's model and data (through the C shim in `csrc/`);
//! - [`sim`]: the [`Simulator`] component (reset / step / state / disturbances / fall status);
//! - [`node`]: the LCM node (lockstep and real-time modes) used by the `icub-dynamics` binary.

#![deny(unsafe_op_in_unsafe_fn)]

pub mod ffi;
pub mod mjcf;
pub mod node;
pub mod parameters;
pub mod sim;

pub use mjcf::{generate, GeneratedModel, LinkFrame, MjcfError, ModelConfig};
pub use sim::{Disturbance, FallStatus, Imu, SimConfig, SimError, SimState, Simulator, SoleWrench};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_model_compiles() {
        let g = generate(&ModelConfig::default()).unwrap();
        let mj = ffi::Mujoco::from_xml(&g.xml).unwrap();
        let s = mj.sizes();
        assert_eq!(s.nq, 7 + 23);
        assert_eq!(s.nv, 6 + 23);
        assert_eq!(s.nu, 23);
        let total: f64 = mj.body_mass().iter().sum();
        assert!(
            (total - g.total_mass).abs() < 1e-9,
            "{total} vs {}",
            g.total_mass
        );
    }
}
