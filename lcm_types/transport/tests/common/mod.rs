//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod samples;

use lcm_transport::{DecodeError, EncodeError, LcmMessage};

/// A small hand-written message (not lcm-gen): fingerprint, i64 `seq`, i32 length, f64 values.
#[derive(Debug, Clone, PartialEq)]
pub struct Ping {
    pub seq: i64,
    pub values: Vec<f64>,
}

impl LcmMessage for Ping {
    const TYPE_NAME: &'static str = "test.ping_t";
    const FINGERPRINT: u64 = 0x0123_4567_89ab_cdef;

    fn encoded_size(&self) -> usize {
        8 + 8 + 4 + 8 * self.values.len()
    }

    fn encode_into(&self, buf: &mut Vec<u8>) -> Result<(), EncodeError> {
        let n = i32::try_from(self.values.len()).map_err(|_| EncodeError::InvalidField {
            type_name: Self::TYPE_NAME,
            field: "values",
            reason: "too long",
        })?;
        buf.extend_from_slice(&Self::FINGERPRINT.to_be_bytes());
        buf.extend_from_slice(&self.seq.to_be_bytes());
        buf.extend_from_slice(&n.to_be_bytes());
        for v in &self.values {
            buf.extend_from_slice(&v.to_be_bytes());
        }
        Ok(())
    }

    fn decode(buf: &[u8]) -> Result<Self, DecodeError> {
        let take = |at: usize, n: usize, field: &'static str| {
            buf.get(at..at + n).ok_or(DecodeError::Truncated {
                type_name: Self::TYPE_NAME,
                field,
                needed: n,
                remaining: buf.len().saturating_sub(at),
            })
        };
        let fp = u64::from_be_bytes(take(0, 8, "fingerprint")?.try_into().unwrap());
        if fp != Self::FINGERPRINT {
            return Err(DecodeError::FingerprintMismatch {
                type_name: Self::TYPE_NAME,
                expected: Self::FINGERPRINT,
                found: fp,
            });
        }
        let seq = i64::from_be_bytes(take(8, 8, "seq")?.try_into().unwrap());
        let n = i32::from_be_bytes(take(16, 4, "n")?.try_into().unwrap());
        if n < 0 || (n as usize) * 8 > buf.len() - 20 {
            return Err(DecodeError::InvalidLength {
                type_name: Self::TYPE_NAME,
                field: "values",
                length: n as i64,
            });
        }
        let values = (0..n as usize)
            .map(|i| f64::from_be_bytes(buf[20 + 8 * i..28 + 8 * i].try_into().unwrap()))
            .collect();
        Ok(Ping { seq, values })
    }
}

/// `name` made unique to this process, so that concurrent runs of a test on one udpm port
/// cannot see each other's messages.
pub fn unique_channel(name: &str) -> String {
    format!("{name}_{}", std::process::id())
}

/// Kills and reaps a child process when dropped (test failure or panic included).
pub struct ChildGuard(pub Option<std::process::Child>);

impl ChildGuard {
    pub fn child(&mut self) -> &mut std::process::Child {
        self.0.as_mut().unwrap()
    }
    /// Waits up to `timeout` for the child to exit; kills it on timeout.
    pub fn wait_timeout(
        &mut self,
        timeout: std::time::Duration,
    ) -> Option<std::process::ExitStatus> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            if let Some(status) = self.child().try_wait().unwrap() {
                return Some(status);
            }
            if std::time::Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut child) = self.0.take() {
            if child.try_wait().ok().flatten().is_none() {
                let _ = child.kill();
            }
            let _ = child.wait();
        }
    }
}
