//! A thin typed layer over iceoryx2 (docs/DESIGN.md §3 (topics)).
//!
//! Every topic is a publish-subscribe service `{ns}/<topic>` paired with an
//! event service of the same name: publishers notify after each send, and
//! subscribers block on the event (alone, or with other inputs in a
//! [`Waiter`]). Nothing here polls.

mod pubsub;
mod rpc;
mod shutdown;
mod status;
mod topics;
mod waiter;

use core::time::Duration;

use iceoryx2::node::CleanupState;
use iceoryx2::prelude::*;

pub use pubsub::{Publisher, Subscriber};
pub use rpc::{Client, Pending, Server};
pub use shutdown::{
    install_shutdown_handler, request_shutdown, shutdown_requested, take_shutdown_request,
};
pub use status::StatusReporter;
pub use topics::{CollisionCheck, MAX_NODES, Message, PlanCheck, Qos, Rpc};
pub use waiter::{Waiter, Wake};

/// What went wrong on the bus, naming the service.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    #[error("namespace `{0}` is invalid: expected 1-64 characters of [A-Za-z0-9_-]")]
    BadNamespace(String),
    #[error("iceoryx2 node for process `{process}`: {what}")]
    Node { process: String, what: String },
    #[error("service `{service}`: {what}")]
    Service { service: String, what: String },
    #[error("service `{service}`: no response within {timeout_ms} ms")]
    Timeout { service: String, timeout_ms: u128 },
}

impl BusError {
    fn service(service: &str, what: impl core::fmt::Debug) -> Self {
        BusError::Service {
            service: service.to_string(),
            what: format!("{what:?}"),
        }
    }
}

/// One process's connection to a namespace: an iceoryx2 node plus naming.
pub struct Bus {
    node: Node<ipc::Service>,
    ns: String,
    process: String,
}

impl Bus {
    /// Opens the node for `process` in namespace `ns`, with iceoryx2's signal
    /// handling disabled (it would swallow SIGINT/SIGTERM, docs/DESIGN.md §3 (topics)), and
    /// removes the resources of dead nodes a killed process left behind.
    pub fn open(ns: &str, process: &str) -> Result<Self, BusError> {
        validate_namespace(ns)?;
        set_log_level_from_env_or(LogLevel::Error);
        let node_err = |what: String| BusError::Node {
            process: process.to_string(),
            what,
        };
        let name: NodeName = format!("{ns}.{process}")
            .as_str()
            .try_into()
            .map_err(|e| node_err(format!("bad node name: {e:?}")))?;
        let node = NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| node_err(format!("{e:?}")))?;
        let cleanup: CleanupState = node.try_cleanup_dead_nodes();
        if cleanup.cleanups > 0 || cleanup.failed_cleanups > 0 {
            tracing::info!(
                removed = cleanup.cleanups,
                failed = cleanup.failed_cleanups,
                "removed stale resources of dead nodes"
            );
        }
        Ok(Bus {
            node,
            ns: ns.to_string(),
            process: process.to_string(),
        })
    }

    pub fn namespace(&self) -> &str {
        &self.ns
    }

    pub fn process(&self) -> &str {
        &self.process
    }

    /// Full service name of a topic in this namespace.
    pub fn service_name(&self, topic: &str) -> String {
        format!("{}/{}", self.ns, topic)
    }

    /// Publisher on the message type's topic.
    pub fn publisher<M: Message>(&self) -> Result<Publisher<M>, BusError> {
        Publisher::open(&self.node, &self.service_name(M::TOPIC))
    }

    /// Publisher on `{ns}/<topic>/<instance>` (e.g. `status/<process>`).
    pub fn publisher_instance<M: Message>(&self, instance: &str) -> Result<Publisher<M>, BusError> {
        Publisher::open(
            &self.node,
            &self.service_name(&format!("{}/{instance}", M::TOPIC)),
        )
    }

    /// Subscriber on the message type's topic with the topic's largest buffer.
    pub fn subscriber<M: Message>(&self) -> Result<Subscriber<M>, BusError> {
        Subscriber::open(&self.node, &self.service_name(M::TOPIC), M::QOS.max_buffer)
    }

    /// Subscriber keeping only the newest `buffer` samples.
    pub fn subscriber_with_buffer<M: Message>(
        &self,
        buffer: usize,
    ) -> Result<Subscriber<M>, BusError> {
        Subscriber::open(&self.node, &self.service_name(M::TOPIC), buffer)
    }

    /// Subscriber on `{ns}/<topic>/<instance>`.
    pub fn subscriber_instance<M: Message>(
        &self,
        instance: &str,
    ) -> Result<Subscriber<M>, BusError> {
        Subscriber::open(
            &self.node,
            &self.service_name(&format!("{}/{instance}", M::TOPIC)),
            M::QOS.max_buffer,
        )
    }

    /// Client of a request-response service.
    pub fn client<R: Rpc>(&self) -> Result<Client<R>, BusError> {
        Client::open(self)
    }

    /// Server of a request-response service.
    pub fn server<R: Rpc>(&self) -> Result<Server<R>, BusError> {
        Server::open(self)
    }

    /// Status reporter publishing on `{ns}/status/<process>`.
    pub fn status_reporter(&self, period_ns: u64) -> Result<StatusReporter, BusError> {
        StatusReporter::new(self, period_ns)
    }

    /// A WaitSet with iceoryx2's signal handling disabled.
    pub fn waitset(&self) -> Result<WaitSet<ipc::Service>, BusError> {
        WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| BusError::service("waitset", e))
    }

    pub(crate) fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }
}

fn validate_namespace(ns: &str) -> Result<(), BusError> {
    let ok = !ns.is_empty()
        && ns.len() <= 64
        && ns
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if ok {
        Ok(())
    } else {
        Err(BusError::BadNamespace(ns.to_string()))
    }
}

/// Upper bound of one blocking wait, so that a shutdown request is noticed
/// even when no input arrives.
pub const SHUTDOWN_POLL: Duration = Duration::from_millis(50);

#[cfg(test)]
mod tests;
