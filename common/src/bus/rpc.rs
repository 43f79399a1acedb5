//! Request-response over iceoryx2 with paired events, so that neither the
//! server nor a waiting client polls: `{service}/request` wakes servers,
//! `{service}/response` wakes clients.

use core::cell::Cell;
use core::time::Duration;
use std::time::Instant;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;

use super::pubsub::event_service;
use super::topics::{MAX_NODES, Message, Rpc};
use super::{Bus, BusError};
use crate::timing::now_ns;

type RrFactory<R> = iceoryx2::service::port_factory::request_response::PortFactory<
    ipc::Service,
    <R as Rpc>::Request,
    (),
    <R as Rpc>::Response,
    (),
>;

fn rr_service<R: Rpc>(bus: &Bus, service: &str) -> Result<RrFactory<R>, BusError> {
    let name: ServiceName = service
        .try_into()
        .map_err(|e| BusError::service(service, format!("bad service name: {e:?}")))?;
    bus.node()
        .service_builder(&name)
        .request_response::<R::Request, R::Response>()
        .max_nodes(MAX_NODES)
        .max_clients(8)
        .max_servers(2)
        .max_active_requests_per_client(4)
        .open_or_create()
        .map_err(|e| BusError::service(service, e))
}

/// Sends requests and blocks for the answer with a timeout.
pub struct Client<R: Rpc> {
    port: iceoryx2::port::client::Client<ipc::Service, R::Request, (), R::Response, ()>,
    request_event: Notifier<ipc::Service>,
    response_event: Listener<ipc::Service>,
    service: String,
    seq: Cell<u64>,
}

impl<R: Rpc> Client<R>
where
    R::Request: Copy,
    R::Response: Copy,
{
    pub(crate) fn open(bus: &Bus) -> Result<Self, BusError> {
        let service = bus.service_name(R::SERVICE);
        let port = rr_service::<R>(bus, &service)?
            .client_builder()
            .create()
            .map_err(|e| BusError::service(&service, e))?;
        let request_event = event_service(bus.node(), &format!("{service}/request"))?
            .notifier_builder()
            .create()
            .map_err(|e| BusError::service(&service, e))?;
        let response_event = event_service(bus.node(), &format!("{service}/response"))?
            .listener_builder()
            .create()
            .map_err(|e| BusError::service(&service, e))?;
        Ok(Client {
            port,
            request_event,
            response_event,
            service,
            seq: Cell::new(0),
        })
    }

    /// Sends `request` (its header is stamped here) and waits up to `timeout`
    /// for the first response.
    pub fn call(
        &self,
        request: &R::Request,
        origin_ns: u64,
        timeout: Duration,
    ) -> Result<R::Response, BusError> {
        self.send(request, origin_ns)?.wait(timeout)
    }

    /// Sends `request` (its header is stamped here) without waiting: the
    /// caller works on while the server answers, then [`Pending::wait`]s.
    pub fn send(&self, request: &R::Request, origin_ns: u64) -> Result<Pending<'_, R>, BusError> {
        let mut request = *request;
        let seq = self.seq.get() + 1;
        let header = request.header_mut();
        header.seq = seq;
        header.origin_ns = origin_ns;
        header.stamp_ns = now_ns();
        self.seq.set(seq);
        // Old wake-ups belong to earlier calls.
        self.response_event
            .try_wait(|_| {})
            .map_err(|e| self.error(&e))?;
        let pending = self.port.send_copy(request).map_err(|e| self.error(&e))?;
        self.request_event.notify().map_err(|e| self.error(&e))?;
        Ok(Pending {
            client: self,
            pending,
        })
    }

    /// The service's full name, `{ns}/...`.
    pub fn service(&self) -> &str {
        &self.service
    }

    fn error(&self, e: &dyn core::fmt::Debug) -> BusError {
        BusError::service(&self.service, format!("{e:?}"))
    }
}

/// A request on its way; [`Pending::wait`] for its answer.
pub struct Pending<'c, R: Rpc> {
    client: &'c Client<R>,
    pending:
        iceoryx2::pending_response::PendingResponse<ipc::Service, R::Request, (), R::Response, ()>,
}

