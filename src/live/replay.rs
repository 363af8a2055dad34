//! What a client that connects late gets first: the shown replication's
//! `/eval`, `/eval/trial` and `/events` messages so far (the latest
//! [`KEPT`] of each) and the latest `/experiment/cells`, sent to it alone
//! when it subscribes, before any newer one. [`Kept`] sends each new message of these channels only to the
//! clients it has caught up, under the same lock as the catching up, so a
//! client gets every message once and in order, however late it comes.

use ::foxglove::websocket::{ChannelView, Client, ServerListener};
use ::foxglove::{RawChannel, SinkId};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

/// Messages kept per channel (the oldest go first): the 401 evaluations of
/// a default 400,000-trial run, and every event, fit; a client's queue
/// holds 1,024.
pub const KEPT: usize = 500;

/// One kept channel: its latest `capacity` messages and the clients caught up on it.
struct Topic {
    channel: Arc<RawChannel>,
    capacity: usize,
    messages: VecDeque<Vec<u8>>,
    sinks: Vec<SinkId>,
}

/// The kept channels, and the [`ServerListener`] that catches clients up.
pub(crate) struct Kept {
    topics: Mutex<Vec<Topic>>,
}

impl Kept {
    /// Keeps the latest `capacity` messages of each of `channels`.
    pub(crate) fn new(channels: &[(&Arc<RawChannel>, usize)]) -> Arc<Self> {
        let topics = channels
            .iter()
            .map(|&(c, capacity)| Topic {
                channel: c.clone(),
                capacity,
                messages: VecDeque::new(),
                sinks: Vec::new(),
            })
            .collect();
        Arc::new(Self { topics: Mutex::new(topics) })
    }

    fn topics(&self) -> MutexGuard<'_, Vec<Topic>> {
        self.topics.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Keeps `msg` as the newest message of `channel` (one of the kept
    /// ones) and sends it to every client caught up on it.
    pub(crate) fn publish(&self, channel: &RawChannel, msg: &[u8]) {
        let mut topics = self.topics();
        let Some(t) = topics.iter_mut().find(|t| t.channel.id() == channel.id()) else { return };
        if t.messages.len() >= t.capacity {
            t.messages.pop_front();
        }
        t.messages.push_back(msg.to_vec());
        for &sink in &t.sinks {
            t.channel.log_to_sink(msg, Some(sink));
        }
    }

    /// The messages kept of `channel`, oldest first (for tests).
    #[cfg(test)]
    fn kept(&self, channel: &RawChannel) -> Vec<Vec<u8>> {
        let topics = self.topics();
        topics
            .iter()
            .find(|t| t.channel.id() == channel.id())
            .map_or(Vec::new(), |t| t.messages.clone().into())
    }
}

/// Catches a subscribing client up on a kept channel: its messages so far,
/// to that client alone, then every new one.
pub(crate) struct CatchUp(pub(crate) Arc<Kept>);

impl ServerListener for CatchUp {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let Some(sink) = client.sink_id() else { return };
        let mut topics = self.0.topics();
        let Some(t) = topics.iter_mut().find(|t| t.channel.id() == channel.id()) else { return };
        for m in &t.messages {
            t.channel.log_to_sink(m, Some(sink));
        }
        t.sinks.push(sink);
    }

    fn on_unsubscribe(&self, client: Client, channel: ChannelView) {
        let Some(sink) = client.sink_id() else { return };
        let mut topics = self.0.topics();
        if let Some(t) = topics.iter_mut().find(|t| t.channel.id() == channel.id()) {
            t.sinks.retain(|&s| s != sink);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ::foxglove::Context;

    #[test]
    fn the_latest_messages_are_kept_and_others_are_not() {
        let context = Context::new();
        let kept_channel = context.channel_builder("/kept").message_encoding("json").build_raw().unwrap();
        let other = context.channel_builder("/other").message_encoding("json").build_raw().unwrap();
        let latest = context.channel_builder("/latest").message_encoding("json").build_raw().unwrap();
        let kept = Kept::new(&[(&kept_channel, KEPT), (&latest, 1)]);
        for i in 0..KEPT + 3 {
            kept.publish(&kept_channel, i.to_string().as_bytes());
            kept.publish(&latest, i.to_string().as_bytes());
        }
        assert_eq!(kept.kept(&latest), [(KEPT + 2).to_string().into_bytes()]);
        kept.publish(&other, b"not kept");
        let got = kept.kept(&kept_channel);
        assert_eq!(got.len(), KEPT);
        assert_eq!(
            (got[0].as_slice(), got[KEPT - 1].as_slice()),
            (b"3".as_slice(), (KEPT + 2).to_string().as_bytes())
        );
        assert!(kept.kept(&other).is_empty());
    }
}
