//! The recorder's logic without the bus: which topics a run records, and a
//! [`Recording`] that appends frames, watches sequence numbers and flushes
//! on a schedule. `main.rs` only moves messages from the bus into it.

use std::path::Path;

use common::record::{
    Payload, RecordError, RecordHeader, RecordWriter, SeqEvent, SeqTracker, topic,
};

/// Flush at least this often, so that a killed recorder loses under a
/// quarter of a second (the brief: at most 0.5 s).
pub const FLUSH_INTERVAL_NS: u64 = 250_000_000;

/// Processes whose `status/<process>` heartbeats are recorded by default.
pub const DEFAULT_STATUS_OF: &str =
    "joint-server,camera,tracker,observer,dcc,planner,mpc,ibvs,pbvs,vs25d";

/// Largest number of status topics: 64 subscriptions in all (the bound of
/// `common::bus::Waiter`, kept although the recorder drains on a schedule),
/// less the [`DATA_TOPICS`].
pub const MAX_STATUS_TOPICS: usize = 64 - DATA_TOPICS.len();

/// The data topics of docs/DESIGN.md §3 (topics) the recorder subscribes to (all but the
/// request-response pair), in the order `main.rs` drains them.
pub const DATA_TOPICS: [&str; 9] = [
    topic::JOINT_STATE,
    topic::JOINT_COMMAND,
    topic::IMAGE,
    topic::FEATURES,
    topic::POSE,
    topic::CONTROL_STATUS,
    topic::SIM_TRUTH,
    topic::PLANNED_PATH,
    topic::INJECTED_FAULT,
];

/// Every topic recorded: the data topics, then `status/<process>` per process.
pub fn recorded_topics(status_of: &[String]) -> Vec<String> {
    DATA_TOPICS
        .iter()
        .map(|t| t.to_string())
        .chain(status_of.iter().map(|p| topic::status(p)))
        .collect()
}

/// A process name usable as a service-name segment (clap value parser).
pub fn parse_process_name(name: &str) -> Result<String, String> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if ok {
        Ok(name.to_string())
    } else {
        Err(format!(
            "`{name}` is not a process name: expected 1-64 characters of [A-Za-z0-9_-]"
        ))
    }
}

/// One log line for a sequence irregularity on `topic`.
pub fn describe_event(topic: &str, event: &SeqEvent) -> String {
    match *event {
        SeqEvent::Gap { last, seq, missing } => {
            format!("{topic}: sequence gap, seq {last} -> {seq}: {missing} message(s) lost")
        }
        SeqEvent::Restart { last, seq, missing } => {
            let lost = if missing > 0 {
                format!(", {missing} message(s) lost")
            } else {
                String::new()
            };
            format!("{topic}: publisher restarted, seq {last} -> {seq}{lost}")
        }
    }
}

/// An open record plus the live sequence check and the flush schedule.
pub struct Recording {
    writer: RecordWriter,
    seq: SeqTracker,
    last_flush_ns: u64,
}

impl Recording {
    /// Creates the record file with `header`; every header topic starts at
    /// zero messages in the statistics.
    pub fn create(path: &Path, header: &RecordHeader, now_ns: u64) -> Result<Self, RecordError> {
        let writer = RecordWriter::create(path, header)?;
        let mut seq = SeqTracker::new();
        for t in &header.topics {
            seq.expect_topic(t);
        }
        Ok(Recording {
            writer,
            seq,
            last_flush_ns: now_ns,
        })
    }

    /// Continues the record at `path` (the launcher restarted the recorder):
    /// refused unless it records `namespace` and the same topics, so an
    /// unrelated record is never appended to. Returns the recording and the
    /// frames it already held.
    pub fn resume(
        path: &Path,
        namespace: &str,
        topics: &[String],
        now_ns: u64,
    ) -> Result<(Self, u64), String> {
        let (writer, header) =
            common::record::RecordWriter::resume(path).map_err(|e| e.to_string())?;
        if header.namespace != namespace || header.topics != topics {
            return Err(format!(
                "{} records namespace `{}` ({} topics), not `{namespace}` ({} topics): remove it or choose another --out",
                path.display(),
                header.namespace,
                header.topics.len(),
                topics.len()
            ));
        }
        let mut seq = SeqTracker::new();
        for t in &header.topics {
            seq.expect_topic(t);
        }
        let frames = writer.frames();
        Ok((
            Recording {
                writer,
                seq,
                last_flush_ns: now_ns,
            },
            frames,
        ))
    }

    /// Appends one received message; returns its sequence irregularity, if any.
    pub fn record(
        &mut self,
        recv_ns: u64,
        payload: Payload,
    ) -> Result<Option<(String, SeqEvent)>, RecordError> {
        let topic = payload.topic();
        let event = self.seq.observe(&topic, payload.header().seq);
        let event = event.map(|e| (topic.into_owned(), e));
        self.writer.write_payload(recv_ns, payload)?;
        Ok(event)
    }

    /// Flushes if [`FLUSH_INTERVAL_NS`] passed since the last flush; returns
    /// whether it did.
    pub fn flush_if_due(&mut self, now_ns: u64) -> Result<bool, RecordError> {
        if now_ns.saturating_sub(self.last_flush_ns) < FLUSH_INTERVAL_NS {
            return Ok(false);
        }
        self.writer.flush()?;
        self.last_flush_ns = now_ns;
        Ok(true)
    }

    pub fn frames(&self) -> u64 {
        self.writer.frames()
    }

    pub fn seq(&self) -> &SeqTracker {
        &self.seq
    }

    /// Flushes and syncs the file; returns the sequence statistics.
    pub fn finish(self) -> Result<SeqTracker, RecordError> {
        self.writer.finish()?;
        Ok(self.seq)
    }
}

#[cfg(test)]
mod tests;
