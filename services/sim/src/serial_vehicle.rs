//! The simulated vehicle as the far end of the data link: drive frames in, feedback frames out,
//! one simulator step per tick. The `hexapod-sim` shell owns the pseudo-terminal and the clock;
//! this holds the protocol, so it is the same in a test as on the wire.
//!
//! * Lockstep: each drive frame for the tick the vehicle is at is integrated at once and
//!   answered with the feedback of the next tick; frames for other ticks are ignored.
//! * Real time: the latest drives are kept, and [`SerialVehicle::step_period`] integrates one
//!   period with them (none: the vehicle's own watchdog zeroes them).
//! * The run covers ticks `0..end_tick`; after that the vehicle stands idle.
//! * The run's [`Clock`] says which, and "now" comes in as a value ([`SerialVehicle::poll`] at
//!   `now_ns`): in real time a step is due every period, and a read never waits past it; in
//!   lockstep the first feedback is sent again every [`UNANSWERED_RESEND_NS`] until the link
//!   answers.
//! * A line that cannot take a frame (the far end stopped reading) drops it and counts it, as
//!   a serial line would ([`SerialVehicle::frame_dropped`]); the vehicle never stops for it.

use std::time::Duration;

use hexapod_clock::{Clock, StepSchedule};
use hexapod_ipc_types::{self as msg};
use hexapod_vehicle::data_link::wire::{Decoder, Frame, Payload};
use hexapod_vehicle::data_link::{Drives, FeedbackWords};

use crate::line::MAX_READ_WAIT;
use crate::sim::truth_message;
use crate::{Scenario, SimState, Simulator};

/// Junk, then a false sync pattern: line noise before a corrupted frame.
const LINE_NOISE: [u8; 8] = [0x00, 0xA5, 0x13, 0x5A, 0xFF, 0xA5, 0x5A, 0x07];

/// A vehicle driven by its inputs sends its feedback again after this long without an answer
/// (until the link listens; it drops duplicates).
pub const UNANSWERED_RESEND_NS: u64 = 100_000_000;

