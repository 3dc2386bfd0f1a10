//! Errors of the walking controller and its node.

use std::time::Duration;

use thiserror::Error;

use crate::config::ConfigError;

/// Errors of [`crate::WalkingController`]; each names the bad input or parameter.
#[derive(Debug, Error)]
pub enum ControllerError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("robot description: {0}")]
    Description(#[from] robot_description::DescriptionError),
    #[error("model: {0}")]
    Model(#[from] icub_model::ModelError),
    #[error("planner: {0}")]
    Trajectory(#[from] walking_trajectory::TrajectoryError),
    #[error("control layer: {0}")]
    Control(#[from] walking_control::ControlError),
    #[error("initial posture: {0}")]
    Posture(String),
    /// The state has the wrong number of joints.
    #[error("robot state of tick {tick} has {got} joints, expected {expected}")]
    WrongJointCount {
        tick: i64,
        got: usize,
        expected: usize,
    },
    /// A state field is NaN or infinite: no torques are computed from it.
    #[error(
        "robot state of tick {tick}: {field}[{index}] = {value} is not finite; state rejected"
    )]
    NonFiniteState {
        tick: i64,
        field: &'static str,
        index: usize,
        value: f64,
    },
    /// The state's tick does not follow the last accepted one.
    #[error(
        "robot state of tick {tick} is out of sequence (last accepted tick {last}); state rejected"
    )]
    OutOfSequence { tick: i64, last: i64 },
}

/// Errors of the LCM node side ([`crate::lockstep::LockstepSession`]).
#[derive(Debug, Error)]
pub enum NodeError {
    #[error("LCM on '{url}': {source}")]
    Lcm {
        url: String,
        source: lcm_transport::LcmError,
    },
    #[error(
        "no robot state on channel '{channel}' of {url} within {waited:?}: start the simulator node \
         (`icub-dynamics --url '{url}'`, same prefix) on that URL"
    )]
    SimulatorTimeout {
        url: String,
        channel: String,
        waited: Duration,
    },
    #[error("posture has {got} joints, expected {expected}")]
    PostureSize { got: usize, expected: usize },
    #[error(transparent)]
    Controller(#[from] ControllerError),
}
