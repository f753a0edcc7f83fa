//! The link's two directions as plain state machines; the `hexapod-link` shell only moves bytes
//! between them and the serial device, and samples between them and the graph.
//!
//! * [`DriveLine`] (graph to vehicle): each Joints(n) becomes one drive frame, in tick order (a
//!   restarted servo's history, older than what is on the wire, is dropped), answered by one
//!   Status(n). When the servo is silent for the watchdog's time in real time, the line sends
//!   zero drive (a safe reaction, counted); lockstep never sends anything unasked, since a
//!   frame would be an extra tick.
//! * [`FeedbackLine`] (vehicle to graph): feedback frames decoded and resynchronised, each tick
//!   published once (a vehicle that repeats its feedback until the link listens, a duplicate).

use hexapod_clock::Clock;
use hexapod_ipc_types::{self as msg, ServiceState, Source};
use hexapod_vehicle::data_link::wire::{Decoder, Frame, Payload};
use hexapod_vehicle::data_link::{Drives, FeedbackScales};

use crate::ipc;

/// The drive direction.
#[derive(Debug)]
pub struct DriveLine {
    clock: Clock,
    frame_seq: u32,
    last_tick: u64,
    watchdog_stops: u64,
    /// Joints have come at least once: from then on a silence is the servo's fault.
    driving: bool,
}

impl DriveLine {
    /// A line on the run's `clock`.
    pub fn new(clock: Clock) -> DriveLine {
        DriveLine {
            clock,
            frame_seq: 0,
            last_tick: 0,
            watchdog_stops: 0,
            driving: false,
        }
    }

    /// The drive frame of `joints`, or `None` if it is older than what was sent.
    pub fn joints(&mut self, joints: &msg::Joints) -> Option<Vec<u8>> {
        if joints.stamp.tick < self.last_tick {
            return None;
        }
        self.last_tick = joints.stamp.tick;
        self.driving = true;
        Some(self.frame(Payload::Drives(ipc::drives(joints))))
    }

    /// The Status of the tick just sent, `dropped` frames received so far (stamped with the
    /// tick; seq, source and time are the publisher's).
    pub fn status(&self, dropped: u64) -> msg::Status {
        msg::Status {
            stamp: msg::Stamp {
                tick: self.last_tick,
                ..msg::Stamp::default()
            },
            service: Source::Link as u32,
            state: ServiceState::Running as u32,
            restarts: 0,
            deadline_misses: self.watchdog_stops,
            dropped,
            ..msg::Status::default()
        }
    }

    /// The servo was silent for the watchdog's time: the zero-drive frame to send, in real time.
    /// It is counted as a watchdog stop once the servo has driven: before its first Joints the
    /// vehicle stands at zero drive anyway, and a start-up is not a fault.
    pub fn silent(&mut self) -> Option<Vec<u8>> {
        if !self.clock.ticks_by_time() {
            return None;
        }
        if self.driving {
            self.watchdog_stops += 1;
        }
        Some(self.frame(Payload::Drives(Drives::STOP)))
    }

    /// Zero-drive frames sent because the servo was silent.
    pub fn watchdog_stops(&self) -> u64 {
        self.watchdog_stops
    }

    fn frame(&mut self, payload: Payload) -> Vec<u8> {
        self.frame_seq = self.frame_seq.wrapping_add(1);
        Frame {
            seq: self.frame_seq,
            tick: self.last_tick,
            payload,
        }
        .encode()
    }
}

/// The feedback direction.
pub struct FeedbackLine {
    decoder: Decoder,
    scales: FeedbackScales,
    last: Option<u64>,
}

impl FeedbackLine {
    /// A line decoding with the vehicle's scales.
    pub fn new(scales: FeedbackScales) -> FeedbackLine {
        FeedbackLine {
            decoder: Decoder::new(),
            scales,
            last: None,
        }
    }

    /// Bytes read from the device.
    pub fn push(&mut self, bytes: &[u8]) {
        self.decoder.push(bytes);
    }

