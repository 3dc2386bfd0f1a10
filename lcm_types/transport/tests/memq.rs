//! In-process behaviour of the wrapper on `memq://` (plus one udpm loopback check, port 7600).

mod common;

use std::cell::RefCell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::Ping;
use lcm_transport::{udpm_url, DecodeError, EncodeError, Lcm, LcmError, LcmMessage};

const WAIT: Duration = Duration::from_millis(200);

fn ping(seq: i64) -> Ping {
    Ping {
        seq,
        values: vec![1.5, -2.25, f64::MAX, f64::MIN_POSITIVE, -0.0],
    }
}

#[test]
fn typed_round_trip() {
    let lcm = Lcm::new("memq://").unwrap();
    let got = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&got);
    let _sub = lcm
        .subscribe::<Ping, _>("PING", move |m| sink.lock().unwrap().push(m))
        .unwrap();
    lcm.publish("PING", &ping(7)).unwrap();
    lcm.publish("PING", &ping(8)).unwrap();
    assert!(lcm.handle_timeout(WAIT).unwrap());
    assert!(lcm.handle_timeout(WAIT).unwrap());
    assert!(
        !lcm.handle_timeout(Duration::from_millis(1)).unwrap(),
        "only two messages were published"
    );
    let got = got.lock().unwrap();
    assert_eq!(*got, vec![Ok(ping(7)), Ok(ping(8))]);
}

#[test]
fn raw_round_trip_reports_channel_and_time() {
    let lcm = Lcm::new("memq://").unwrap();
    let got = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&got);
    let _sub = lcm
        .subscribe_raw("RAW_.*", move |m| {
            sink.lock()
                .unwrap()
                .push((m.channel.to_owned(), m.data.to_vec(), m.recv_utime))
        })
        .unwrap();
    lcm.publish_raw("RAW_A", b"abc").unwrap();
    lcm.publish_raw("RAW_B", b"").unwrap();
    lcm.publish_raw("OTHER", b"zzz").unwrap();
    // memq queues only messages that have a subscriber: OTHER is not counted.
    assert_eq!(
        lcm.handle_pending().unwrap(),
        2,
        "the regex RAW_.* must not match OTHER"
    );
    let got = got.lock().unwrap();
    assert_eq!(got.len(), 2);
    assert_eq!(
        (got[0].0.as_str(), got[0].1.as_slice()),
        ("RAW_A", &b"abc"[..])
    );
    assert_eq!(
        (got[1].0.as_str(), got[1].1.as_slice()),
        ("RAW_B", &b""[..])
    );
    assert!(
        got[0].2 > 1_600_000_000_000_000,
        "recv_utime is microseconds since the epoch: {}",
        got[0].2
    );
}

#[test]
fn decode_errors_are_delivered() {
    let lcm = Lcm::new("memq://").unwrap();
    let got = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&got);
    let _sub = lcm
        .subscribe::<Ping, _>("PING", move |m| sink.lock().unwrap().push(m))
        .unwrap();
    let mut wrong = ping(1).encode().unwrap();
    wrong[7] ^= 0xff;
    lcm.publish_raw("PING", &wrong).unwrap();
    lcm.publish_raw("PING", &Ping::FINGERPRINT.to_be_bytes())
        .unwrap();
    assert_eq!(lcm.handle_pending().unwrap(), 2);
    let got = got.lock().unwrap();
    assert_eq!(
        got[0],
        Err(DecodeError::FingerprintMismatch {
            type_name: "test.ping_t",
            expected: Ping::FINGERPRINT,
            found: Ping::FINGERPRINT ^ 0xff
        })
    );
    assert!(
        matches!(got[1], Err(DecodeError::Truncated { field: "seq", .. })),
        "{:?}",
        got[1]
    );
}

