//! The walking joint order.

/// The 23 joints the iCub walking controllers actuate, in the order used by every joint vector
/// of the system (LCM messages `robot_state_t`, the model's generalised coordinates after the
/// floating base, torque commands, the simulator's actuators).
#[rustfmt::skip]
pub const WALKING_JOINTS: [&str; 23] = [
    "torso_pitch", "torso_roll", "torso_yaw",
    "l_shoulder_pitch", "l_shoulder_roll", "l_shoulder_yaw", "l_elbow",
    "r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow",
    "l_hip_pitch", "l_hip_roll", "l_hip_yaw", "l_knee", "l_ankle_pitch", "l_ankle_roll",
    "r_hip_pitch", "r_hip_roll", "r_hip_yaw", "r_knee", "r_ankle_pitch", "r_ankle_roll",
];
