//! The LCM node around [`Simulator`]: lockstep and real-time modes.
//!
//! Channels (`lcm_types::channels`, each under the configured prefix):
//! - publishes `ROBOT_STATE` (`walking.robot_state_t`) then `SIM_STATUS` (`walking.sim_status_t`)
//!   every tick;
//! - subscribes `TORQUE_COMMAND` (`walking.joint_torque_command_t`), `DISTURBANCE`
//!   (`walking.disturbance_t`), `SIM_CONTROL` (`walking.sim_control_t`).
//!
//! Lockstep (default): the state of tick k is published; the node advances exactly one step
//! when a command with `tick == k` arrives (then publishes k+1). Commands for another tick are
//! ignored and counted (`wrong_tick_commands`). A command with a NaN/inf torque or a wrong
//! size is rejected (`rejected_commands`, `fault`), and the previous valid command is applied
//! for that step. While waiting, the state of tick k is re-published every
//! `republish_interval` seconds of wall time (so a controller that starts late gets it).
//! The simulation depends only on the command stream: bit-identical states for identical commands.
//!
//! Real-time: one step per `timestep / realtime_factor` of wall time. The newest valid
//! command (tick <= k) is held; when none arrived for `command_timeout` seconds, the joints
//! are damped (tau = -fallback_damping * qdot) and the status says `damping_fallback`.
//!
//! Parameters ([`NodeConfig`]):
//!
//! | name | unit | default |
//! |---|---|---|
//! | `url` | LCM URL | `udpm://239.255.76.67:7667?ttl=0` |
//! | `prefix` | - | "" |
//! | `mode` | "lockstep" / "realtime" | lockstep |
//! | `command_timeout` | s (wall) | 0.05 |
//! | `fallback_damping` | N m s/rad | 2.0 |
//! | `realtime_factor` | - | 1.0 |
//! | `republish_interval` | s (wall) | 0.5 |
//! | `max_ticks` | ticks | none (run until SHUTDOWN) |
//! | `sim` | [`SimConfig`] | defaults |

use std::time::{Duration, Instant};

use lcm_transport::{Lcm, LcmError, MessageQueue};
use lcm_types::channels;
use lcm_types::walking::{
    Disturbance as DisturbanceMsg, Imu as ImuMsg, JointTorqueCommand, RobotState, SimControl,
    SimStatus, SoleWrench as SoleWrenchMsg,
};
use serde::{Deserialize, Serialize};

use crate::sim::{Disturbance, SimConfig, SimError, SimState, Simulator, SoleWrench};

/// Simulation mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    Lockstep,
    Realtime,
}

impl Mode {
    fn code(self) -> i8 {
        match self {
            Mode::Lockstep => SimControl::MODE_LOCKSTEP,
            Mode::Realtime => SimControl::MODE_REALTIME,
        }
    }
}

/// Node parameters (see the module table). TOML: these keys at top level, `[sim]`,
/// `[sim.model]`, `[sim.initial_posture]`, `[[sim.disturbances]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NodeConfig {
    pub url: String,
    pub prefix: String,
    pub mode: Mode,
    pub command_timeout: f64,
    pub fallback_damping: f64,
    pub realtime_factor: f64,
    pub republish_interval: f64,
    pub max_ticks: Option<u64>,
    pub sim: SimConfig,
}

impl Default for NodeConfig {
    fn default() -> Self {
        NodeConfig {
            url: lcm_transport::udpm_url(7667),
            prefix: String::new(),
            mode: Mode::Lockstep,
            command_timeout: 0.05,
            fallback_damping: 2.0,
            realtime_factor: 1.0,
            republish_interval: 0.5,
            max_ticks: None,
            sim: SimConfig::default(),
        }
    }
}

/// Errors of the node.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Lcm(#[from] LcmError),
    #[error("config file '{path}': {message}")]
    Config { path: String, message: String },
    #[error("invalid node parameter {name} = {value}: {reason}")]
    Parameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
}

impl NodeConfig {
    /// Parses a TOML config (`path` only labels errors).
    pub fn from_toml(text: &str, path: &str) -> Result<Self, NodeError> {
        toml::from_str(text).map_err(|e| NodeError::Config {
            path: path.to_string(),
            message: e.to_string(),
        })
    }
}

/// Why `run` returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    Shutdown,
    MaxTicks,
}

/// Counters of the node (also in the status message).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Counters {
    pub rejected_commands: i32,
    pub wrong_tick_commands: i32,
    pub undecodable_messages: u64,
    pub fault: String,
}