#[test]
fn handler_panic_is_caught_and_lcm_still_works() {
    let lcm = Lcm::new("memq://").unwrap();
    let calls = Arc::new(AtomicUsize::new(0));
    let c = Arc::clone(&calls);
    let _bad = lcm
        .subscribe::<Ping, _>("PING", move |m| {
            c.fetch_add(1, Ordering::SeqCst);
            panic!("boom at seq {}", m.unwrap().seq);
        })
        .unwrap();
    let good = lcm.subscribe_queue::<Ping>("PING", 8).unwrap();
    assert_eq!(lcm.handler_panics(), 0);
    assert_eq!(lcm.last_handler_panic(), None);

    lcm.publish("PING", &ping(3)).unwrap();
    assert!(lcm.handle_timeout(WAIT).unwrap());
    assert_eq!(lcm.handler_panics(), 1);
    let text = lcm.last_handler_panic().unwrap();
    assert!(
        text.contains("boom at seq 3") && text.contains("PING"),
        "{text}"
    );
    assert_eq!(
        good.pop(),
        Some(Ok(ping(3))),
        "the other handler of the same message still runs"
    );

    lcm.publish("PING", &ping(4)).unwrap();
    assert!(lcm.handle_timeout(WAIT).unwrap());
    assert_eq!(lcm.handler_panics(), 2);
    assert_eq!(
        calls.load(Ordering::SeqCst),
        2,
        "the panicking handler stays subscribed"
    );
    assert!(lcm.last_handler_panic().unwrap().contains("boom at seq 4"));
    assert_eq!(good.pop(), Some(Ok(ping(4))));
}

#[test]
fn bad_url_names_the_url() {
    let err = Lcm::new("nosuchprovider://foo").unwrap_err();
    assert!(matches!(&err, LcmError::Create { url } if url == "nosuchprovider://foo"));
    assert!(
        err.to_string().contains("\"nosuchprovider://foo\""),
        "{err}"
    );
    let err = Lcm::new("not a url").unwrap_err();
    assert!(err.to_string().contains("not a url"), "{err}");
    let err = Lcm::new("memq://\0").unwrap_err();
    assert!(matches!(err, LcmError::UrlNul { .. }), "{err}");
}

#[test]
fn invalid_channels_are_rejected_with_their_name() {
    let lcm = Lcm::new("memq://").unwrap();
    let long = "C".repeat(64);
    let err = lcm.publish_raw(&long, b"x").unwrap_err();
    assert!(
        matches!(&err, LcmError::InvalidChannel { channel, .. } if *channel == long),
        "{err}"
    );
    assert!(matches!(
        lcm.publish_raw("", b"x"),
        Err(LcmError::InvalidChannel { .. })
    ));
    assert!(matches!(
        lcm.subscribe_raw("A\0B", |_| {}),
        Err(LcmError::InvalidChannel { .. })
    ));
    let err = lcm.subscribe_raw("BAD(", |_| {}).unwrap_err();
    assert!(
        matches!(&err, LcmError::Subscribe { channel, .. } if channel == "BAD("),
        "{err}"
    );
    assert!(
        lcm.publish_raw(&"C".repeat(63), b"x").is_ok(),
        "63 bytes is liblcm's limit, allowed"
    );
}

/// A message whose encoding always fails.
struct Unencodable;
impl LcmMessage for Unencodable {
    const TYPE_NAME: &'static str = "test.unencodable_t";
    const FINGERPRINT: u64 = 1;
    fn encoded_size(&self) -> usize {
        8
    }
    fn encode_into(&self, _: &mut Vec<u8>) -> Result<(), EncodeError> {
        Err(EncodeError::LengthMismatch {
            type_name: Self::TYPE_NAME,
            field: "xs",
            declared: 3,
            actual: 2,
        })
    }
    fn decode(_: &[u8]) -> Result<Self, DecodeError> {
        Ok(Unencodable)
    }
}

#[test]
fn encode_errors_name_channel_and_type() {
    let lcm = Lcm::new("memq://").unwrap();
    let err = lcm.publish("CHAN_X", &Unencodable).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("CHAN_X") && text.contains("test.unencodable_t") && text.contains("xs"),
        "{text}"
    );
    // The instance is still usable.
    lcm.publish("CHAN_X", &ping(1)).unwrap();
}

#[test]
fn dropped_subscription_stops_its_handler() {
    let lcm = Lcm::new("memq://").unwrap();
    let calls = Arc::new(AtomicUsize::new(0));
    let c = Arc::clone(&calls);
    let sub = lcm
        .subscribe_raw("X", move |_| {
            c.fetch_add(1, Ordering::SeqCst);
        })
        .unwrap();
    lcm.publish_raw("X", b"1").unwrap();
    lcm.publish_raw("X", b"2").unwrap();
    assert!(lcm.handle_timeout(WAIT).unwrap());
    assert_eq!(calls.load(Ordering::SeqCst), 1);
    drop(sub);
    assert_eq!(lcm.registered_subscriptions(), 1, "removed lazily");
    lcm.handle_pending().unwrap();
    assert_eq!(calls.load(Ordering::SeqCst), 1, "no call after the drop");
    assert_eq!(lcm.registered_subscriptions(), 0);
    lcm.publish_raw("X", b"3").unwrap();
    lcm.handle_pending().unwrap();
    assert_eq!(calls.load(Ordering::SeqCst), 1);
}

