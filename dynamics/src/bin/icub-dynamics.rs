//! `icub-dynamics`: the MuJoCo iCub simulator node over LCM. See `--help`.

use anyhow::{bail, Context, Result};
use icub_dynamics::node::{Mode, Node, NodeConfig};
use icub_dynamics::sim::Disturbance;

const HELP: &str = "\
icub-dynamics: MuJoCo simulator of the iCub (floating base, 23 torque-driven joints) over LCM

USAGE: icub-dynamics [OPTIONS]

OPTIONS (command-line values override the config file):
  --config FILE          TOML config (keys: url, prefix, mode, command_timeout, controller_timeout,
                         fallback_damping, realtime_factor, republish_interval, status_interval, max_ticks,
                         allow_foreign_control,
                         [sim], [sim.model],
                         [sim.initial_posture], [[sim.disturbances]])
  --url URL              LCM URL (default udpm://239.255.76.67:7667?ttl=0)
  --prefix P             channel prefix (default \"\")
  --mode M               lockstep (default) | realtime
  --timeout S            real-time mode: command timeout before joint damping [s] (default 0.05)
  --controller-timeout S no command for S [s] wall: report \"controller gone\" (default 2)
  --republish S          lockstep: re-send an unanswered state every S [s] wall (default 0.004)
  --status-interval N    SIM_STATUS every N ticks and on every change of its content (default 1)
  --damping D            fallback joint damping [N m s/rad] (default 2)
  --realtime-factor F    real-time mode: simulated seconds per wall second (default 1)
  --fall-height H        base height below which the robot has fallen [m] (default 0.35)
  --urdf PATH            iCubGazeboV2_5 URDF (default: $ICUB_URDF, then .venv/share/iCub/...)
  --posture J=V[,J=V..]  initial joint positions [rad] (adds to / overrides the config's)
  --push LINK:FX,FY,FZ:TX,TY,TZ:START:DURATION
                         scheduled world-frame wrench [N, N m] on LINK at its frame origin
                         from START for DURATION [s]; repeatable
  --max-ticks N          stop after N steps
  --allow-foreign-control
                         accept SET_MODE and SHUTDOWN of a session from any sender, not only from
                         the sender of its RESET (for an operator's tool)
  --print-mjcf           print the generated MJCF and exit
  --print-config         print the effective config as TOML and exit
  -h, --help             this text
";

fn floats(s: &str, n: usize, what: &str) -> Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .with_context(|| format!("{what}: '{x}' is not a number"))
        })
        .collect::<Result<_>>()?;
    if v.len() != n {
        bail!("{what}: expected {n} comma-separated numbers, got '{s}'");
    }
    Ok(v)
}

fn parse_push(s: &str) -> Result<Disturbance> {
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() != 5 {
        bail!("--push '{s}': expected LINK:FX,FY,FZ:TX,TY,TZ:START:DURATION");
    }
    let f = floats(parts[1], 3, "--push force")?;
    let t = floats(parts[2], 3, "--push torque")?;
    Ok(Disturbance {
        link: parts[0].to_string(),
        force: [f[0], f[1], f[2]],
        torque: [t[0], t[1], t[2]],
        start_time: floats(parts[3], 1, "--push start")?[0],
        duration: floats(parts[4], 1, "--push duration")?[0],
    })
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut config = NodeConfig::default();
    // The config file first, so that the other options override it.
    if let Some(i) = args.iter().position(|a| a == "--config") {
        let path = args.get(i + 1).context("--config needs a file")?;
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read config file '{path}'"))?;
        config = NodeConfig::from_toml(&text, path)?;
    }
    let (mut print_mjcf, mut print_config) = (false, false);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || it.next().with_context(|| format!("{a} needs a value"));
        match a.as_str() {
            "-h" | "--help" => {
                print!("{HELP}");
                return Ok(());
            }
            "--config" => {
                value()?;
            }
            "--url" => config.url = value()?.clone(),
            "--prefix" => config.prefix = value()?.clone(),
            "--mode" => {
                config.mode = match value()?.as_str() {
                    "lockstep" => Mode::Lockstep,
                    "realtime" => Mode::Realtime,
                    m => bail!("--mode '{m}': expected lockstep or realtime"),
                }
            }
            "--timeout" => config.command_timeout = floats(value()?, 1, "--timeout")?[0],
            "--controller-timeout" => {
                config.controller_timeout = floats(value()?, 1, "--controller-timeout")?[0]
            }
            "--republish" => config.republish_interval = floats(value()?, 1, "--republish")?[0],
            "--status-interval" => {
                let v = value()?;
                config.status_interval = v
                    .parse()
                    .with_context(|| format!("--status-interval '{v}': expected ticks >= 1"))?;
            }
            "--damping" => config.fallback_damping = floats(value()?, 1, "--damping")?[0],
            "--realtime-factor" => {
                config.realtime_factor = floats(value()?, 1, "--realtime-factor")?[0]
            }
            "--fall-height" => config.sim.fall_height = floats(value()?, 1, "--fall-height")?[0],
            "--urdf" => config.sim.model.urdf = Some(value()?.into()),
            "--posture" => {
                for kv in value()?.split(',') {
                    let (k, v) = kv
                        .split_once('=')
                        .with_context(|| format!("--posture: '{kv}' is not JOINT=VALUE"))?;
                    config
                        .sim
                        .initial_posture
                        .insert(k.trim().to_string(), floats(v, 1, "--posture")?[0]);
                }
            }
            "--push" => config.sim.disturbances.push(parse_push(value()?)?),
            "--max-ticks" => {
                let v = value()?;
                config.max_ticks = Some(v.parse().with_context(|| format!("--max-ticks '{v}'"))?);
            }
            "--allow-foreign-control" => config.allow_foreign_control = true,
            "--print-mjcf" => print_mjcf = true,
            "--print-config" => print_config = true,
            other => bail!("unknown option '{other}' (see --help)"),
        }
    }
    if print_config {
        print!("{}", toml::to_string(&config)?);
        return Ok(());
    }
    if print_mjcf {
        print!("{}", icub_dynamics::mjcf::generate(&config.sim.model)?.xml);
        return Ok(());
    }
    let mut node = Node::new(config.clone())?;
    eprintln!(
        "icub-dynamics: '{}': {} joints, {:.3} kg, url {}, prefix '{}', mode {:?}",
        node.name(),
        node.simulator().joint_names().len(),
        node.simulator().total_mass(),
        config.url,
        config.prefix,
        config.mode
    );
    let exit = node.run()?;
    let c = node.counters();
    eprintln!(
        "icub-dynamics: exit {exit:?} at tick {}; states sent {}, re-sent {}, commands lost {}, \
         duplicate commands {}, queue drops {}, rejected commands {}, wrong tick {}, wrong session {}, \
         foreign commands {}, rejected disturbances {}, rejected controls {}, undecodable {}",
        node.simulator().state().tick,
        c.states_sent,
        c.resent_states,
        c.commands_lost,
        c.duplicate_commands,
        node.queue_drops(),
        c.rejected_commands,
        c.wrong_tick_commands,
        c.wrong_session_messages,
        c.foreign_commands,
        c.rejected_disturbances,
        c.rejected_controls,
        c.undecodable_messages
    );
    Ok(())
}
