//! Input guards shared by the nodes that read LCM messages from the network (the simulator node,
//! the controller's lockstep session, the FMU through it): message-sequence accounting that one
//! message cannot poison, and the maximum lengths of echoed strings (`docs/security.md`).

/// Longest node name accepted in a `sender` field (commands, SIM_CONTROL, SIM_STATUS) and
/// published as `session_owner` [bytes, UTF-8]. A message whose sender is longer is rejected.
pub const MAX_NAME_LEN: usize = 128;

/// Longest link name of a disturbance [bytes]; a longer one is rejected (no URDF link is longer).
pub const MAX_LINK_LEN: usize = 64;

/// Longest fault or fall-reason text a node publishes or puts in an error [bytes]; longer texts
/// are cut (at a character boundary) and end with [`CUT_MARK`].
pub const MAX_TEXT_LEN: usize = 384;

/// Appended to a text cut by [`bound_in_place`] / [`bounded`].
pub const CUT_MARK: &str = "...";

/// Largest gap between two accepted sequence numbers counted as loss: 10^5 messages (100 s of
/// traffic at 1 kHz). A larger gap, or a sequence number that goes back, is an
/// anomaly (a forged or restarted counter), never loss.
pub const MAX_SEQ_GAP: i64 = 100_000;

/// The largest prefix of `s` of at most `max` bytes that ends at a character boundary.
fn prefix_at_boundary(s: &str, max: usize) -> usize {
    if s.len() <= max {
        return s.len();
    }
    let mut end = max;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    end
}

/// Cuts `s` to at most `max` bytes (`max` >= the length of [`CUT_MARK`]), ending a cut text with
/// [`CUT_MARK`]. No allocation.
pub fn bound_in_place(s: &mut String, max: usize) {
    if s.len() <= max {
        return;
    }
    let end = prefix_at_boundary(s, max.saturating_sub(CUT_MARK.len()));
    s.truncate(end);
    s.push_str(CUT_MARK);
}

/// `cut` is `full` as [`bound_in_place`] cuts it to `max` bytes (no allocation).
pub fn is_bound_of(cut: &str, full: &str, max: usize) -> bool {
    if full.len() <= max {
        return cut == full;
    }
    let end = prefix_at_boundary(full, max.saturating_sub(CUT_MARK.len()));
    cut.len() == end + CUT_MARK.len() && cut.starts_with(&full[..end]) && cut.ends_with(CUT_MARK)
}

/// `s` cut to at most `max` bytes for a message text: the part that fits and, when cut, the
/// byte count (`"abc... (60000 bytes)"`). Allocates only when `s` is too long.
pub fn bounded(s: &str, max: usize) -> std::borrow::Cow<'_, str> {
    if s.len() <= max {
        return std::borrow::Cow::Borrowed(s);
    }
    let tail = format!("{CUT_MARK} ({} bytes)", s.len());
    let end = prefix_at_boundary(s, max.saturating_sub(tail.len()));
    std::borrow::Cow::Owned(format!("{}{tail}", &s[..end]))
}

/// What one accepted sequence number meant ([`SeqTracker::accept`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqEvent {
    /// The first of the stream (or after [`SeqTracker::restart`]).
    First,
    /// The next one, or after a gap of this many messages not received (counted as loss).
    InOrder { lost: i64 },
    /// Went back, repeated, or jumped by more than [`MAX_SEQ_GAP`] (or by more than an `i64`):
    /// counted as an anomaly, not as loss; the stream continues from `seq`.
    Anomaly { last: i64, seq: i64 },
}

/// Loss accounting of one sender's sequence numbers (`seq` of TORQUE_COMMAND or ROBOT_STATE).
///
/// Only accepted messages advance the sequence ([`accept`](Self::accept)); messages of the
/// stream that were received but not taken (duplicates, rejected) are [`received`](Self::received):
/// they fill the gap before the next accepted one, so they are not counted as lost. Gaps use
/// checked arithmetic; an absurd gap is an anomaly. The loss count never decreases and never
/// overflows.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SeqTracker {
    last: Option<i64>,
    /// Messages received but not accepted since the last accepted one (saturating).
    between: i64,
    lost: i64,
    anomalies: i64,
}

impl SeqTracker {
    /// A stream without messages yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// A new stream (new session or sender); the counts are kept.
    pub fn restart(&mut self) {
        self.last = None;
        self.between = 0;
    }

    /// A message of the stream that was received but not accepted: its `seq` is not looked at.
    pub fn received(&mut self) {
        self.between = self.between.saturating_add(1);
    }