#[test]
fn explicit_unsubscribe() {
    let lcm = Lcm::new("memq://").unwrap();
    let other = Lcm::new("memq://").unwrap();
    let q = lcm.subscribe_queue::<Ping>("P", 4).unwrap();
    let foreign = other.subscribe_raw("P", |_| {}).unwrap();
    let err = lcm.unsubscribe(foreign).unwrap_err();
    assert!(matches!(err, LcmError::UnknownSubscription { .. }), "{err}");
    lcm.set_queue_capacity(q.subscription(), 5).unwrap();
    lcm.unsubscribe(q.into_subscription()).unwrap();
    assert_eq!(lcm.registered_subscriptions(), 0);
    lcm.publish("P", &ping(1)).unwrap();
    // memq drops messages nobody subscribes to: proof that liblcm forgot the subscription.
    assert!(!lcm.handle_timeout(Duration::from_millis(20)).unwrap());
}

#[test]
fn queue_keeps_the_newest_entries() {
    let lcm = Lcm::new("memq://").unwrap();
    let q = lcm.subscribe_queue::<Ping>("Q", 2).unwrap();
    let latest = lcm.subscribe_queue::<Ping>("Q", 1).unwrap();
    for seq in 0..3 {
        lcm.publish("Q", &ping(seq)).unwrap();
    }
    lcm.publish_raw("Q", b"short").unwrap();
    assert_eq!(lcm.handle_pending().unwrap(), 4);
    assert_eq!(
        (q.len(), q.capacity(), q.received(), q.overwritten()),
        (2, 2, 4, 2)
    );
    assert_eq!(q.pop(), Some(Ok(ping(2))));
    assert!(matches!(q.pop(), Some(Err(DecodeError::Truncated { .. }))));
    assert_eq!(q.pop(), None);
    assert!(
        latest.take_latest().unwrap().is_err(),
        "the latest entry is the short payload"
    );
    assert!(latest.is_empty());
    lcm.publish("Q", &ping(9)).unwrap();
    lcm.publish("Q", &ping(10)).unwrap();
    lcm.handle_pending().unwrap();
    assert_eq!(q.take_latest(), Some(Ok(ping(10))));
    assert!(q.is_empty());
}

/// A payload that fails to decode is counted on arrival, also when a later message replaces
/// it before the loop looks (a node's undecodable counter sees every one).
#[test]
fn decode_errors_are_counted_even_when_replaced() {
    let lcm = Lcm::new("memq://").unwrap();
    use lcm_types::walking::RobotState;
    let q = lcm.subscribe_queue::<Ping>("D", 1).unwrap();
    let latest = lcm.subscribe_latest::<RobotState>("D2").unwrap();
    let state = RobotState {
        tick: 7,
        ..RobotState::default()
    };
    for (channel, good) in [
        ("D", ping(1).encode().unwrap()),
        ("D2", state.encode().unwrap()),
    ] {
        lcm.publish_raw(channel, b"short").unwrap();
        lcm.publish_raw(channel, &good).unwrap();
        lcm.publish_raw(channel, &[0xff; 12]).unwrap();
        lcm.publish_raw(channel, &good).unwrap();
    }
    assert_eq!(lcm.handle_pending().unwrap(), 8);
    assert_eq!((q.decode_errors(), q.overwritten()), (2, 3));
    assert_eq!((latest.decode_errors(), latest.overwritten()), (2, 3));
    let mut out = RobotState::default();
    assert_eq!(latest.take_into(&mut out), Some(Ok(())));
    assert_eq!(out.tick, 7);
    assert_eq!(q.pop(), Some(Ok(ping(1))));
}

