//! Session ids and node names of the lockstep protocol (`dynamics/src/node.rs`,
//! `controller/node/src/lockstep.rs`).

/// A random non-zero session id (std's randomly keyed hasher over the wall clock and the pid).
/// Not a secret: LCM has no authentication (README, Security).
pub fn random_session_id() -> i64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    h.write_u32(std::process::id());
    match (h.finish() >> 1) as i64 {
        0 => 1,
        v => v,
    }
}

/// "PROGRAM pid N on HOST": names a node in messages and errors; at most
/// [`MAX_NAME_LEN`](crate::input::MAX_NAME_LEN) bytes (the length other nodes accept).
pub fn node_name(program: &str) -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "?".to_string());
    let mut name = format!("{program} pid {} on {host}", std::process::id());
    crate::input::bound_in_place(&mut name, crate::input::MAX_NAME_LEN);
    name
}

#[cfg(test)]
mod tests {
    #[test]
    fn ids_are_non_zero_and_differ() {
        let a = super::random_session_id();
        let b = super::random_session_id();
        assert!(a != 0 && b != 0 && a != b);
        assert!(super::node_name("x").starts_with("x pid "));
    }
}
