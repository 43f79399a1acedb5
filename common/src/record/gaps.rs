//! Lost messages and publisher restarts, read off the per-publisher sequence
//! numbers every [`Header`](crate::msg::Header) carries (1, 2, 3, ...). Pure:
//! the recorder feeds it live, the summary feeds it a record.
//!
//! Per topic: the first message only sets the baseline (a late-joining
//! subscriber starts wherever the publisher is). Then `seq == last + 1` is in
//! order, `seq > last + 1` is a gap of `seq - last - 1` lost messages, and
//! `seq <= last` is a restart (a new publisher starts again at 1; messages
//! before the seq it starts at, `seq - 1`, count as lost). A topic with two
//! live publishers (e.g. two controllers) interleaves two sequences and shows
//! as restarts: that is a finding too.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::Record;

/// What one message's seq says about the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqEvent {
    /// The seq jumped from `last` to `seq`: `missing` messages were lost.
    Gap { last: u64, seq: u64, missing: u64 },
    /// The seq went back (or repeated) from `last` to `seq`: the publisher
    /// restarted; `missing` = `seq - 1` of its new messages were lost.
    Restart { last: u64, seq: u64, missing: u64 },
}

/// Sequence statistics of one topic.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TopicSeqStats {
    /// Messages seen.
    pub messages: u64,
    /// Times the seq jumped forward by more than 1 (after a restart too).
    pub gaps: u64,
    /// Messages lost in those jumps.
    pub missing: u64,
    /// Times the seq went backwards or repeated.
    pub restarts: u64,
}

