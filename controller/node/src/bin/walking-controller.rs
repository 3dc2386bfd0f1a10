//! `walking-controller`: the networked walking controller node. See `--help`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Parser;
use walking_controller::lockstep::Disturbance;
use walking_controller::{ControllerConfig, LockstepSession, NodeError, WalkingController};
use walking_parameters::{lcm as pl, Parameter};

/// DCM walking controller with step adaptation (iCub, torque control) over LCM.
///
/// Runs against the simulator node `icub-dynamics` (same URL and prefix), in its lockstep or
/// real-time mode: resets the simulator to the controller's crouched posture, then answers every
/// ROBOT_STATE with a TORQUE_COMMAND and publishes TELEMETRY every tick. Command-line values
/// override the config file.
#[derive(Parser)]
#[command(
    version,
    about,
    after_help = "Exit status: 0 done, 2 the robot fell, 1 error (e.g. no simulator on the URL, a second simulator \
or controller on the URL and prefix, a reset this controller did not send; the message names it)."
)]
struct Cli {
    /// Controller TOML config (every key in controller/node/config/default.toml).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Sets a parameter of the table (`gait.step_duration=0.9`); repeatable, after --config.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = table_assignment)]
    set: Vec<String>,
    /// LCM URL (default udpm://239.255.76.67:7667?ttl=0; config lcm.url).
    #[arg(long)]
    url: Option<String>,
    /// Channel prefix (default ""; config lcm.prefix).
    #[arg(long)]
    prefix: Option<String>,
    /// Walk the configured path once, then stand.
    #[arg(long)]
    walk: bool,
    /// Switch step adaptation off (config adaptation.enabled).
    #[arg(long)]
    no_adaptation: bool,
    /// Stop after S seconds of simulation time.
    #[arg(long, value_name = "S", default_value_t = 20.0, value_parser = positive)]
    duration: f64,
    /// Wait at most S seconds (wall) for each simulator state.
    #[arg(long, value_name = "S", default_value_t = 5.0, value_parser = positive)]
    timeout: f64,
    /// Lockstep: re-send the last command after S seconds (wall) without a new state (config
    /// lcm.resend_interval).
    #[arg(long, value_name = "S", value_parser = resend_interval)]
    resend: Option<f64>,
    /// Do not reset the simulator (answer its current states).
    #[arg(long)]
    no_reset: bool,
    /// World-frame force [N] on the pelvis (root_link) from START for DURATION [s] of
    /// simulation time; repeatable.
    #[arg(long, value_name = "FX,FY,FZ:START:DURATION", value_parser = parse_push)]
    push: Vec<Disturbance>,
    /// Send SHUTDOWN to the simulator at the end.
    #[arg(long)]
    shutdown_sim: bool,
    /// Print the effective config as TOML and exit.
    #[arg(long)]
    print_config: bool,
}

/// `NAME=VALUE` checked against the parameter table (the table's error text).
fn table_assignment(s: &str) -> Result<String, String> {
    ControllerConfig::default()
        .set_text(s)
        .map(|()| s.to_owned())
        .map_err(|e| e.to_string())
}

/// A number > 0.
fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x > 0.0 && x.is_finite() => Ok(x),
        _ => Err(format!("expected a number > 0, got '{s}'")),
    }
}

/// `lcm.resend_interval`, checked by its table entry.
fn resend_interval(s: &str) -> Result<f64, String> {
    match Parameter::Real(&pl::RESEND_INTERVAL).parse(s) {
        Ok(walking_parameters::ParameterValue::Real(x)) => Ok(x),
        Ok(_) => Err(format!("'{s}' is not a number")),
        Err(e) => Err(e.to_string()),
    }
}

fn parse_push(s: &str) -> Result<Disturbance> {
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() != 3 {
        bail!("expected FX,FY,FZ:START:DURATION");
    }
    let f: Vec<f64> = parts[0]
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .with_context(|| format!("--push force: '{x}' is not a number"))
        })
        .collect::<Result<_>>()?;
    if f.len() != 3 {
        bail!("--push '{s}': the force needs 3 components");
    }
    let start: f64 = parts[1]
        .parse()
        .with_context(|| format!("--push start '{}' is not a number", parts[1]))?;
    let duration: f64 = parts[2]
        .parse()
        .with_context(|| format!("--push duration '{}' is not a number", parts[2]))?;
    Ok(Disturbance {
        link: "root_link".to_string(),
        force: [f[0], f[1], f[2]],
        torque: [0.0; 3],
        start_time: start,
        duration,
        session: 0, // set by LockstepSession::send_disturbance
    })
}

/// One line of link counters (loss recovery) and the session.
fn print_link(session: &LockstepSession) {
    let c = session.counters();
    let st = session.last_status();
    eprintln!(
        "walking-controller: session {:x} with '{}'; states lost {}, commands re-sent {}, duplicate states {}, \
         queue drops {}, rejected states {}, wrong session {}, undecodable {}, seq anomalies {}; simulator: \
         states re-sent {}, commands lost {}, duplicate commands {}, queue drops {}",
        session.session(),
        session.simulator(),
        c.states_lost,
        c.resent_commands,
        c.duplicate_states,
        c.queue_drops,
        c.rejected_states,
        c.wrong_session_messages,
        c.undecodable_messages,
        c.seq_anomalies,
        st.map_or(0, |s| s.resent_states),
        st.map_or(0, |s| s.commands_lost),
        st.map_or(0, |s| s.duplicate_commands),
        st.map_or(0, |s| s.queue_drops),
    );
}