#[test]
fn drop_while_subscribed_is_clean() {
    let lcm = Lcm::new("memq://").unwrap();
    let q = lcm.subscribe_queue::<Ping>("D", 4).unwrap();
    let sub = lcm.subscribe_raw("D", |_| {}).unwrap();
    lcm.publish("D", &ping(1)).unwrap();
    assert!(lcm.handle_timeout(WAIT).unwrap());
    lcm.publish("D", &ping(2)).unwrap(); // still queued inside liblcm at destroy
    drop(lcm);
    // Handles outliving their Lcm stay valid and inert.
    assert_eq!(q.pop(), Some(Ok(ping(1))));
    assert_eq!(q.pop(), None);
    drop(sub);
    drop(q);

    // Same over udpm, where lcm_destroy joins liblcm's receive thread.
    let lcm = Lcm::new(&udpm_url(7601)).unwrap();
    let _sub = lcm.subscribe_raw("D", |_| {}).unwrap();
    lcm.publish_raw("D", b"x").unwrap();
    drop(lcm);
}

thread_local! {
    static CURRENT: RefCell<Option<Lcm>> = const { RefCell::new(None) };
}

#[test]
fn reentrant_calls_from_a_handler_are_refused_but_publish_works() {
    CURRENT.with(|c| *c.borrow_mut() = Some(Lcm::new("memq://").unwrap()));
    let results = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&results);
    let echoed = CURRENT.with(|c| {
        let cell = c.borrow();
        let lcm = cell.as_ref().unwrap();
        let _sub = lcm
            .subscribe_raw("IN", move |m| {
                CURRENT.with(|c| {
                    let cell = c.borrow();
                    let lcm = cell.as_ref().unwrap();
                    let mut r = sink.lock().unwrap();
                    r.push(format!(
                        "{:?}",
                        lcm.handle_timeout(Duration::ZERO)
                            .map_err(|e| e.to_string())
                    ));
                    r.push(format!(
                        "{:?}",
                        lcm.subscribe_raw("Z", |_| {})
                            .map(|_| ())
                            .map_err(|e| e.to_string())
                    ));
                    r.push(format!(
                        "{:?}",
                        lcm.publish_raw("OUT", m.data).map_err(|e| e.to_string())
                    ));
                })
            })
            .unwrap();
        let out = lcm.subscribe_queue::<Ping>("OUT", 4).unwrap();
        lcm.publish("IN", &ping(5)).unwrap();
        assert!(lcm.handle_timeout(WAIT).unwrap());
        assert!(lcm.handle_timeout(WAIT).unwrap());
        out.pop()
    });
    let results = results.lock().unwrap();
    assert!(
        results[0].contains("handle_timeout called from inside a message handler"),
        "{}",
        results[0]
    );
    assert!(
        results[1].contains("subscribe called from inside a message handler"),
        "{}",
        results[1]
    );
    assert_eq!(results[2], "Ok(())");
    assert_eq!(echoed, Some(Ok(ping(5))));
    CURRENT.with(|c| c.borrow_mut().take());
}

#[test]
fn lcm_moves_to_another_thread() {
    let lcm = Lcm::new("memq://").unwrap();
    let q = lcm.subscribe_queue::<Ping>("T", 1).unwrap();
    assert!(lcm.fileno() >= 0);
    let lcm = std::thread::spawn(move || {
        lcm.publish("T", &ping(11)).unwrap();
        assert!(lcm.handle_timeout(WAIT).unwrap());
        lcm
    })
    .join()
    .unwrap();
    assert_eq!(q.take_latest(), Some(Ok(ping(11))));
    drop(lcm);
}

#[test]
fn udpm_loopback_between_two_instances() {
    let url = udpm_url(7600);
    let rx = Lcm::new(&url).unwrap();
    let tx = Lcm::new(&url).unwrap();
    let channel = common::unique_channel("UDPM_SELF");
    let q = rx.subscribe_queue::<Ping>(&channel, 4).unwrap();
    // Publish until received: tolerant of liblcm's receive thread starting up.
    for _ in 0..50 {
        tx.publish(&channel, &ping(42)).unwrap();
        if rx.handle_timeout(Duration::from_millis(100)).unwrap() {
            break;
        }
    }
    assert_eq!(
        q.pop(),
        Some(Ok(ping(42))),
        "udpm multicast on {url} did not arrive"
    );
}

mod generated_types {
    use super::*;
    use crate::common::samples;
    use lcm_types::walking::{JointTorqueCommand, RobotState};