    /// An accepted message with sequence number `seq`.
    pub fn accept(&mut self, seq: i64) -> SeqEvent {
        let between = std::mem::take(&mut self.between);
        let last = self.last.replace(seq);
        let Some(last) = last else {
            return SeqEvent::First;
        };
        let gap = seq.checked_sub(last).and_then(|d| d.checked_sub(1));
        match gap {
            Some(g) if (0..=MAX_SEQ_GAP).contains(&g) => {
                // Received but unused messages in the gap were not lost.
                let lost = (g - between).max(0);
                self.lost = self.lost.saturating_add(lost);
                SeqEvent::InOrder { lost }
            }
            _ => {
                self.anomalies = self.anomalies.saturating_add(1);
                SeqEvent::Anomaly { last, seq }
            }
        }
    }

    /// Messages lost (gaps of accepted sequence numbers, net of messages received in them).
    pub fn lost(&self) -> i64 {
        self.lost
    }

    /// Sequence numbers that went back or jumped by more than [`MAX_SEQ_GAP`].
    pub fn anomalies(&self) -> i64 {
        self.anomalies
    }

    /// The last accepted sequence number.
    pub fn last(&self) -> Option<i64> {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_count_as_loss_and_received_messages_fill_them() {
        let mut t = SeqTracker::new();
        assert_eq!(t.accept(5), SeqEvent::First);
        assert_eq!(t.accept(6), SeqEvent::InOrder { lost: 0 });
        assert_eq!(t.accept(9), SeqEvent::InOrder { lost: 2 });
        t.received(); // seq 10: a duplicate, not accepted
        assert_eq!(t.accept(11), SeqEvent::InOrder { lost: 0 });
        assert_eq!((t.lost(), t.anomalies()), (2, 0));
    }

    #[test]
    fn extreme_sequence_numbers_are_anomalies_not_loss() {
        let mut t = SeqTracker::new();
        t.accept(1);
        assert_eq!(
            t.accept(i64::MAX),
            SeqEvent::Anomaly {
                last: 1,
                seq: i64::MAX
            }
        );
        assert!(matches!(t.accept(2), SeqEvent::Anomaly { .. }));
        assert_eq!(t.accept(4), SeqEvent::InOrder { lost: 1 });
        let mut t = SeqTracker::new();
        t.accept(i64::MIN);
        assert!(matches!(t.accept(1), SeqEvent::Anomaly { .. })); // 1 - MIN overflows
        t.accept(3);
        t.accept(2); // back
        assert_eq!(t.lost(), 1);
        assert_eq!(t.anomalies(), 2);
        assert!(t.lost() >= 0);
        let mut t = SeqTracker::new();
        t.accept(0);
        assert_eq!(
            t.accept(MAX_SEQ_GAP + 1),
            SeqEvent::InOrder { lost: MAX_SEQ_GAP }
        );
        assert!(matches!(
            t.accept(2 * MAX_SEQ_GAP + 3),
            SeqEvent::Anomaly { .. }
        ));
    }

    #[test]
    fn received_messages_never_make_loss_negative() {
        let mut t = SeqTracker::new();
        t.accept(1);
        for _ in 0..5 {
            t.received();
        }
        assert_eq!(t.accept(2), SeqEvent::InOrder { lost: 0 });
        t.restart();
        assert_eq!(t.accept(100), SeqEvent::First);
        assert_eq!(t.lost(), 0);
    }

    #[test]
    fn texts_are_cut_at_a_character_boundary() {
        let long = "é".repeat(60_000);
        let mut s = long.clone();
        bound_in_place(&mut s, MAX_NAME_LEN);
        assert!(
            s.len() <= MAX_NAME_LEN && s.ends_with(CUT_MARK),
            "{}",
            s.len()
        );
        let b = bounded(&long, MAX_TEXT_LEN);
        assert!(
            b.len() <= MAX_TEXT_LEN && b.ends_with("(120000 bytes)"),
            "{b}"
        );
        assert_eq!(bounded("short", 8), "short");
        let mut s = "short".to_string();
        bound_in_place(&mut s, 5);
        assert_eq!(s, "short");
        let mut cut = long.clone();
        bound_in_place(&mut cut, MAX_TEXT_LEN);
        assert!(is_bound_of(&cut, &long, MAX_TEXT_LEN) && is_bound_of("ab", "ab", MAX_TEXT_LEN));
        assert!(!is_bound_of(&cut, &"e".repeat(60_000), MAX_TEXT_LEN));
        assert!(!is_bound_of("ab", "abc", MAX_TEXT_LEN));
    }
}