    /// The next new tick's Feedback (stamped with its tick only), if a frame completed one.
    pub fn next_feedback(&mut self) -> Option<msg::Feedback> {
        let mut out = msg::Feedback::default();
        self.next_feedback_into(&mut out).then_some(out)
    }

    /// Whether a frame completed a new tick's Feedback, written into `out` (the publisher's
    /// loaned sample: decoded in place); `out` is untouched when none did.
    pub fn next_feedback_into(&mut self, out: &mut msg::Feedback) -> bool {
        while let Some(frame) = self.decoder.next_frame() {
            let Payload::Feedback(words) = frame.payload else {
                continue;
            };
            if self.last.is_some_and(|t| frame.tick <= t) {
                continue;
            }
            self.last = Some(frame.tick);
            let stamp = msg::Stamp {
                tick: frame.tick,
                ..msg::Stamp::default()
            };
            ipc::write_feedback(out, &words, &self.scales, stamp, &self.decoder.stats());
            return true;
        }
        false
    }

    /// Frames dropped so far (CRC, bad type).
    pub fn dropped_frames(&self) -> u64 {
        self.decoder.stats().dropped_frames()
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use hexapod_vehicle::data_link::FeedbackWords;
    use hexapod_vehicle::{Vehicle, bundled_vehicles_dir};

    fn joints(tick: u64) -> msg::Joints {
        msg::Joints {
            stamp: msg::Stamp {
                tick,
                ..msg::Stamp::default()
            },
            enabled: 1,
            drives: [130; 18],
            ..msg::Joints::default()
        }
    }

    fn decode(bytes: &[u8]) -> Frame {
        let mut d = Decoder::new();
        d.push(bytes);
        d.next_frame().unwrap()
    }

    #[test]
    fn joints_go_out_in_tick_order_and_older_ones_are_dropped() {
        let mut line = DriveLine::new(Clock::new(0.01, hexapod_clock::Pace::Lockstep));
        let f = decode(&line.joints(&joints(5)).unwrap());
        assert_eq!((f.seq, f.tick), (1, 5));
        assert!(matches!(f.payload, Payload::Drives(d) if d.0[0][0] == 130));
        assert!(
            line.joints(&joints(4)).is_none(),
            "a restarted servo's history"
        );
        assert!(
            line.joints(&joints(5)).is_some(),
            "the same tick again is sent"
        );
        let s = line.status(3);
        assert_eq!((s.stamp.tick, s.dropped, s.state), (5, 3, 1));
    }

    #[test]
    fn a_silent_servo_gets_zero_drive_in_real_time_only() {
        let mut lockstep = DriveLine::new(Clock::new(0.01, hexapod_clock::Pace::Lockstep));
        assert!(lockstep.silent().is_none());
        let mut rt = DriveLine::new(Clock::new(0.01, hexapod_clock::Pace::RealTime));
        assert!(
            rt.silent().is_some(),
            "zero drive before the servo's first joints"
        );
        assert_eq!(rt.watchdog_stops(), 0, "a start-up is not a watchdog stop");
        rt.joints(&joints(8));
        let f = decode(&rt.silent().unwrap());
        assert!(matches!(f.payload, Payload::Drives(d) if d == Drives::STOP));
        assert_eq!(f.tick, 8);
        assert_eq!(rt.watchdog_stops(), 1);
        assert_eq!(rt.status(0).deadline_misses, 1);
    }

    #[test]
    fn each_feedback_tick_is_published_once_through_line_noise() {
        let v = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap();
        let mut line = FeedbackLine::new(FeedbackScales::for_vehicle(&v));
        let frame = |tick| {
            Frame {
                seq: tick as u32,
                tick,
                payload: Payload::Feedback(FeedbackWords::from_words(&[0; 72])),
            }
            .encode()
        };
        line.push(&[0x00, 0xA5, 0x13]);
        line.push(&frame(1));
        line.push(&frame(1));
        line.push(&frame(2));
        let ticks: Vec<u64> = std::iter::from_fn(|| line.next_feedback())
            .map(|f| f.stamp.tick)
            .collect();
        assert_eq!(ticks, [1, 2]);
    }
}
