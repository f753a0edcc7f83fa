//! The link as two tasks ([`hexapod_task`]) over one serial line: [`FeedbackTask`] turns the
//! vehicle's frames into Feedback (a thread of its own: it blocks on the line), and
//! [`DriveTask`] turns each Joints into a drive frame answered by a Status, keeps lockstep's
//! pace with the launcher ([`crate::pace`]), and sends zero drive when the servo falls silent
//! on a real-time clock ([`DriveLine::silent`]). The line is the process's, behind
//! [`SerialIn`] and [`SerialOut`].

use core::time::Duration;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};

use hexapod_ipc_types::Source;
use hexapod_ipc_types::topics::{self, AnyTopic};
use hexapod_task::{Context, Idle, Next, Task, TaskError, Wiring};

use crate::{DriveLine, FeedbackLine, pace};

/// The line's receiving end.
pub trait SerialIn {
    /// What the line has, waiting at most the port's timeout: `None` when nothing came,
    /// `Some(0)` when the far end hung up.
    fn receive(&mut self, buf: &mut [u8]) -> std::io::Result<Option<usize>>;
}

/// The line's sending end.
pub trait SerialOut {
    /// Writes a frame, or drops it when the line cannot take it (the far end stopped reading;
    /// a serial line loses it the same way); whether it went.
    fn send(&mut self, frame: &[u8]) -> std::io::Result<bool>;
}

const FEEDBACK: [AnyTopic; 1] = [topics::FEEDBACK.erased()];
const JOINTS: [AnyTopic; 1] = [topics::JOINTS.erased()];
const RECORDED: [AnyTopic; 1] = [topics::RECORDED.erased()];
const STATUS: [AnyTopic; 1] = [topics::STATUS.erased()];

/// The receiving side's wiring: the line in, Feedback out.
pub const RX_WIRING: Wiring = Wiring {
    name: "link-rx",
    source: Source::Link,
    subscribes: &[],
    triggered: false,
    idle: Idle::Clock,
    reads: &[],
    publishes: &FEEDBACK,
};

/// The drive side's wiring: woken by Joints (or the watchdog's time without one), reading the
/// launcher's progress (which it keeps pace with in lockstep; in real time nobody publishes
/// it), publishing Status.
pub const WIRING: Wiring = Wiring {
    name: "link",
    source: Source::Link,
    subscribes: &JOINTS,
    triggered: true,
    idle: Idle::After(Duration::from_millis(100)),
    reads: &RECORDED,
    publishes: &STATUS,
};

/// What the bus link (one thread: a bus answers only when asked) opens: Joints wake it (or the watchdog's time), the launcher's progress
/// is read (kept pace with in lockstep), and Feedback, Status and the servos' Events go out.
pub const BUS_WIRING: Wiring = Wiring {
    name: "link",
    source: Source::Link,
    subscribes: &[topics::JOINTS.erased()],
    triggered: true,
    idle: Idle::Clock,
    reads: &[topics::RECORDED.erased()],
    publishes: &[
        topics::FEEDBACK.erased(),
        topics::STATUS.erased(),
        topics::EVENT.erased(),
    ],
};

/// The line's far end hung up (a pseudo-terminal closed, a USB adapter pulled).
#[derive(Debug, thiserror::Error)]
#[error("the serial line hung up")]
pub struct HungUp;

/// Feedback frames to Feedback samples, each new tick once.
pub struct FeedbackTask<I: SerialIn> {
    port: I,
    line: FeedbackLine,
    stop: Arc<AtomicBool>,
    dropped: Arc<AtomicU64>,
    buf: Box<[u8; 4096]>,
}

impl<I: SerialIn> FeedbackTask<I> {
    /// Reads `port` until it fails or `stop` is set; the frames dropped so far go to `dropped`.
    pub fn new(
        port: I,
        line: FeedbackLine,
        stop: Arc<AtomicBool>,
        dropped: Arc<AtomicU64>,
    ) -> FeedbackTask<I> {
        FeedbackTask {
            port,
            line,
            stop,
            dropped,
            buf: Box::new([0; 4096]),
        }
    }
}

impl<I: SerialIn> Task for FeedbackTask<I> {
    fn wiring(&self) -> Wiring {
        RX_WIRING
    }

    fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
        match self.port.receive(&mut self.buf[..])? {
            _ if self.stop.load(Relaxed) => return Ok(Next::Stop),
            // The link exits with the reason; the supervisor decides what follows.
            Some(0) => return Err(Box::new(HungUp)),
            Some(n) => self.line.push(&self.buf[..n]),
            // A restarted planner, servo or input gets the last sample.
            None => return Ok(Next::Idle),
        }
        // Each Feedback is decoded into its loaned sample.
        let line = &mut self.line;
        while ctx
            .publish_with(topics::FEEDBACK, |fb| {
                line.next_feedback_into(fb).then_some(())
            })?
            .is_some()
        {
            self.dropped.store(line.dropped_frames(), Relaxed);
        }
        Ok(Next::Wait)
    }
}

/// Joints to drive frames, each answered by a Status.
pub struct DriveTask<O: SerialOut> {
    line: DriveLine,
    out: O,
    /// Lockstep: hold a tick's drives while the launcher (which records every topic) is
    /// behind.
    paced: bool,
    watchdog: Duration,
    /// The newest tick the launcher has drained.
    recorded: Option<u64>,
    /// Drives held for the launcher, and their tick.
    held: Option<(u64, Vec<u8>)>,
    /// Frames the receiving side dropped.
    dropped: Arc<AtomicU64>,
    /// The receiving side has ended (its line failed): so does this one.
    rx_done: Arc<AtomicBool>,
}

impl<O: SerialOut> DriveTask<O> {
    /// `line` written to `out`, zero drive after `watchdog` without Joints; `paced`: kept to
    /// the launcher's progress.
    pub fn new(
        line: DriveLine,
        out: O,
        paced: bool,
        watchdog: Duration,
        dropped: Arc<AtomicU64>,
        rx_done: Arc<AtomicBool>,
    ) -> DriveTask<O> {
        DriveTask {
            line,
            out,
            paced,
            watchdog,
            recorded: None,
            held: None,
            dropped,
            rx_done,
        }
    }

    /// The line's sending end (a test looks at what went out).
    pub fn out(&self) -> &O {
        &self.out
    }
}

impl<O: SerialOut> Task for DriveTask<O> {
    fn wiring(&self) -> Wiring {
        Wiring {
            idle: Idle::After(self.watchdog),
            ..WIRING
        }
    }