impl TopicSeqStats {
    fn add(&mut self, other: &TopicSeqStats) {
        self.messages += other.messages;
        self.gaps += other.gaps;
        self.missing += other.missing;
        self.restarts += other.restarts;
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Stream {
    stats: TopicSeqStats,
    last_seq: u64,
}

/// Tracks the seq of every topic it is shown.
#[derive(Debug, Clone, Default)]
pub struct SeqTracker {
    topics: BTreeMap<String, Stream>,
}

impl SeqTracker {
    pub fn new() -> SeqTracker {
        SeqTracker::default()
    }

    /// Makes `topic` appear in the statistics before its first message.
    pub fn expect_topic(&mut self, topic: &str) {
        self.topics.entry(topic.to_string()).or_default();
    }

    /// Takes one message's seq on `topic`; returns the irregularity, if any.
    pub fn observe(&mut self, topic: &str, seq: u64) -> Option<SeqEvent> {
        if !self.topics.contains_key(topic) {
            self.topics.insert(topic.to_string(), Stream::default());
        }
        let stream = self.topics.get_mut(topic)?;
        let first = stream.stats.messages == 0;
        let last = stream.last_seq;
        stream.stats.messages += 1;
        stream.last_seq = seq;
        if first || seq == last.wrapping_add(1) {
            return None;
        }
        let event = if seq > last {
            SeqEvent::Gap {
                last,
                seq,
                missing: seq - last - 1,
            }
        } else {
            stream.stats.restarts += 1;
            SeqEvent::Restart {
                last,
                seq,
                missing: seq.saturating_sub(1),
            }
        };
        let (SeqEvent::Gap { missing, .. } | SeqEvent::Restart { missing, .. }) = event;
        if missing > 0 {
            stream.stats.gaps += 1;
            stream.stats.missing += missing;
        }
        Some(event)
    }

    /// Statistics of one topic, if it was seen or expected.
    pub fn get(&self, topic: &str) -> Option<TopicSeqStats> {
        self.topics.get(topic).map(|s| s.stats)
    }

    /// Statistics per topic, sorted by topic.
    pub fn stats(&self) -> BTreeMap<String, TopicSeqStats> {
        self.topics
            .iter()
            .map(|(t, s)| (t.clone(), s.stats))
            .collect()
    }

    /// Sums over every topic.
    pub fn totals(&self) -> TopicSeqStats {
        let mut total = TopicSeqStats::default();
        for s in self.topics.values() {
            total.add(&s.stats);
        }
        total
    }

    /// The statistics of a whole record, in receive order.
    pub fn of_record(record: &Record) -> SeqTracker {
        let mut tracker = SeqTracker::new();
        for t in &record.header.topics {
            tracker.expect_topic(t);
        }
        for f in &record.frames {
            tracker.observe(&f.topic, f.payload.header().seq);
        }
        tracker
    }
}

/// Messages and sequence irregularities per topic, with a total row, as
/// aligned text lines (the recorder's shutdown log, the run summary).
pub fn seq_table(per_topic: &BTreeMap<String, TopicSeqStats>, totals: &TopicSeqStats) -> String {
    let row = |name: &str, s: &TopicSeqStats| {
        format!(
            "  {name:<28} {:>9} {:>6} {:>8} {:>8}\n",
            s.messages, s.gaps, s.missing, s.restarts
        )
    };
    let mut out = format!(
        "  {:<28} {:>9} {:>6} {:>8} {:>8}\n",
        "topic", "messages", "gaps", "missing", "restarts"
    );
    for (topic, s) in per_topic {
        out.push_str(&row(topic, s));
    }
    out.push_str(&row("total", totals));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feed(seqs: &[u64]) -> (SeqTracker, Vec<SeqEvent>) {
        let mut t = SeqTracker::new();
        let events = seqs.iter().filter_map(|&s| t.observe("a", s)).collect();
        (t, events)
    }

    #[test]
    fn in_order_streams_have_no_events_even_when_joined_late() {
        let (t, events) = feed(&[7, 8, 9, 10]);
        assert!(events.is_empty());
        let s = t.get("a").expect("seen");
        assert_eq!((s.messages, s.gaps, s.missing, s.restarts), (4, 0, 0, 0));
    }

    #[test]
    fn jumps_count_the_missing_messages() {
        let (t, events) = feed(&[1, 2, 5, 6, 8]);
        assert_eq!(
            events,
            vec![
                SeqEvent::Gap {
                    last: 2,
                    seq: 5,
                    missing: 2
                },
                SeqEvent::Gap {
                    last: 6,
                    seq: 8,
                    missing: 1
                }
            ]
        );
        let s = t.get("a").expect("seen");
        assert_eq!((s.messages, s.gaps, s.missing, s.restarts), (5, 2, 3, 0));
    }

    #[test]
    fn going_back_is_a_restart_and_a_late_restart_loses_messages() {
        // 10 11 | restart at 1 | 2 3 | restart at 1 | 4: a gap of 2.
        let (t, events) = feed(&[10, 11, 1, 2, 3, 1, 4]);
        assert_eq!(events.len(), 3, "{events:?}");
        assert!(matches!(
            events[0],
            SeqEvent::Restart {
                last: 11,
                seq: 1,
                missing: 0
            }
        ));
        let s = t.get("a").expect("seen");
        assert_eq!((s.restarts, s.gaps, s.missing), (2, 1, 2));
        let (t, events) = feed(&[5, 6, 3]);
        assert_eq!(
            events,
            vec![SeqEvent::Restart {
                last: 6,
                seq: 3,
                missing: 2
            }]
        );
        assert_eq!(t.get("a").expect("seen").missing, 2);
    }

    #[test]
    fn topics_are_independent_and_totals_add_up() {
        let mut t = SeqTracker::new();
        t.expect_topic("silent");
        for s in [1, 2, 4] {
            t.observe("a", s);
        }
        for s in [1, 3, 4, 2] {
            t.observe("b", s);
        }
        assert_eq!(t.get("silent"), Some(TopicSeqStats::default()));
        assert_eq!(t.get("a").expect("a").missing, 1);
        let b = t.get("b").expect("b");
        assert_eq!((b.gaps, b.missing, b.restarts), (2, 2, 1));
        let total = t.totals();
        assert_eq!(
            (total.messages, total.gaps, total.missing, total.restarts),
            (7, 3, 3, 1)
        );
        assert_eq!(t.stats().len(), 3);
    }
}