/// The simulator node.
pub struct Node {
    lcm: Lcm,
    sim: Simulator,
    config: NodeConfig,
    mode: Mode,
    ch_state: String,
    ch_status: String,
    commands: MessageQueue<JointTorqueCommand>,
    controls: MessageQueue<SimControl>,
    disturbances: MessageQueue<DisturbanceMsg>,
    state_msg: RobotState,
    status_msg: SimStatus,
    held: Vec<f64>,
    tau: Vec<f64>,
    counters: Counters,
    damping_fallback: bool,
    ticks_run: u64,
    /// Real-time mode: wall-clock deadline of the last tick, and arrival of the last valid command.
    rt_deadline: Option<Instant>,
    last_rt_command: Option<Instant>,
}

fn sole_msg(w: &SoleWrench) -> SoleWrenchMsg {
    SoleWrenchMsg {
        force: w.force,
        torque: w.torque,
        in_contact: w.in_contact,
    }
}

/// Writes the state message the node publishes for `s` into `m` (no allocation once `m`'s joint
/// vectors have the capacity). Also used by in-process closed loops that skip LCM.
pub fn fill_state_message(s: &SimState, m: &mut RobotState) {
    m.utime = (s.time * 1e6).round() as i64;
    m.tick = s.tick;
    m.sim_time = s.time;
    m.base_position = s.base_position;
    m.base_orientation = s.base_orientation;
    m.base_linear_velocity = s.base_linear_velocity;
    m.base_angular_velocity = s.base_angular_velocity;
    m.num_joints = s.joint_positions.len() as i32;
    m.joint_positions.clear();
    m.joint_positions.extend_from_slice(&s.joint_positions);
    m.joint_velocities.clear();
    m.joint_velocities.extend_from_slice(&s.joint_velocities);
    m.left_sole = sole_msg(&s.left_sole);
    m.right_sole = sole_msg(&s.right_sole);
    m.imu = ImuMsg {
        orientation: s.imu.orientation,
        angular_velocity: s.imu.angular_velocity,
        linear_acceleration: s.imu.linear_acceleration,
    };
}

