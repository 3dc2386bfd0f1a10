//! Control layers of the DCM walking controller (simplified-model and whole-body layers):
//!
//! * [`DcmController`]: desired ZMP from the DCM reference and the measured DCM;
//! * [`ZmpComController`]: desired horizontal CoM acceleration from the desired and measured ZMP
//!   and the CoM error (integral ZMP feedback, derived for torque control);
//! * [`WholeBodyQp`]: whole-body torque QP (dense active set, or clarabel) with rigid contacts, contact-wrench cones,
//!   torque limits, weighted tasks, smooth contact switching and a safe fallback.
//!
//! All components take plain `nalgebra` data computed by the caller (rigid-body model, planner),
//! so this crate depends on neither. Every component is a [`walking_component::Advanceable`]:
//! `initialise(parameters)` / set inputs / `advance()` / outputs; each module documents its
//! parameter table (name, unit, default).
#![allow(non_snake_case)] // frame notation in names (p_W_dcm, J_W_lsole)

pub mod dcm;
pub mod dense_qp;
pub mod error;
mod kernels;
pub mod wbc;
pub mod zmp_com;

pub use dcm::{DcmController, DcmControllerInputs, DcmControllerOutput, DcmControllerParameters};
pub use dense_qp::{DenseQp, DenseQpError, DenseQpStats};
pub use error::ControlError;
pub use walking_component::Advanceable;
pub use wbc::{
    ComInputs, CopRectangle, FootInputs, OrientationInputs, QpFormulation, WbcFault, WbcInputs,
    WbcOutputs, WbcParameters, WbcSolver, WbcStatus, WholeBodyQp, LEFT, NUM_FEET, RIGHT,
};
pub use zmp_com::{
    SupportPolygon, ZmpComController, ZmpComControllerInputs, ZmpComControllerOutput,
    ZmpComControllerParameters, SUPPORT_MAX_POINTS,
};
