//! The launcher's Events, out to the graph (and so to the console and the recording). An Event
//! the graph cannot take is not dropped without a trace: it is logged and counted, and the
//! count is in the run's summary.

use std::cell::Cell;

use hexapod_ipc_types::Event;
use hexapod_runtime::graph::Pub;

/// The launcher's Event publisher and the count of those it could not send.
pub(crate) struct Events {
    out: Pub<Event>,
    unsent: Cell<u64>,
}

impl Events {
    pub(crate) fn new(out: Pub<Event>) -> Events {
        Events {
            out,
            unsent: Cell::new(0),
        }
    }

    /// Sends `e`; one that cannot be sent is logged and counted.
    pub(crate) fn send(&self, e: Event) {
        if let Err(why) = self.out.send(e) {
            self.unsent.set(self.unsent.get() + 1);
            tracing::error!(kind = e.kind, text = %e.text(), %why, "an event could not be sent");
        }
    }

    /// Events that could not be sent.
    pub(crate) fn unsent(&self) -> u64 {
        self.unsent.get()
    }
}