    #[test]
    fn typed_round_trip_of_generated_messages() {
        let lcm = Lcm::new("memq://").unwrap();
        let got = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&got);
        let _sub = lcm
            .subscribe::<RobotState, _>("ROBOT_STATE", move |m| sink.lock().unwrap().push(m))
            .unwrap();
        let cmds = lcm
            .subscribe_queue::<JointTorqueCommand>("TORQUE_COMMAND", 4)
            .unwrap();
        lcm.publish("ROBOT_STATE", &samples::robot_state()).unwrap();
        lcm.publish("TORQUE_COMMAND", &samples::joint_torque_command())
            .unwrap();
        assert_eq!(lcm.handle_pending().unwrap(), 2);
        assert_eq!(*got.lock().unwrap(), vec![Ok(samples::robot_state())]);
        assert_eq!(cmds.pop(), Some(Ok(samples::joint_torque_command())));
    }

    #[test]
    fn wrong_type_on_a_channel_is_a_fingerprint_error() {
        let lcm = Lcm::new("memq://").unwrap();
        let q = lcm.subscribe_queue::<RobotState>("ROBOT_STATE", 4).unwrap();
        lcm.publish("ROBOT_STATE", &samples::joint_torque_command())
            .unwrap();
        lcm.handle_pending().unwrap();
        assert_eq!(
            q.pop(),
            Some(Err(DecodeError::FingerprintMismatch {
                type_name: RobotState::TYPE_NAME,
                expected: RobotState::FINGERPRINT,
                found: JointTorqueCommand::FINGERPRINT,
            }))
        );
    }

    #[test]
    fn latest_keeps_only_the_newest_and_reports_decode_errors() {
        let lcm = Lcm::new("memq://").unwrap();
        let latest = lcm.subscribe_latest::<RobotState>("S").unwrap();
        let mut out = RobotState::default();
        assert_eq!(latest.take_into(&mut out), None);
        for tick in 0..3 {
            lcm.publish(
                "S",
                &RobotState {
                    tick,
                    ..samples::robot_state()
                },
            )
            .unwrap();
        }
        assert_eq!(lcm.handle_pending().unwrap(), 3);
        assert!(latest.has_new());
        assert_eq!((latest.received(), latest.overwritten()), (3, 2));
        assert_eq!(latest.take_into(&mut out), Some(Ok(())));
        assert_eq!(
            out,
            RobotState {
                tick: 2,
                ..samples::robot_state()
            }
        );
        assert_eq!(latest.take_into(&mut out), None, "taken once");
        lcm.publish_raw("S", &RobotState::FINGERPRINT.to_be_bytes())
            .unwrap();
        lcm.handle_pending().unwrap();
        assert!(matches!(
            latest.take_into(&mut out),
            Some(Err(DecodeError::Truncated { .. }))
        ));
        assert_eq!(
            out.tick, 2,
            "a failed decode leaves the caller's value untouched"
        );
    }
}

thread_local! {
    static NESTED: RefCell<Option<Lcm>> = const { RefCell::new(None) };
    static NESTED_RESULT: RefCell<String> = const { RefCell::new(String::new()) };
}

/// A message whose encoding publishes on the same `Lcm` (a pathological re-entrant call).
struct PublishesWhileEncoding;
impl LcmMessage for PublishesWhileEncoding {
    const TYPE_NAME: &'static str = "test.nested_t";
    const FINGERPRINT: u64 = 2;
    fn encoded_size(&self) -> usize {
        8
    }
    fn encode_into(&self, buf: &mut Vec<u8>) -> Result<(), EncodeError> {
        let r = NESTED.with(|c| {
            c.borrow()
                .as_ref()
                .unwrap()
                .publish("N2", &ping(1))
                .map_err(|e| e.to_string())
        });
        NESTED_RESULT.with(|s| *s.borrow_mut() = format!("{r:?}"));
        buf.extend_from_slice(&Self::FINGERPRINT.to_be_bytes());
        Ok(())
    }
    fn decode(_: &[u8]) -> Result<Self, DecodeError> {
        Ok(PublishesWhileEncoding)
    }
}

#[test]
fn reentrant_publish_is_an_error_not_a_panic() {
    NESTED.with(|c| *c.borrow_mut() = Some(Lcm::new("memq://").unwrap()));
    NESTED
        .with(|c| {
            c.borrow()
                .as_ref()
                .unwrap()
                .publish("N1", &PublishesWhileEncoding)
        })
        .unwrap();
    let nested = NESTED_RESULT.with(|s| s.borrow().clone());
    assert!(nested.contains("Lcm::publish re-entered"), "{nested}");
    NESTED.with(|c| c.borrow_mut().take());
}