impl<R: Rpc> Pending<'_, R>
where
    R::Request: Copy,
    R::Response: Copy,
{
    /// How many servers received the request: 0 means nobody serves the
    /// service (no answer will come, whatever the timeout).
    pub fn servers(&self) -> usize {
        self.pending.number_of_server_connections()
    }

    /// Waits up to `timeout` (from now) for the first response.
    pub fn wait(self, timeout: Duration) -> Result<R::Response, BusError> {
        let client = self.client;
        let start = Instant::now();
        loop {
            if let Some(response) = self.pending.receive().map_err(|e| client.error(&e))? {
                return Ok(*response.payload());
            }
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                return Err(BusError::Timeout {
                    service: client.service.clone(),
                    timeout_ms: timeout.as_millis(),
                });
            }
            // A wake-up of another pending request of this client (or a
            // stale one) only costs one more look.
            match client.response_event.timed_wait(|_| {}, left) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(client.error(&e)),
            }
        }
    }
}

/// Answers requests; attach [`Server::listener`] to a WaitSet and call
/// [`Server::serve_pending`] when it fires.
pub struct Server<R: Rpc> {
    port: iceoryx2::port::server::Server<ipc::Service, R::Request, (), R::Response, ()>,
    request_event: Listener<ipc::Service>,
    response_event: Notifier<ipc::Service>,
    service: String,
    seq: Cell<u64>,
}

impl<R: Rpc> Server<R>
where
    R::Request: Copy,
    R::Response: Copy,
{
    pub(crate) fn open(bus: &Bus) -> Result<Self, BusError> {
        let service = bus.service_name(R::SERVICE);
        let port = rr_service::<R>(bus, &service)?
            .server_builder()
            .create()
            .map_err(|e| BusError::service(&service, e))?;
        let request_event = event_service(bus.node(), &format!("{service}/request"))?
            .listener_builder()
            .create()
            .map_err(|e| BusError::service(&service, e))?;
        let response_event = event_service(bus.node(), &format!("{service}/response"))?
            .notifier_builder()
            .create()
            .map_err(|e| BusError::service(&service, e))?;
        Ok(Server {
            port,
            request_event,
            response_event,
            service,
            seq: Cell::new(0),
        })
    }

    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.request_event
    }

    /// Answers every pending request with `handler` (the response header is
    /// stamped here, carrying the request's `origin_ns`). Returns the count.
    pub fn serve_pending(
        &self,
        mut handler: impl FnMut(&R::Request) -> R::Response,
    ) -> Result<usize, BusError> {
        let err = |e: &dyn core::fmt::Debug| BusError::service(&self.service, format!("{e:?}"));
        self.request_event.try_wait(|_| {}).map_err(|e| err(&e))?;
        let mut served = 0;
        while let Some(active) = self.port.receive().map_err(|e| err(&e))? {
            let request = *active.payload();
            let received_ns = now_ns();
            let mut response = handler(&request);
            let seq = self.seq.get() + 1;
            self.seq.set(seq);
            let header = response.header_mut();
            header.seq = seq;
            header.origin_ns = request.header().origin_ns;
            header.input_ns = received_ns;
            header.stamp_ns = now_ns();
            active.send_copy(response).map_err(|e| err(&e))?;
            served += 1;
        }
        if served > 0 {
            self.response_event.notify().map_err(|e| err(&e))?;
        }
        Ok(served)
    }

    /// Blocks up to `timeout` for a request, then serves all pending ones.
    pub fn serve_for(
        &self,
        timeout: Duration,
        handler: impl FnMut(&R::Request) -> R::Response,
    ) -> Result<usize, BusError> {
        let has = self
            .port
            .has_requests()
            .map_err(|e| BusError::service(&self.service, format!("{e:?}")))?;
        if !has {
            match self.request_event.timed_wait(|_| {}, timeout) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(BusError::service(&self.service, format!("{e:?}"))),
            }
        }
        self.serve_pending(handler)
    }
}