/// FNV-1a over the bits of the measured CoM, DCM and ZMP of the last tick: equal digests =
/// the same closed-loop trajectory (the simulation is deterministic in the command stream).
fn state_digest(controller: &WalkingController) -> u64 {
    let tm = controller.telemetry();
    let mut h: u64 = 0xcbf29ce484222325;
    for v in tm
        .com_measured
        .iter()
        .chain(&tm.dcm_measured)
        .chain(&tm.zmp_measured)
    {
        for b in v.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x100000001b3);
        }
    }
    h ^ (tm.tick as u64)
}

/// The configuration: the file, then `--set`, then the other options; validated.
fn configure(cli: &Cli) -> Result<ControllerConfig> {
    let mut config = match &cli.config {
        Some(path) => ControllerConfig::from_toml_file(path)?,
        None => ControllerConfig::default(),
    };
    for assignment in &cli.set {
        config.set_text(assignment)?;
    }
    if let Some(url) = &cli.url {
        config.lcm.url = url.clone();
    }
    if let Some(prefix) = &cli.prefix {
        config.lcm.prefix = prefix.clone();
    }
    if cli.no_adaptation {
        config.adaptation.enabled = false;
    }
    if let Some(resend) = cli.resend {
        config.lcm.resend_interval = resend;
    }
    config.validate()?;
    Ok(config)
}

/// The end-of-run lines: ticks, times, CoM, link counters, state digest.
fn print_summary(
    controller: &WalkingController,
    session: &LockstepSession,
    (ticks, faults, started): (u64, u64, bool),
    sim_time: f64,
    wall: f64,
) {
    let com = controller.com_measured();
    eprintln!(
        "walking-controller: {ticks} ticks, sim time {sim_time:.3} s in {wall:.2} s wall (real-time factor {:.2}), \
         walked: {started}, faults {faults}, telemetry fault count {}, CoM [{:.3}, {:.3}, {:.3}] m",
        sim_time / wall.max(1e-9),
        controller.telemetry().fault_count,
        com.x,
        com.y,
        com.z
    );
    print_link(session);
    eprintln!(
        "walking-controller: final state digest {:016x} (tick {})",
        state_digest(controller),
        controller.telemetry().tick
    );
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let config = configure(&cli)?;
    let (walk, reset, print_config, shutdown) =
        (cli.walk, !cli.no_reset, cli.print_config, cli.shutdown_sim);
    let (duration, timeout, pushes) = (cli.duration, cli.timeout, cli.push);
    if print_config {
        print!("{}", config.to_toml_string()?);
        return Ok(());
    }
    let timeout = Duration::from_secs_f64(timeout);
    let mut controller = WalkingController::new(&config)?;
    let mut session = LockstepSession::connect(&config.lcm)?;
    eprintln!(
        "walking-controller: LCM {} prefix '{}'",
        session.url(),
        config.lcm.prefix
    );
    if reset {
        session.reset_simulator(
            controller.initial_posture(),
            timeout.max(Duration::from_secs(2)),
        )?;
    }
    for p in &pushes {
        session.send_disturbance(p)?;
    }
    controller.set_walk(walk);
    let wall = Instant::now();
    let (mut ticks, mut faults, mut started) = (0u64, 0u64, false);
    // The run's own clock: ticks of accepted states since the first one × control_period (each
    // accepted state's sim_time equals its tick × control_period; a forged time is rejected).
    let dt = config.control_period;
    let mut t0 = None;
    let mut sim_time;
    let mut fallen = false;
    let mut last_logged = 0;
    loop {
        let report = match session.step(&mut controller, timeout) {
            Ok(r) => r,
            Err(e @ NodeError::Lcm { .. }) | Err(e @ NodeError::Controller(_)) => {
                return Err(e.into())
            }
            Err(e) => {
                eprintln!("walking-controller: {e}");
                print_link(&session);
                std::process::exit(1);
            }
        };
        ticks += 1;
        // A rejected state's sim_time is never taken (report.sim_time is the last accepted one).
        sim_time = report.sim_time;
        if !report.accepted && t0.is_none() {
            continue;
        }
        let tick_start = *t0.get_or_insert(report.tick);
        if let Some(f) = &report.fault {
            faults += 1;
            if faults <= 10 || faults % 1000 == 0 {
                eprintln!("walking-controller: fault #{faults}: {f}");
            }
        }
        let tm = controller.telemetry();
        if report.fault.is_none() && !tm.fault.is_empty() && tm.fault_count != last_logged {
            last_logged = tm.fault_count;
            if tm.fault_count <= 10 || tm.fault_count % 1000 == 0 {
                eprintln!(
                    "walking-controller: fault #{}: {}",
                    tm.fault_count, tm.fault
                );
            }
        }
        if controller.is_walking() {
            started = true;
            controller.set_walk(false); // one walk, then stand
        }
        if report.fallen {
            fallen = true;
            let reason = session
                .last_status()
                .map(|s| s.fall_reason.clone())
                .unwrap_or_default();
            eprintln!(
                "walking-controller: the robot fell at t = {:.3} s: {reason}",
                report.sim_time
            );
            break;
        }
        if report.tick.saturating_sub(tick_start) as f64 * dt >= duration {
            break;
        }
    }
    let w = wall.elapsed().as_secs_f64();
    print_summary(&controller, &session, (ticks, faults, started), sim_time, w);
    if shutdown {
        session.shutdown_simulator()?;
    }
    if fallen {
        std::process::exit(2);
    }
    Ok(())
}