/// How the vehicle runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SerialVehicleConfig {
    /// The run's clock: steps by time, or on each drive frame at once.
    pub clock: Clock,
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
    feedback: FeedbackWords,
    tick: u64,
    frame_seq: u32,
    decoder: Decoder,
    pending: Option<Drives>,
    /// When a step by time is due.
    schedule: StepSchedule,
    /// When a frame was last sent, ns.
    last_sent_ns: u64,
    /// Frames the line could not take.
    dropped_frames: u64,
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
            schedule: StepSchedule::new(config.clock),
            last_sent_ns: 0,
            dropped_frames: 0,
        }
    }

    /// Starts the clock at `now_ns`: the first feedback frame goes to `wire`.
    pub fn start(&mut self, now_ns: u64, wire: &mut Vec<u8>) {
        self.send_feedback(wire);
        self.last_sent_ns = now_ns;
        self.schedule.start(now_ns);
    }

    /// How long the next read of the line may wait at `now_ns`: never past a real-time step.
    pub fn read_timeout(&self, now_ns: u64) -> Duration {
        self.schedule.wait_at(now_ns, MAX_READ_WAIT, !self.ended())
    }

    /// One pass at `now_ns` with the bytes read (maybe none): lockstep steps on each drive
    /// frame and resends the first feedback until answered; real time keeps the latest drives
    /// and steps each period that is due. Frames to send go to `wire`, truths to `truths`.
    pub fn poll(
        &mut self,
        bytes: &[u8],
        now_ns: u64,
        wire: &mut Vec<u8>,
        truths: &mut Vec<msg::Truth>,
    ) {
        let before = truths.len();
        self.received(bytes, wire, truths);
        if truths.len() > before {
            self.last_sent_ns = now_ns;
        } else if !self.config.clock.ticks_by_time()
            && !self.ended()
            && now_ns.saturating_sub(self.last_sent_ns) > UNANSWERED_RESEND_NS
        {
            self.send_feedback(wire);
            self.last_sent_ns = now_ns;
        }
        if !self.ended() && self.schedule.due(now_ns) {
            self.step_period(wire, truths);
        }
    }

    /// The line could not take the frames of this pass (it is full: the far end stopped
    /// reading). They are dropped, as on a serial line.
    pub fn frame_dropped(&mut self) {
        self.dropped_frames += 1;
    }

    /// Frames the line could not take so far.
    pub fn dropped_frames(&self) -> u64 {
        self.dropped_frames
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
            if self.config.clock.ticks_by_time() {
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
        (self.state, self.feedback) =
            self.sim
                .step(&self.state, drives.as_ref(), self.config.clock.period_s());
        self.tick += 1;
        self.send_feedback(wire);
        truths.push(self.truth());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_clock::Pace;
    use hexapod_vehicle::data_link::wire::{Decoder, Frame, Payload};

    const MS: u64 = 1_000_000;

    fn vehicle(pace: Pace) -> SerialVehicle {
        let scenario = Scenario::load(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../configs/scenarios/flat.toml"),
        )
        .expect("the flat scenario loads");
        SerialVehicle::new(
            scenario,
            SerialVehicleConfig {
                clock: Clock::new(0.01, pace),
                end_tick: Some(5),
                line_noise_every: None,
            },
        )
    }

    fn ticks_of(wire: &[u8]) -> Vec<u64> {
        let mut d = Decoder::new();
        d.push(wire);
        std::iter::from_fn(|| d.next_frame())
            .map(|f| f.tick)
            .collect()
    }

    fn drives(tick: u64) -> Vec<u8> {
        Frame {
            seq: 1,
            tick,
            payload: Payload::Drives(Drives::STOP),
        }
        .encode()
    }

    #[test]
    fn real_time_steps_once_per_period_and_never_reads_past_a_step() {
        let mut v = vehicle(Pace::RealTime);
        let (mut wire, mut truths) = (Vec::new(), Vec::new());
        v.start(0, &mut wire);
        assert_eq!(ticks_of(&wire), [0]);
        assert_eq!(v.read_timeout(4 * MS), Duration::from_millis(6));
        wire.clear();
        v.poll(&[], 9 * MS, &mut wire, &mut truths);
        assert!(wire.is_empty(), "no step before the period");
        v.poll(&drives(0), 10 * MS, &mut wire, &mut truths);
        assert_eq!(ticks_of(&wire), [1]);
        assert_eq!(truths.len(), 1);
        // Late by three periods: one step per pass, until caught up.
        wire.clear();
        v.poll(&[], 40 * MS, &mut wire, &mut truths);
        v.poll(&[], 40 * MS, &mut wire, &mut truths);
        v.poll(&[], 40 * MS, &mut wire, &mut truths);
        assert_eq!(ticks_of(&wire), [2, 3, 4]);
        // The end: tick 4 is the last; the vehicle stands by and reads wait the longest.
        assert!(v.ended());
        assert_eq!(v.read_timeout(40 * MS), MAX_READ_WAIT);
    }

    #[test]
    fn lockstep_answers_each_drive_frame_and_resends_until_the_link_listens() {
        let mut v = vehicle(Pace::Lockstep);
        let (mut wire, mut truths) = (Vec::new(), Vec::new());
        v.start(0, &mut wire);
        wire.clear();
        v.poll(&[], 50 * MS, &mut wire, &mut truths);
        assert!(wire.is_empty(), "the clock never steps lockstep");
        v.poll(&[], 101 * MS, &mut wire, &mut truths);
        assert_eq!(ticks_of(&wire), [0], "the first feedback again");
        wire.clear();
        // A frame for another tick is ignored; the one for tick 0 is a step.
        v.poll(&drives(3), 102 * MS, &mut wire, &mut truths);
        assert!(wire.is_empty());
        v.poll(&drives(0), 103 * MS, &mut wire, &mut truths);
        assert_eq!(ticks_of(&wire), [1]);
        assert_eq!(v.tick(), 1);
        v.frame_dropped();
        assert_eq!(v.dropped_frames(), 1);
    }
}
