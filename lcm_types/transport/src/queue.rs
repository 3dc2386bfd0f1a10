//! Typed receive queue for lockstep loops: `handle_timeout`, then take what arrived.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};

use lcm_types::{DecodeError, LcmMessage};

use crate::{RawMessage, Subscription};

pub(crate) struct State<M> {
    items: VecDeque<Result<M, DecodeError>>,
    capacity: usize,
    received: u64,
    overwritten: u64,
    decode_errors: u64,
}

type Shared<M> = Arc<Mutex<State<M>>>;

fn lock<M>(shared: &Mutex<State<M>>) -> MutexGuard<'_, State<M>> {
    // The handler never panics while holding the lock; recover anyway.
    shared
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The shared state and the handler that decodes into it (oldest entry dropped when full).
pub(crate) fn new_shared<M: LcmMessage + Send + 'static>(
    capacity: usize,
) -> (Shared<M>, impl FnMut(&RawMessage<'_>) + Send + 'static) {
    let capacity = capacity.max(1);
    let shared = Arc::new(Mutex::new(State {
        items: VecDeque::with_capacity(capacity),
        capacity,
        received: 0,
        overwritten: 0,
        decode_errors: 0,
    }));
    let writer = Arc::clone(&shared);
    let push = move |msg: &RawMessage<'_>| {
        let decoded = M::decode(msg.data);
        let mut state = lock(&writer);
        if state.items.len() >= state.capacity {
            state.items.pop_front();
            state.overwritten += 1;
        }
        state.decode_errors += u64::from(decoded.is_err());
        state.items.push_back(decoded);
        state.received += 1;
    };
    (shared, push)
}

/// Messages of one channel stored by their handler until the loop takes them
/// ([`crate::Lcm::subscribe_queue`]). Holds at most `capacity` entries: when full, the oldest
/// is dropped (and counted in [`MessageQueue::overwritten`]). Decode errors are stored as `Err`.
/// Dropping the queue unsubscribes it.
pub struct MessageQueue<M> {
    subscription: Subscription,
    shared: Shared<M>,
}

impl<M> MessageQueue<M> {
    pub(crate) fn new(subscription: Subscription, shared: Shared<M>) -> Self {
        Self {
            subscription,
            shared,
        }
    }

    /// Takes the oldest stored entry.
    pub fn pop(&self) -> Option<Result<M, DecodeError>> {
        lock(&self.shared).items.pop_front()
    }

    /// Takes the newest stored entry and discards the older ones.
    pub fn take_latest(&self) -> Option<Result<M, DecodeError>> {
        let mut state = lock(&self.shared);
        let latest = state.items.pop_back();
        state.items.clear();
        latest
    }

    /// Number of stored entries.
    pub fn len(&self) -> usize {
        lock(&self.shared).items.len()
    }

    /// `true` when no entry is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Maximum number of stored entries.
    pub fn capacity(&self) -> usize {
        lock(&self.shared).capacity
    }

    /// Messages received since subscribing (decode errors included).
    pub fn received(&self) -> u64 {
        lock(&self.shared).received
    }

    /// Entries dropped because the queue was full.
    pub fn overwritten(&self) -> u64 {
        lock(&self.shared).overwritten
    }

    /// Messages that failed to decode since subscribing (counted on arrival, taken or not).
    pub fn decode_errors(&self) -> u64 {
        lock(&self.shared).decode_errors
    }

    /// The underlying subscription (e.g. for [`crate::Lcm::set_queue_capacity`]).
    pub fn subscription(&self) -> &Subscription {
        &self.subscription
    }

    /// Gives up the stored entries and returns the subscription, e.g. for [`crate::Lcm::unsubscribe`].
    pub fn into_subscription(self) -> Subscription {
        self.subscription
    }
}

