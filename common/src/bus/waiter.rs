//! Waiting on several inputs at once with a deadline (iceoryx2 WaitSet).

use core::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use super::BusError;

/// Which inputs woke a [`Waiter::wait`], by their index in the slice given to
/// [`Waiter::new`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Wake(u64);

impl Wake {
    /// Input `index` has a pending event.
    pub fn has(self, index: usize) -> bool {
        index < 64 && self.0 & (1 << index) != 0
    }

    /// Nothing arrived before the timeout (or the wait was interrupted).
    pub fn timed_out(self) -> bool {
        self.0 == 0
    }
}

/// Blocks on the event listeners of up to 64 inputs.
///
/// The caller owns the WaitSet (from [`Bus::waitset`](super::Bus::waitset)) so
/// that the attachment guards can borrow it.
pub struct Waiter<'w, 'a> {
    waitset: &'w WaitSet<ipc::Service>,
    guards: Vec<WaitSetGuard<'w, 'a, ipc::Service>>,
}

impl<'w, 'a> Waiter<'w, 'a> {
    pub fn new(
        waitset: &'w WaitSet<ipc::Service>,
        inputs: &[&'a Listener<ipc::Service>],
    ) -> Result<Self, BusError> {
        if inputs.is_empty() || inputs.len() > 64 {
            return Err(BusError::service(
                "waitset",
                format!("{} inputs, expected 1..=64", inputs.len()),
            ));
        }
        let guards = inputs
            .iter()
            .map(|l| waitset.attach_notification(*l))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| BusError::service("waitset", e))?;
        Ok(Waiter { waitset, guards })
    }

    /// Blocks until at least one input has an event or `timeout` passes. The
    /// events stay pending: the subscriber's `drain` consumes them.
    pub fn wait(&self, timeout: Duration) -> Result<Wake, BusError> {
        let mut fired = 0u64;
        let result = self
            .waitset
            .wait_and_process_once_with_timeout(
                |id| {
                    for (i, g) in self.guards.iter().enumerate() {
                        if id.has_event_from(g) {
                            fired |= 1 << i;
                        }
                    }
                    CallbackProgression::Continue
                },
                timeout,
            )
            .map_err(|e| BusError::service("waitset", e))?;
        match result {
            WaitSetRunResult::Interrupt | WaitSetRunResult::TerminationRequest => Ok(Wake(0)),
            _ => Ok(Wake(fired)),
        }
    }
}
