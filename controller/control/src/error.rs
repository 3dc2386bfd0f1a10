//! Error type of the control layers.

use thiserror::Error;

/// Errors of the control components. Each message names the offending parameter or input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControlError {
    /// A parameter is out of its table entry's range (names it, its range and unit).
    #[error(transparent)]
    Parameter(#[from] walking_parameters::Invalid),
    /// A component-internal parameter (not in the table) is out of its valid range (or not
    /// finite), or parameters are inconsistent.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name as in the component's parameter table.
        name: &'static str,
        /// Offending value (first offending element for vectors).
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A vector or matrix parameter/input has the wrong size.
    #[error("`{name}` has dimension {actual}, expected {expected}")]
    Dimension {
        /// Parameter or input name.
        name: &'static str,
        /// Expected size (rows × cols flattened as rows*cols for matrices, or length).
        expected: usize,
        /// Actual size.
        actual: usize,
    },
    /// A component was advanced before its inputs were set.
    #[error("`{0}` was not set before advance()")]
    InputNotSet(&'static str),
    /// An input contains NaN or infinity.
    #[error("input `{0}` is not finite")]
    NonFiniteInput(&'static str),
    /// The QP solver could not be set up (problem data rejected by clarabel).
    #[error("QP setup failed: {0}")]
    SolverSetup(String),
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), ControlError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ControlError::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}

/// Checks every element of `values` with `check`.
pub(crate) fn each(
    name: &'static str,
    values: &[f64],
    check: fn(&'static str, f64) -> Result<(), ControlError>,
) -> Result<(), ControlError> {
    values.iter().try_for_each(|&v| check(name, v))
}

/// `Err(NonFiniteInput(name))` unless both components of the input `v` are finite.
pub(crate) fn finite_input(
    name: &'static str,
    v: &nalgebra::Vector2<f64>,
) -> Result<(), ControlError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFiniteInput(name))
    }
}
