//! Rust to Rust across two processes over udpm loopback (port 7602), through `lcm-echo`.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{ChildGuard, Ping};
use lcm_transport::{udpm_url, Lcm};

#[test]
fn echo_process_returns_every_message() {
    let url = udpm_url(7602);
    let lcm = Lcm::new(&url).unwrap();
    let (ping_ch, pong_ch) = (
        common::unique_channel("XR_PING"),
        common::unique_channel("XR_PONG"),
    );
    let pongs = lcm.subscribe_queue::<Ping>(&pong_ch, 64).unwrap();
    let mut echo = ChildGuard(Some(
        Command::new(env!("CARGO_BIN_EXE_lcm-echo"))
            .args([url.as_str(), ping_ch.as_str(), pong_ch.as_str(), "10"])
            .stdin(Stdio::null())
            .spawn()
            .unwrap(),
    ));
    // Handshake: ping until the echo is up.
    let deadline = Instant::now() + Duration::from_secs(10);
    let first = loop {
        assert!(Instant::now() < deadline, "no echo within 10 s");
        assert!(
            echo.child().try_wait().unwrap().is_none(),
            "lcm-echo exited early"
        );
        lcm.publish(
            &ping_ch,
            &Ping {
                seq: -1,
                values: vec![],
            },
        )
        .unwrap();
        lcm.handle_timeout(Duration::from_millis(50)).unwrap();
        if let Some(p) = pongs.pop() {
            break p.unwrap();
        }
    };
    assert_eq!(first.seq, -1);
    lcm.handle_pending().unwrap();
    while pongs.pop().is_some() {}
    // Then 20 messages, each must come back intact.
    for seq in 0..20i64 {
        let sent = Ping {
            seq,
            values: (0..46).map(|i| seq as f64 * 0.5 - i as f64 / 3.0).collect(),
        };
        lcm.publish(&ping_ch, &sent).unwrap();
        let deadline = Instant::now() + Duration::from_secs(2);
        let got = loop {
            assert!(Instant::now() < deadline, "echo of seq {seq} lost");
            lcm.handle_timeout(Duration::from_millis(50)).unwrap();
            if let Some(p) = pongs.pop() {
                let p = p.unwrap();
                if p.seq >= 0 {
                    break p;
                }
            }
        };
        assert_eq!(got, sent);
    }
}
