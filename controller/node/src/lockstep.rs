//! LCM client side of the lockstep protocol of the dynamics node (`icub-dynamics`), used by the
//! `walking-controller` binary and by the FMU.
//!
//! Channels (under `LcmConfig::prefix`): subscribes `ROBOT_STATE`, `SIM_STATUS`; publishes
//! `TORQUE_COMMAND` (answering the tick of each state), `TELEMETRY` (every answered tick),
//! `SIM_CONTROL` (RESET), `DISTURBANCE`.
//!
//! [`LockstepSession::step`] answers each new state exactly once:
//! * a state with the tick just answered (the simulator re-publishes unanswered states) is ignored;
//! * a state the controller rejects (NaN, out of sequence) gets no torques computed from it: a
//!   newer-tick state is answered with the last valid torques (so the lockstep simulator goes
//!   on), an older-tick one is not answered; both are reported ([`TickReport::fault`], telemetry).
//!
//! It also works against the real-time mode of the simulator (answers the newest state).

use std::time::{Duration, Instant};

use lcm_transport::{Latest, Lcm, LcmError};
use lcm_types::channels;
pub use lcm_types::walking::{Disturbance, SimStatus};
use lcm_types::walking::{JointTorqueCommand, RobotState, SimControl};

use crate::config::LcmConfig;
use crate::controller::WalkingController;
use crate::error::NodeError;

/// What one [`LockstepSession::step`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct TickReport {
    /// Tick of the state handled.
    pub tick: i64,
    /// Simulation time of that state [s].
    pub sim_time: f64,
    /// A torque command was published for it.
    pub answered: bool,
    /// The controller accepted the state (torques computed from it).
    pub accepted: bool,
    /// Why the state was rejected, if it was.
    pub fault: Option<String>,
    /// The simulator reports a fall (latest SIM_STATUS).
    pub fallen: bool,
}

/// Lockstep client (see the module documentation).
pub struct LockstepSession {
    lcm: Lcm,
    url: String,
    ch_state: String,
    ch_command: String,
    ch_telemetry: String,
    ch_control: String,
    ch_disturbance: String,
    states: Latest<RobotState>,
    status_rx: Latest<SimStatus>,
    state: RobotState,
    status: SimStatus,
    has_status: bool,
    pending: bool,
    fresh_reset: bool,
    last_answered: Option<i64>,
    command: JointTorqueCommand,
}

impl LockstepSession {
    /// Opens the LCM URL and subscribes; the error names the URL.
    pub fn connect(lcm: &LcmConfig) -> Result<Self, NodeError> {
        let url = lcm.url.clone();
        let err = |source: LcmError| NodeError::Lcm {
            url: lcm.url.clone(),
            source,
        };
        let l = Lcm::new(&lcm.url).map_err(err)?;
        let p = &lcm.prefix;
        let ch_state = channels::channel(p, channels::ROBOT_STATE);
        let states = l.subscribe_latest::<RobotState>(&ch_state).map_err(err)?;
        let status_rx = l
            .subscribe_latest::<SimStatus>(&channels::channel(p, channels::SIM_STATUS))
            .map_err(err)?;
        Ok(Self {
            lcm: l,
            url,
            ch_state,
            ch_command: channels::channel(p, channels::TORQUE_COMMAND),
            ch_telemetry: channels::channel(p, channels::TELEMETRY),
            ch_control: channels::channel(p, channels::SIM_CONTROL),
            ch_disturbance: channels::channel(p, channels::DISTURBANCE),
            states,
            status_rx,
            state: RobotState::default(),
            status: SimStatus::default(),
            has_status: false,
            pending: false,
            fresh_reset: false,
            last_answered: None,
            command: JointTorqueCommand::default(),
        })
    }

    fn lcm_err(&self, source: LcmError) -> NodeError {
        NodeError::Lcm {
            url: self.url.clone(),
            source,
        }
    }

    fn poll(&mut self, wait: Duration) -> Result<(), NodeError> {
        self.lcm.handle_timeout(wait).map_err(|e| self.lcm_err(e))?;
        while self.lcm.handle_pending().map_err(|e| self.lcm_err(e))? > 0 {}
        if let Some(Ok(())) = self.status_rx.take_into(&mut self.status) {
            self.has_status = true;
        }
        Ok(())
    }

    fn timeout_error(&self, waited: Duration) -> NodeError {
        NodeError::SimulatorTimeout {
            url: self.url.clone(),
            channel: self.ch_state.clone(),
            waited,
        }
    }

