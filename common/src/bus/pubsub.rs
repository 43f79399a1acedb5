//! Typed publisher and subscriber, each paired with the topic's event service.

use core::cell::Cell;
use core::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;

use super::BusError;
use super::topics::{MAX_NODES, Message};
use crate::timing::now_ns;

fn service_name(service: &str) -> Result<ServiceName, BusError> {
    service
        .try_into()
        .map_err(|e| BusError::service(service, format!("bad service name: {e:?}")))
}

fn pubsub_service<M: Message>(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, M, ()>,
    BusError,
> {
    node.service_builder(&service_name(service)?)
        .publish_subscribe::<M>()
        .history_size(M::QOS.history)
        .subscriber_max_buffer_size(M::QOS.max_buffer)
        .max_subscribers(M::QOS.max_subscribers)
        .max_publishers(M::QOS.max_publishers)
        .max_nodes(MAX_NODES)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| BusError::service(service, e))
}

pub(crate) fn event_service(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<EventFactory<ipc::Service>, BusError> {
    node.service_builder(&service_name(service)?)
        .event()
        .max_nodes(MAX_NODES)
        .max_listeners(MAX_NODES)
        .max_notifiers(MAX_NODES)
        .open_or_create()
        .map_err(|e| BusError::service(service, e))
}

/// Sends messages of type `M`, stamping their [`Header`](crate::msg::Header)
/// and waking every subscriber.
pub struct Publisher<M: Message> {
    port: iceoryx2::port::publisher::Publisher<ipc::Service, M, ()>,
    notifier: Notifier<ipc::Service>,
    service: String,
    seq: Cell<u64>,
}

impl<M: Message> Publisher<M> {
    pub(crate) fn open(node: &Node<ipc::Service>, service: &str) -> Result<Self, BusError> {
        let port = pubsub_service::<M>(node, service)?
            .publisher_builder()
            .create()
            .map_err(|e| BusError::service(service, e))?;
        let notifier = event_service(node, service)?
            .notifier_builder()
            .create()
            .map_err(|e| BusError::service(service, e))?;
        Ok(Publisher {
            port,
            notifier,
            service: service.to_string(),
            seq: Cell::new(0),
        })
    }

    pub fn service(&self) -> &str {
        &self.service
    }

    /// Sequence number of the last message sent (0 before the first).
    pub fn last_seq(&self) -> u64 {
        self.seq.get()
    }

    /// Loans a shared-memory sample, default-initialises it in place (no copy
    /// of large payloads through the stack), lets `fill` write it, stamps the
    /// header (seq, `origin_ns`, send time) and sends it. Returns the seq.
    pub fn publish_with(&self, origin_ns: u64, fill: impl FnOnce(&mut M)) -> Result<u64, BusError> {
        let err = |e: &dyn core::fmt::Debug| BusError::service(&self.service, format!("{e:?}"));
        let mut uninit = self.port.loan_uninit().map_err(|e| err(&e))?;
        // SAFETY: `placement_default` fully initialises the payload in place,
        // so `assume_init` afterwards is sound.
        let mut sample = unsafe {
            M::placement_default(uninit.payload_mut().as_mut_ptr());
            uninit.assume_init()
        };
        let payload = sample.payload_mut();
        fill(payload);
        let seq = self.seq.get() + 1;
        let header = payload.header_mut();
        header.seq = seq;
        header.origin_ns = origin_ns;
        header.stamp_ns = now_ns();
        sample.send().map_err(|e| err(&e))?;
        self.seq.set(seq);
        self.notifier.notify().map_err(|e| err(&e))?;
        Ok(seq)
    }

    /// Sends a copy of `value` (for small payloads), stamping its header.
    pub fn publish(&self, value: &M, origin_ns: u64) -> Result<u64, BusError>
    where
        M: Copy,
    {
        self.publish_with(origin_ns, |m| *m = *value)
    }
}

/// Receives messages of type `M`. Wait on [`Subscriber::listener`] (through a
/// [`Waiter`](super::Waiter) or [`Subscriber::wait`]) instead of polling.
pub struct Subscriber<M: Message> {
    port: iceoryx2::port::subscriber::Subscriber<ipc::Service, M, ()>,
    listener: Listener<ipc::Service>,
    service: String,
}

impl<M: Message> Subscriber<M> {
    pub(crate) fn open(
        node: &Node<ipc::Service>,
        service: &str,
        buffer: usize,
    ) -> Result<Self, BusError> {
        let buffer = buffer.clamp(1, M::QOS.max_buffer);
        let port = pubsub_service::<M>(node, service)?
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| BusError::service(service, e))?;
        let listener = event_service(node, service)?
            .listener_builder()
            .create()
            .map_err(|e| BusError::service(service, e))?;
        Ok(Subscriber {
            port,
            listener,
            service: service.to_string(),
        })
    }

    pub fn service(&self) -> &str {
        &self.service
    }

    /// The event listener to attach to a WaitSet.
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// Takes the next sample, oldest first, without blocking.
    pub fn receive(&self) -> Result<Option<Sample<ipc::Service, M, ()>>, BusError> {
        self.port
            .receive()
            .map_err(|e| BusError::service(&self.service, e))
    }

    /// Consumes pending wake-ups, then hands every buffered sample to `f`
    /// (oldest first). Clearing the events first means a sample arriving
    /// meanwhile leaves a fresh wake-up behind instead of being missed.
    pub fn drain(&self, mut f: impl FnMut(&M)) -> Result<usize, BusError> {
        self.listener
            .try_wait(|_| {})
            .map_err(|e| BusError::service(&self.service, e))?;
        let mut n = 0;
        while let Some(sample) = self.receive()? {
            f(sample.payload());
            n += 1;
        }
        Ok(n)
    }

    /// [`Self::drain`] with each sample's publisher (its iceoryx2 publisher
    /// id): for a consumer that must tell producers apart.
    pub fn drain_with_source(&self, mut f: impl FnMut(u128, &M)) -> Result<usize, BusError> {
        self.listener
            .try_wait(|_| {})
            .map_err(|e| BusError::service(&self.service, e))?;
        let mut n = 0;
        while let Some(sample) = self.receive()? {
            f(sample.header().publisher_id().value(), sample.payload());
            n += 1;
        }
        Ok(n)
    }

    /// Drains the buffer and returns a copy of the newest sample, if any.
    pub fn latest(&self) -> Result<Option<M>, BusError>
    where
        M: Copy,
    {
        let mut last = None;
        self.drain(|m| last = Some(*m))?;
        Ok(last)
    }

    /// Blocks until at least one sample is buffered or `timeout` passes.
    /// Returns whether samples are available.
    pub fn wait(&self, timeout: Duration) -> Result<bool, BusError> {
        if self.has_samples()? {
            return Ok(true);
        }
        match self.listener.timed_wait(|_| {}, timeout) {
            // A signal (the shutdown request) ends the wait early; the
            // caller's loop looks at the shutdown flag.
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
            Err(e) => return Err(BusError::service(&self.service, e)),
        }
        self.has_samples()
    }

    pub fn has_samples(&self) -> Result<bool, BusError> {
        self.port
            .has_samples()
            .map_err(|e| BusError::service(&self.service, e))
    }
}
