//! `lcm-echo URL IN OUT [IDLE_EXIT_S]`: republishes every message received on channel `IN`
//! on channel `OUT`, byte for byte. Exits after `IDLE_EXIT_S` seconds (default 30) without a
//! message, so a forgotten child never lingers. Used by the round-trip benchmark and tests.

use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use lcm_transport::Lcm;

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 || args.len() > 5 {
        return Err(format!(
            "usage: {} URL IN_CHANNEL OUT_CHANNEL [IDLE_EXIT_S]",
            args[0]
        ));
    }
    let (url, input, output) = (&args[1], &args[2], &args[3]);
    let idle: f64 = match args.get(4) {
        Some(s) => s
            .parse()
            .map_err(|_| format!("IDLE_EXIT_S {s:?} is not a number"))?,
        None => 30.0,
    };
    let idle = Duration::try_from_secs_f64(idle).map_err(|e| format!("IDLE_EXIT_S {idle}: {e}"))?;
    let lcm = Lcm::new(url).map_err(|e| e.to_string())?;
    // Received payloads, reused buffers: the handler copies, the loop republishes.
    let inbox: Arc<Mutex<Vec<Vec<u8>>>> = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&inbox);
    let _sub = lcm
        .subscribe_raw(input, move |m| {
            let mut inbox = sink.lock().unwrap_or_else(|p| p.into_inner());
            inbox.push(m.data.to_vec());
        })
        .map_err(|e| e.to_string())?;
    let mut outbox = Vec::new();
    let mut last = Instant::now();
    loop {
        if lcm
            .handle_timeout(Duration::from_millis(100))
            .map_err(|e| e.to_string())?
        {
            last = Instant::now();
        } else if last.elapsed() > idle {
            return Ok(());
        }
        std::mem::swap(
            &mut outbox,
            &mut *inbox.lock().unwrap_or_else(|p| p.into_inner()),
        );
        for payload in outbox.drain(..) {
            lcm.publish_raw(output, &payload)
                .map_err(|e| e.to_string())?;
        }
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lcm-echo: {e}");
            ExitCode::FAILURE
        }
    }
}