    /// Sends SIM_CONTROL RESET with the posture (23 joints [rad]), waits (≤ timeout) for the
    /// state of tick 0 at that posture. The next [`step`](Self::step) answers it and resets
    /// the controller's state sequence. Use a timeout above 0.5 s (the simulator's re-publish
    /// interval when it was already at tick 0).
    pub fn reset_simulator(&mut self, posture: &[f64], timeout: Duration) -> Result<(), NodeError> {
        if posture.len() != icub_model::WALKING_JOINTS.len() {
            return Err(NodeError::PostureSize {
                got: posture.len(),
                expected: icub_model::WALKING_JOINTS.len(),
            });
        }
        let msg = SimControl {
            command: SimControl::RESET,
            mode: SimControl::MODE_LOCKSTEP,
            num_joints: posture.len() as i32,
            initial_joint_positions: posture.to_vec(),
        };
        let start = Instant::now();
        let mut last_send: Option<Instant> = None;
        loop {
            // RESET is idempotent: re-send it if the simulator started after us.
            if last_send.map_or(true, |t| t.elapsed() > Duration::from_millis(700)) {
                self.lcm
                    .publish(&self.ch_control, &msg)
                    .map_err(|e| self.lcm_err(e))?;
                last_send = Some(Instant::now());
            }
            let waited = start.elapsed();
            if waited >= timeout {
                return Err(self.timeout_error(waited));
            }
            self.poll((timeout - waited).min(Duration::from_millis(20)))?;
            if let Some(Ok(())) = self.states.take_into(&mut self.state) {
                let s = &self.state;
                let at_posture = s.joint_positions.len() == posture.len()
                    && s.joint_positions
                        .iter()
                        .zip(posture)
                        .all(|(a, b)| (a - b).abs() < 1e-6)
                    && s.joint_velocities.iter().all(|v| v.abs() < 1e-9);
                if s.tick == 0 && at_posture {
                    self.pending = true;
                    self.fresh_reset = true;
                    self.last_answered = None;
                    return Ok(());
                }
            }
        }
    }

    /// Waits (≤ timeout) for the next robot state, runs one controller tick, publishes the torque
    /// command answering it and the telemetry. A timeout returns [`NodeError::SimulatorTimeout`]
    /// (its message says which node to start on which URL). Never hangs.
    pub fn step(
        &mut self,
        controller: &mut WalkingController,
        timeout: Duration,
    ) -> Result<TickReport, NodeError> {
        let start = Instant::now();
        loop {
            if !self.pending {
                let waited = start.elapsed();
                if waited >= timeout {
                    return Err(self.timeout_error(waited));
                }
                self.poll((timeout - waited).min(Duration::from_millis(10)))?;
                match self.states.take_into(&mut self.state) {
                    Some(Ok(())) => {}
                    Some(Err(_)) | None => continue, // undecodable or nothing yet
                }
                if Some(self.state.tick) == self.last_answered {
                    continue; // re-published state already answered
                }
            }
            self.pending = false;
            if self.fresh_reset {
                controller.reset();
                self.fresh_reset = false;
            }
            let result = controller.tick(&self.state);
            let tick = self.state.tick;
            let newer = self.last_answered.map_or(true, |l| tick > l);
            let answered = result.is_ok() || newer;
            if answered {
                let c = &mut self.command;
                c.utime = self.state.utime;
                c.tick = tick;
                c.num_joints = controller.torques().len() as i32;
                c.torques.clear();
                c.torques.extend_from_slice(controller.torques());
                self.lcm
                    .publish(&self.ch_command, &self.command)
                    .map_err(|e| self.lcm_err(e))?;
                self.last_answered = Some(tick);
            }
            self.lcm
                .publish(&self.ch_telemetry, controller.telemetry())
                .map_err(|e| self.lcm_err(e))?;
            return Ok(TickReport {
                tick,
                sim_time: self.state.sim_time,
                answered,
                accepted: result.is_ok(),
                fault: result.err().map(|e| e.to_string()),
                fallen: self.has_status && self.status.fallen,
            });
        }
    }

    /// The state received by [`reset_simulator`](Self::reset_simulator) that the next
    /// [`step`](Self::step) answers (and resets the controller for); None once answered.
    pub fn pending_state(&self) -> Option<&RobotState> {
        self.pending.then_some(&self.state)
    }

    /// Latest SIM_STATUS received (fallen etc.).
    pub fn last_status(&self) -> Option<&SimStatus> {
        self.has_status.then_some(&self.status)
    }

    /// Publishes a disturbance for the simulator (world-frame wrench on a link).
    pub fn send_disturbance(&self, d: &Disturbance) -> Result<(), NodeError> {
        self.lcm
            .publish(&self.ch_disturbance, d)
            .map_err(|e| self.lcm_err(e))
    }

    /// Sends SIM_CONTROL SHUTDOWN (the simulator node exits).
    pub fn shutdown_simulator(&self) -> Result<(), NodeError> {
        let msg = SimControl {
            command: SimControl::SHUTDOWN,
            ..SimControl::default()
        };
        self.lcm
            .publish(&self.ch_control, &msg)
            .map_err(|e| self.lcm_err(e))
    }

    /// The URL in use.
    pub fn url(&self) -> &str {
        &self.url
    }
}