impl Node {
    /// Builds the simulator and subscribes.
    pub fn new(config: NodeConfig) -> Result<Self, NodeError> {
        for (name, value) in [
            ("command_timeout", config.command_timeout),
            ("realtime_factor", config.realtime_factor),
            ("republish_interval", config.republish_interval),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(NodeError::Parameter {
                    name,
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        if !(config.fallback_damping.is_finite() && config.fallback_damping >= 0.0) {
            return Err(NodeError::Parameter {
                name: "fallback_damping",
                value: config.fallback_damping,
                reason: "must be finite and >= 0",
            });
        }
        let sim = Simulator::new(&config.sim)?;
        let lcm = Lcm::new(&config.url)?;
        let p = &config.prefix;
        let commands = lcm.subscribe_queue(&channels::channel(p, channels::TORQUE_COMMAND), 64)?;
        let controls = lcm.subscribe_queue(&channels::channel(p, channels::SIM_CONTROL), 16)?;
        let disturbances = lcm.subscribe_queue(&channels::channel(p, channels::DISTURBANCE), 64)?;
        let n = sim.joint_names().len();
        let state_msg = RobotState {
            num_joints: n as i32,
            joint_positions: vec![0.0; n],
            joint_velocities: vec![0.0; n],
            ..RobotState::default()
        };
        let status_msg = SimStatus {
            num_joints: n as i32,
            joint_names: sim.joint_names().to_vec(),
            ..SimStatus::default()
        };
        Ok(Node {
            ch_state: channels::channel(p, channels::ROBOT_STATE),
            ch_status: channels::channel(p, channels::SIM_STATUS),
            mode: config.mode,
            lcm,
            sim,
            config,
            commands,
            controls,
            disturbances,
            state_msg,
            status_msg,
            held: vec![0.0; n],
            tau: vec![0.0; n],
            counters: Counters::default(),
            damping_fallback: false,
            ticks_run: 0,
            rt_deadline: None,
            last_rt_command: None,
        })
    }

    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }
    pub fn counters(&self) -> &Counters {
        &self.counters
    }
    pub fn mode(&self) -> Mode {
        self.mode
    }

    fn publish(&mut self) -> Result<(), NodeError> {
        let s = self.sim.state();
        fill_state_message(s, &mut self.state_msg);
        self.lcm.publish(&self.ch_state, &self.state_msg)?;
        let st = &mut self.status_msg;
        st.utime = self.state_msg.utime;
        st.tick = s.tick;
        st.mode = self.mode.code();
        let fall = self.sim.fall_status();
        st.fallen = fall.fallen;
        if st.fall_reason != fall.reason {
            st.fall_reason.clone_from(&fall.reason);
        }
        st.damping_fallback = self.damping_fallback;
        st.rejected_commands = self.counters.rejected_commands;
        st.wrong_tick_commands = self.counters.wrong_tick_commands;
        if st.fault != self.counters.fault {
            st.fault.clone_from(&self.counters.fault);
        }
        self.lcm.publish(&self.ch_status, &self.status_msg)?;
        Ok(())
    }

    fn set_fault(&mut self, fault: String) {
        eprintln!("icub-dynamics: {fault}");
        self.counters.fault = fault;
    }

    /// Handles SIM_CONTROL and DISTURBANCE messages; returns true on SHUTDOWN.
    fn handle_side_channels(&mut self) -> bool {
        while let Some(msg) = self.disturbances.pop() {
            match msg {
                Ok(d) => {
                    let d = Disturbance {
                        link: d.link,
                        force: d.force,
                        torque: d.torque,
                        start_time: d.start_time,
                        duration: d.duration,
                    };
                    if let Err(e) = self.sim.add_disturbance(&d) {
                        self.set_fault(format!("disturbance rejected: {e}"));
                    }
                }
                Err(e) => {
                    self.counters.undecodable_messages += 1;
                    self.set_fault(format!("undecodable disturbance: {e}"));
                }
            }
        }
        while let Some(msg) = self.controls.pop() {
            let c = match msg {
                Ok(c) => c,
                Err(e) => {
                    self.counters.undecodable_messages += 1;
                    self.set_fault(format!("undecodable sim_control: {e}"));
                    continue;
                }
            };
            match c.command {
                SimControl::RESET => {
                    let posture =
                        (c.num_joints > 0).then_some(c.initial_joint_positions.as_slice());
                    match self.sim.reset(posture) {
                        Ok(()) => {
                            self.counters = Counters::default();
                            self.held.iter_mut().for_each(|t| *t = 0.0);
                            self.damping_fallback = false;
                        }
                        Err(e) => self.set_fault(format!("reset rejected: {e}")),
                    }
                }
                SimControl::SET_MODE => match c.mode {
                    SimControl::MODE_LOCKSTEP => self.mode = Mode::Lockstep,
                    SimControl::MODE_REALTIME => {
                        self.mode = Mode::Realtime;
                        self.rt_deadline = None;
                        // the held command counts as fresh when real time starts
                        self.last_rt_command = Some(Instant::now());
                    }
                    other => {
                        self.set_fault(format!("sim_control SET_MODE with unknown mode {other}"))
                    }
                },
                SimControl::SHUTDOWN => return true,
                other => self.set_fault(format!("sim_control with unknown command {other}")),
            }
        }
        false
    }

    /// Validates a command answering the current tick into `self.held`. Returns false (and
    /// counts it) when rejected; `self.held` then keeps the previous command.
    fn accept(&mut self, cmd: &JointTorqueCommand) -> bool {
        let n = self.held.len();
        let bad = if cmd.torques.len() != n || cmd.num_joints as usize != n {
            Some(format!(
                "command for tick {} rejected: {} torques (num_joints {}), expected {n}",
                cmd.tick,
                cmd.torques.len(),
                cmd.num_joints
            ))
        } else {
            cmd.torques.iter().position(|t| !t.is_finite()).map(|i| {
                format!(
                    "command for tick {} rejected: torque for joint '{}' is {}",
                    cmd.tick,
                    self.sim.joint_names()[i],
                    cmd.torques[i]
                )
            })
        };
        match bad {
            Some(f) => {
                self.counters.rejected_commands += 1;
                self.set_fault(f);
                false
            }
            None => {
                self.held.copy_from_slice(&cmd.torques);
                true
            }
        }
    }

    fn advance(&mut self, damped: bool) -> Result<(), NodeError> {
        if damped {
            let d = self.config.fallback_damping;
            for (t, v) in self.tau.iter_mut().zip(&self.sim.state().joint_velocities) {
                *t = -d * v;
            }
        } else {
            self.tau.copy_from_slice(&self.held);
        }
        match self.sim.step(&self.tau) {
            Ok(()) => {}
            Err(SimError::Diverged { .. }) => {
                // MuJoCo reset its data: put the robot back at its initial posture.
                self.set_fault("simulation diverged; reset to the initial posture".to_string());
                self.sim.reset(None)?;
            }
            Err(e) => return Err(e.into()),
        }
        self.ticks_run += 1;
        Ok(())
    }

    fn done(&self) -> bool {
        self.config.max_ticks.is_some_and(|m| self.ticks_run >= m)
    }

    /// Runs until SHUTDOWN or `max_ticks`.
    pub fn run(&mut self) -> Result<Exit, NodeError> {
        self.publish()?;
        loop {
            if self.done() {
                return Ok(Exit::MaxTicks);
            }
            let exit = match self.mode {
                Mode::Lockstep => self.lockstep_tick()?,
                Mode::Realtime => self.realtime_tick()?,
            };
            if let Some(e) = exit {
                return Ok(e);
            }
        }
    }

    /// Waits for the command answering the current tick, steps, publishes.
    fn lockstep_tick(&mut self) -> Result<Option<Exit>, NodeError> {
        let republish = Duration::from_secs_f64(self.config.republish_interval);
        let mut last_publish = Instant::now();
        loop {
            self.lcm.handle_timeout(Duration::from_millis(100))?;
            // drain everything that is already there
            while self.lcm.handle_pending()? > 0 {}
            let tick_before = self.sim.state().tick;
            if self.handle_side_channels() {
                return Ok(Some(Exit::Shutdown));
            }
            if self.sim.state().tick != tick_before || self.mode != Mode::Lockstep {
                // reset or mode change: publish the new state and let run() dispatch.
                self.publish()?;
                return Ok(None);
            }
            let k = self.sim.state().tick;
            let mut stepped = false;
            while let Some(msg) = self.commands.pop() {
                let cmd = match msg {
                    Ok(c) => c,
                    Err(e) => {
                        self.counters.undecodable_messages += 1;
                        self.counters.rejected_commands += 1;
                        self.set_fault(format!("undecodable torque command: {e}"));
                        continue;
                    }
                };
                if stepped || cmd.tick != k {
                    self.counters.wrong_tick_commands += 1;
                    continue;
                }
                self.accept(&cmd);
                self.advance(false)?;
                stepped = true;
            }
            if stepped {
                self.publish()?;
                return Ok(None);
            }
            if last_publish.elapsed() >= republish {
                self.publish()?;
                last_publish = Instant::now();
            }
        }
    }

    /// One real-time tick: waits until its wall-clock deadline while handling messages.
    fn realtime_tick(&mut self) -> Result<Option<Exit>, NodeError> {
        let period = Duration::from_secs_f64(self.sim.timestep() / self.config.realtime_factor);
        let timeout = Duration::from_secs_f64(self.config.command_timeout);
        // Deadlines on a fixed grid (no drift); re-anchored when more than 50 ms late.
        let now = Instant::now();
        let deadline = match self.rt_deadline {
            Some(d) if now.saturating_duration_since(d) < Duration::from_millis(50) => d + period,
            _ => now + period,
        };
        self.rt_deadline = Some(deadline);
        // Wait for this tick's deadline, handling messages as they come.
        loop {
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            let left = deadline - now;
            if left >= Duration::from_millis(1) {
                self.lcm
                    .handle_timeout(left - Duration::from_micros(left.as_micros() as u64 % 1000))?;
            } else {
                self.lcm.handle_pending()?;
                std::thread::sleep(left);
            }
        }
        while self.lcm.handle_pending()? > 0 {}
        let tick_before = self.sim.state().tick;
        if self.handle_side_channels() {
            return Ok(Some(Exit::Shutdown));
        }
        if self.sim.state().tick != tick_before {
            self.publish()?;
            return Ok(None);
        }
        let k = self.sim.state().tick;
        while let Some(msg) = self.commands.pop() {
            match msg {
                Ok(cmd) if cmd.tick <= k => {
                    if self.accept(&cmd) {
                        self.last_rt_command = Some(Instant::now());
                    }
                }
                Ok(_) => self.counters.wrong_tick_commands += 1,
                Err(e) => {
                    self.counters.undecodable_messages += 1;
                    self.counters.rejected_commands += 1;
                    self.set_fault(format!("undecodable torque command: {e}"));
                }
            }
        }
        let age = self.last_rt_command.map(|t| t.elapsed());
        self.damping_fallback = age.map_or(true, |a| a > timeout);
        self.advance(self.damping_fallback)?;
        self.publish()?;
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn example_config_parses() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/config/example.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let c = NodeConfig::from_toml(&text, path).unwrap();
        assert_eq!(c.mode, Mode::Lockstep);
        assert_eq!(c.sim.disturbances.len(), 1);
        assert_eq!(c.sim.disturbances[0].force, [0.0, 50.0, 0.0]);
        assert_eq!(c.sim.model, crate::mjcf::ModelConfig::default());
        assert_eq!(c.sim.initial_posture, SimConfig::default().initial_posture);
    }

    #[test]
    fn config_errors_name_the_key() {
        let err = NodeConfig::from_toml("mode = \"fast\"", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("x.toml") && err.contains("fast"), "{err}");
        let err = NodeConfig::from_toml("[sim]\nfall_hieght = 0.3", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("fall_hieght"), "{err}");
    }
}
