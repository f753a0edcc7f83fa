//! The simulated vehicle as the far end of the data link: drive frames in, feedback frames out,
//! one simulator step per tick. The `hexapod-sim` shell owns the pseudo-terminal and the clock;
//! this holds the protocol, so it is the same in a test as on the wire.
//!
//! * Lockstep: each drive frame for the tick the vehicle is at is integrated at once and
//!   answered with the feedback of the next tick; frames for other ticks are ignored.
//! * Real time: the latest drives are kept, and [`SerialVehicle::step_period`] integrates one
//!   period with them (none: the vehicle's own watchdog zeroes them).
//! * The run covers ticks `0..end_tick`; after that the vehicle stands idle.

use hexapod_ipc_types::{self as msg};
use hexapod_vehicle::data_link::wire::{Decoder, Frame, Payload};
use hexapod_vehicle::data_link::{Drives, Feedback};

use crate::sim::truth_message;
use crate::{Scenario, SimState, Simulator};

/// Junk, then a false sync pattern: line noise before a corrupted frame.
const LINE_NOISE: [u8; 8] = [0x00, 0xA5, 0x13, 0x5A, 0xFF, 0xA5, 0x5A, 0x07];

/// How the vehicle runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SerialVehicleConfig {
    /// Tick period, s.
    pub dt_s: f64,
    /// Answer each drive frame at once instead of stepping by the clock.
    pub lockstep: bool,
    /// The first tick not run.
    pub end_tick: Option<u64>,
    /// Test aid: before every Nth feedback frame, line noise and a copy of the frame with a
    /// flipped bit (the link must resynchronise).
    pub line_noise_every: Option<u64>,
}

/// The vehicle's side of the line.
pub struct SerialVehicle {
    sim: Simulator,
    config: SerialVehicleConfig,
    state: SimState,
    feedback: Feedback,
    tick: u64,
    frame_seq: u32,
    decoder: Decoder,
    pending: Option<Drives>,
}

impl SerialVehicle {
    /// The vehicle of `scenario` at tick 0.
    pub fn new(scenario: Scenario, config: SerialVehicleConfig) -> SerialVehicle {
        let feedback = scenario.simulator.sensors(&scenario.initial_state);
        SerialVehicle {
            sim: scenario.simulator,
            config: SerialVehicleConfig {
                line_noise_every: config.line_noise_every.filter(|&n| n > 0),
                ..config
            },
            state: scenario.initial_state,
            feedback,
            tick: 0,
            frame_seq: 0,
            decoder: Decoder::new(),
            pending: None,
        }
    }

    /// The tick the vehicle is at.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The run is over: no more steps.
    pub fn ended(&self) -> bool {
        self.config.end_tick.is_some_and(|end| self.tick + 1 >= end)
    }

    /// The ground truth now (stamped with the tick; seq, source and time are the publisher's).
    pub fn truth(&self) -> msg::Truth {
        let stamp = msg::Stamp {
            tick: self.tick,
            ..msg::Stamp::default()
        };
        truth_message(&self.sim.truth(&self.state), stamp)
    }

    /// The current feedback frame again (the first one, or lockstep's repeat until the link
    /// listens: it drops duplicates), appended to `wire`.
    pub fn send_feedback(&mut self, wire: &mut Vec<u8>) {
        self.frame_seq = self.frame_seq.wrapping_add(1);
        let frame = Frame {
            seq: self.frame_seq,
            tick: self.tick,
            payload: Payload::Feedback(self.feedback),
        }
        .encode();
        let tick = self.tick;
        if self
            .config
            .line_noise_every
            .is_some_and(|n| tick % n == n - 1)
        {
            let mut corrupt = frame.clone();
            let at = 3 + (tick as usize * 7) % (corrupt.len() - 3);
            corrupt[at] ^= 1 << (tick % 8);
            wire.extend_from_slice(&LINE_NOISE);
            wire.extend_from_slice(&corrupt);
        }
        wire.extend_from_slice(&frame);
    }

    /// Bytes read from the line. In lockstep every drive frame for the current tick is a step:
    /// its feedback frame is appended to `wire`, and the new truth to `truths`.
    pub fn received(&mut self, bytes: &[u8], wire: &mut Vec<u8>, truths: &mut Vec<msg::Truth>) {
        self.decoder.push(bytes);
        while let Some(frame) = self.decoder.next_frame() {
            let Payload::Drives(d) = frame.payload else {
                continue;
            };
            if self.ended() {
                continue;
            }
            if !self.config.lockstep {
                self.pending = Some(d);
            } else if frame.tick == self.tick {
                self.step(Some(d), wire, truths);
            }
        }
    }

    /// Real time: one period with the latest drives.
    pub fn step_period(&mut self, wire: &mut Vec<u8>, truths: &mut Vec<msg::Truth>) {
        if !self.ended() {
            let drives = self.pending.take();
            self.step(drives, wire, truths);
        }
    }

    fn step(&mut self, drives: Option<Drives>, wire: &mut Vec<u8>, truths: &mut Vec<msg::Truth>) {
        (self.state, self.feedback) = self
            .sim
            .step(&self.state, drives.as_ref(), self.config.dt_s);
        self.tick += 1;
        self.send_feedback(wire);
        truths.push(self.truth());
    }
}