    fn step(&mut self, ctx: &Context<'_>, woken: bool) -> Result<Next, TaskError> {
        if self.rx_done.load(Relaxed) {
            return Ok(Next::Stop); // the line failed: the reader's error ends the link
        }
        if self.paced {
            while let Some(p) = ctx.try_recv(topics::RECORDED)? {
                self.recorded = self.recorded.max(Some(p.stamp.tick));
            }
        }
        if let Some((tick, frame)) = self.held.take() {
            if !pace::may_send(tick, self.recorded) {
                self.held = Some((tick, frame));
                return Ok(Next::Sleep(pace::POLL));
            }
            self.out.send(&frame)?;
        }
        let mut sent = false;
        let line = &mut self.line;
        // Each Joints is read where it lies: its drive frame is what the link keeps.
        while let Some((received_ns, tick, drives)) = ctx.recv_with(topics::JOINTS, |j| {
            (ctx.now_ns(), j.stamp.tick, line.joints(j))
        })? {
            let Some(frame) = drives else {
                continue;
            };
            ctx.publish_at(
                topics::STATUS,
                line.status(self.dropped.load(Relaxed)),
                received_ns,
            )?;
            sent = true;
            if self.paced && !pace::may_send(tick, self.recorded) {
                self.held = Some((tick, frame));
                return Ok(Next::Sleep(pace::POLL));
            }
            // A stopped vehicle end fills the line: the frame is lost, the link goes on.
            self.out.send(&frame)?;
        }
        if let Some(zero_drive) = (!woken && !sent).then(|| line.silent()).flatten() {
            self.out.send(&zero_drive)?; // the servo is silent
        }
        Ok(Next::Wait)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_ipc_types::{Joints, Stamp, Status};
    use hexapod_task::{Clock, InProcess, Pace};
    use hexapod_vehicle::data_link::wire::{Decoder, Payload};

    #[derive(Default)]
    struct Wire(Vec<u8>);

    impl SerialOut for Wire {
        fn send(&mut self, frame: &[u8]) -> std::io::Result<bool> {
            self.0.extend_from_slice(frame);
            Ok(true)
        }
    }

    /// The drive frames on the wire: (tick, a zero drive).
    fn frames(wire: &[u8]) -> Vec<(u64, bool)> {
        let mut d = Decoder::new();
        d.push(wire);
        std::iter::from_fn(|| d.next_frame())
            .map(|f| match f.payload {
                Payload::Drives(d) => (f.tick, d == hexapod_vehicle::data_link::Drives::STOP),
                _ => (f.tick, false),
            })
            .collect()
    }

    /// Joints of `tick` that drive (enabled, a code off zero on every joint).
    fn joints(tick: u64) -> Joints {
        let mut j = Joints {
            stamp: Stamp {
                tick,
                ..Stamp::default()
            },
            enabled: 1,
            ..Joints::default()
        };
        j.drives.iter_mut().for_each(|d| *d = 10);
        j
    }

    fn task(pace: Pace, paced: bool) -> DriveTask<Wire> {
        DriveTask::new(
            DriveLine::new(Clock::new(0.01, pace)),
            Wire::default(),
            paced,
            Duration::from_millis(100),
            Arc::new(AtomicU64::new(0)),
            Arc::new(AtomicBool::new(false)),
        )
    }

    #[test]
    fn each_joints_is_a_drive_frame_answered_by_a_status_stamped_when_it_arrived() {
        let driver = InProcess::new(Clock::new(0.01, Pace::Lockstep));
        let mut t = task(Pace::Lockstep, false);
        driver.set_now_ns(42);
        driver.deliver("link", topics::JOINTS, joints(7));
        assert_eq!(driver.step(&mut t, true).unwrap(), Next::Wait);
        let s: Status = driver.take(topics::STATUS).unwrap();
        assert_eq!((s.stamp.tick, s.stamp.t_pub_ns), (7, 42));
        assert_eq!(frames(&t.out().0), [(7, false)]);
        // An older tick (a restarted servo's history) is dropped.
        driver.deliver("link", topics::JOINTS, joints(5));
        driver.step(&mut t, true).unwrap();
        assert!(driver.take(topics::STATUS).is_none());
        assert_eq!(frames(&t.out().0).len(), 1);
    }

    #[test]
    fn paced_drives_wait_for_the_launcher_and_go_once_it_has_caught_up() {
        let driver = InProcess::new(Clock::new(0.01, Pace::Lockstep));
        let mut t = task(Pace::Lockstep, true);
        let ahead = pace::RECORDER_LAG_TICKS + 1;
        driver.deliver("link", topics::JOINTS, joints(ahead));
        assert_eq!(driver.step(&mut t, true).unwrap(), Next::Sleep(pace::POLL));
        assert!(
            t.out().0.is_empty(),
            "held: the launcher has drained nothing"
        );
        // Still held until the launcher's progress says it may go.
        assert_eq!(driver.step(&mut t, false).unwrap(), Next::Sleep(pace::POLL));
        let mut progress = Status::default();
        progress.stamp.tick = 1;
        driver.deliver("link", topics::RECORDED, progress);
        assert_eq!(driver.step(&mut t, false).unwrap(), Next::Wait);
        assert_eq!(frames(&t.out().0), [(ahead, false)]);
    }

    #[test]
    fn a_silent_servo_gets_zero_drive_in_real_time_and_nothing_in_lockstep() {
        let driver = InProcess::new(Clock::new(0.01, Pace::RealTime));
        let mut rt = task(Pace::RealTime, false);
        driver.deliver("link", topics::JOINTS, joints(3));
        driver.step(&mut rt, true).unwrap();
        // The watchdog's time passed without Joints.
        driver.step(&mut rt, false).unwrap();
        assert_eq!(frames(&rt.out().0), [(3, false), (3, true)]);
        let mut lockstep = task(Pace::Lockstep, false);
        driver.step(&mut lockstep, false).unwrap();
        assert!(lockstep.out().0.is_empty());
    }
}
