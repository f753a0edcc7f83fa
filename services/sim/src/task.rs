//! The simulated vehicle as a task ([`hexapod_task`]): nothing wakes it but its line. Each step
//! writes what the vehicle said, publishes the ground truth of the ticks it stepped, reads the
//! line for as long as the vehicle may wait ([`FarEnd::read_timeout`]) and hands it what came
//! ([`FarEnd::poll`]). The line is the process's (a pseudo-terminal), behind [`Line`].

use core::time::Duration;

use hexapod_ipc_types::topics::{self, AnyTopic};
use hexapod_ipc_types::{Source, Truth};
use hexapod_task::{Context, Idle, Next, Task, TaskError, Wiring};

use crate::FarEnd;

const PUBLISHES: [AnyTopic; 1] = [topics::TRUTH.erased()];

/// The simulator's wiring: it reads no topic (its input is the line) and publishes the truth.
pub const WIRING: Wiring = Wiring {
    name: "sim",
    source: Source::Sim,
    subscribes: &[],
    triggered: false,
    idle: Idle::Clock,
    reads: &[],
    publishes: &PUBLISHES,
};

/// The serial line the vehicle sits at the far end of.
pub trait Line {
    /// Writes `bytes`, or drops them when the line cannot take them (the other end stopped
    /// reading, as a serial line loses them); whether they went.
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<bool>;
    /// Reads what the line has within `timeout` into `buf`; 0: nothing came.
    fn receive(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<usize>;
}

/// The vehicle at its end of the line, as a task.
pub struct SimTask<L: Line> {
    vehicle: Box<dyn FarEnd>,
    line: L,
    /// What the vehicle says next.
    wire: Vec<u8>,
    /// The truths of the ticks stepped since the last publish.
    truths: Vec<Truth>,
    buf: Box<[u8; 4096]>,
    started: bool,
}

impl<L: Line> SimTask<L> {
    /// `vehicle` on `line`; its clock starts at the first step.
    pub fn new(vehicle: Box<dyn FarEnd>, line: L) -> SimTask<L> {
        SimTask {
            vehicle,
            line,
            wire: Vec::new(),
            truths: Vec::new(),
            buf: Box::new([0; 4096]),
            started: false,
        }
    }
}

impl<L: Line> Task for SimTask<L> {
    fn wiring(&self) -> Wiring {
        WIRING
    }

    fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
        if !self.started {
            self.truths.push(self.vehicle.truth());
            self.vehicle.start(ctx.now_ns(), &mut self.wire);
            self.started = true;
        }
        // The line is full (the link stopped reading): the frame is lost, as on a serial line.
        if !self.line.send(&self.wire)? {
            self.vehicle.frame_dropped();
        }
        self.wire.clear();
        for t in self.truths.drain(..) {
            ctx.publish(topics::TRUTH, t)?;
        }
        let timeout = self.vehicle.read_timeout(ctx.now_ns());
        let n = self.line.receive(&mut self.buf[..], timeout)?;
        self.vehicle.poll(
            &self.buf[..n],
            ctx.now_ns(),
            &mut self.wire,
            &mut self.truths,
        );
        Ok(Next::Wait)
    }
}