impl<M> std::fmt::Debug for MessageQueue<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let state = lock(&self.shared);
        f.debug_struct("MessageQueue")
            .field("channel", &self.subscription.channel())
            .field("len", &state.items.len())
            .field("capacity", &state.capacity)
            .field("received", &state.received)
            .field("overwritten", &state.overwritten)
            .finish()
    }
}

pub(crate) struct LatestState<M> {
    value: M,
    /// Outcome of the last decode not yet taken; `None` when nothing new arrived.
    fresh: Option<Result<(), DecodeError>>,
    received: u64,
    overwritten: u64,
    decode_errors: u64,
}

/// The shared slot and the handler that decodes into it in place ([`LcmMessage::decode_into`]).
pub(crate) fn new_latest<M: LcmMessage + Default + Send + 'static>() -> (
    Arc<Mutex<LatestState<M>>>,
    impl FnMut(&RawMessage<'_>) + Send + 'static,
) {
    let shared = Arc::new(Mutex::new(LatestState {
        value: M::default(),
        fresh: None,
        received: 0,
        overwritten: 0,
        decode_errors: 0,
    }));
    let writer = Arc::clone(&shared);
    let push = move |msg: &RawMessage<'_>| {
        let mut guard = writer
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        let state = &mut *guard;
        let outcome = state.value.decode_into(msg.data);
        if state.fresh.is_some() {
            state.overwritten += 1;
        }
        state.decode_errors += u64::from(outcome.is_err());
        state.fresh = Some(outcome);
        state.received += 1;
    };
    (shared, push)
}

/// The latest message of one channel, decoded in place ([`crate::Lcm::subscribe_latest`]):
/// allocation-free in steady state for same-shaped messages, because [`Latest::take_into`]
/// swaps the caller's value with the stored one and the next message is decoded into the
/// swapped-in value's buffers. Dropping it unsubscribes it.
pub struct Latest<M> {
    subscription: Subscription,
    shared: Arc<Mutex<LatestState<M>>>,
}

impl<M> Latest<M> {
    pub(crate) fn new(subscription: Subscription, shared: Arc<Mutex<LatestState<M>>>) -> Self {
        Self {
            subscription,
            shared,
        }
    }

    fn state(&self) -> MutexGuard<'_, LatestState<M>> {
        self.shared
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// If a message arrived since the last call: `Some(Ok(()))` and `out` holds it (swapped
    /// with the stored value), or `Some(Err(_))` when it failed to decode (`out` untouched).
    /// `None` when nothing new arrived.
    pub fn take_into(&self, out: &mut M) -> Option<Result<(), DecodeError>> {
        let mut state = self.state();
        let fresh = state.fresh.take()?;
        if fresh.is_ok() {
            std::mem::swap(out, &mut state.value);
        }
        Some(fresh)
    }

    /// `true` when a message arrived that was not taken yet.
    pub fn has_new(&self) -> bool {
        self.state().fresh.is_some()
    }

    /// Messages received since subscribing (decode errors included).
    pub fn received(&self) -> u64 {
        self.state().received
    }

    /// Messages replaced by a newer one before being taken.
    pub fn overwritten(&self) -> u64 {
        self.state().overwritten
    }

    /// Messages that failed to decode since subscribing (counted on arrival, even when a newer
    /// message replaced them before [`take_into`](Self::take_into)).
    pub fn decode_errors(&self) -> u64 {
        self.state().decode_errors
    }

    /// The underlying subscription.
    pub fn subscription(&self) -> &Subscription {
        &self.subscription
    }

    /// Returns the subscription, e.g. for [`crate::Lcm::unsubscribe`].
    pub fn into_subscription(self) -> Subscription {
        self.subscription
    }
}

impl<M> std::fmt::Debug for Latest<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let state = self.state();
        f.debug_struct("Latest")
            .field("channel", &self.subscription.channel())
            .field("has_new", &state.fresh.is_some())
            .field("received", &state.received)
            .field("overwritten", &state.overwritten)
            .finish()
    }
}
