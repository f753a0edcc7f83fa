//! The recorder's loop of `hexapod run`: every sample the drain ([`crate::drain`]) took out of
//! the graph is checked for a gap before it, recorded, and counted into the summary and the
//! timing; each pass also supervises the services, watches lateness and silence, and decides
//! when the run is over.

use crate::fault::Fault;
use std::time::{Duration, Instant};

use hexapod_ipc_types::{EventKind, Source, StopReason, topics};
use hexapod_recording::Sample;
use hexapod_recording::gaps::SeqWatch;
use hexapod_runtime::graph::Graph;
use hexapod_runtime::stall_probe::StallProbe;

use crate::drain::Drain;
use crate::events::Events;
use crate::run::{LateWatch, RunOptions, RunSummary, Sink, send_stall};
use crate::supervisor::{Services, event};

/// A real-time graph silent this long is recorded as an Event (the vehicle or its line paused).
const SILENT_EVENT: Duration = Duration::from_secs(1);
/// A real-time vehicle that has run to its end is waited for this long for the control path's
/// last ticks.
const END_GRACE: Duration = Duration::from_secs(2);
/// ... and this long is a fault (a paused VM resumes well within it).
const REALTIME_STALL: Duration = Duration::from_secs(60);
/// A graph that has sent no Feedback since its start is a fault after this long (a servo bus's
/// link waits 10 s for every servo to answer, and names the one that does not).
const START_STALL: Duration = Duration::from_secs(15);
/// A lockstep graph silent this long is a fault (every sample is owed at once).
const LOCKSTEP_STALL: Duration = Duration::from_secs(5);
/// Seconds of a run recorded after the vehicle tipped over, before it ends.
const TIP_GRACE_S: f64 = 1.0;
/// Samples recorded in one pass at most, so that supervision and the lateness watch keep their
/// pace while a backlog is written.
const PASS_BUDGET: usize = 4096;

/// What the loop keeps of the samples it has seen.
struct Seen {
    /// The last tick of the run (its end tick less one).
    last_tick: u64,
    start_xy: Option<(f64, f64)>,
    joints_done: bool,
    truth_done: bool,
    link_done: bool,
    tick_now: u64,
    feedback_tick: u64,
    plan_tick: u64,
    truth_tick: u64,
    /// A Feedback has come: the graph has started.
    heard: bool,
    /// The operator has taken over from the script (a Command of another driver): a run that
    /// waits for its driver (`RunOptions::open_end`) then goes on until the console closes.
    taken_over: bool,
    /// The run waits for its driver (`RunOptions::open_end`): its services have no end, and
    /// while the script drives, what they send after the script's end is not the run's.
    open_end: bool,
    /// Every sample's number, so that none is lost without a trace.
    seqs: SeqWatch,
}

/// The run's parts the loop works with, each borrowed once.
pub(crate) struct Loop<'a, 'r> {
    pub opts: &'a RunOptions,
    pub end_tick: u64,
    pub graph: &'a Graph,
    pub drain: &'a mut Drain,
    pub sink: &'a mut Sink<'r>,
    pub services: &'a mut Services,
    pub events: &'a Events,
    pub hangup: Option<&'a nix::sys::signalfd::SignalFd>,
    /// `hexapod snapshot` (SIGUSR1) asks the flight recorder for a snapshot.
    pub snapshot_asked: Option<&'a nix::sys::signalfd::SignalFd>,
    pub summary: &'a mut RunSummary,
    pub timing: &'a mut hexapod_analysis::profile::Timing,
    pub probe: Option<StallProbe>,
}

impl Seen {
    fn new(end_tick: u64, simulated: bool, open_end: bool) -> Seen {
        Seen {
            // The run is complete when the last tick's Joints, the vehicle's truth for it and
            // the link's Status of it are in: they come from different processes, so any may
            // be recorded last.
            last_tick: end_tick.saturating_sub(1),
            start_xy: None,
            joints_done: false,
            truth_done: !simulated,
            link_done: false,
            tick_now: 0,
            feedback_tick: 0,
            plan_tick: 0,
            truth_tick: 0,
            heard: false,
            taken_over: false,
            open_end,
            seqs: SeqWatch::default(),
        }
    }

    fn complete(&self) -> bool {
        self.joints_done && self.truth_done && self.link_done
    }
}

/// One sample: a gap before it is an Event; then it is recorded and counted. Returns whether
/// it was the graph talking (the launcher's own Events are not); an error is a fault that
/// stops the run.
fn one(
    sample: Sample,
    seen: &mut Seen,
    sink: &mut Sink<'_>,
    events: &Events,
    s: &mut RunSummary,
    timing: &mut hexapod_analysis::profile::Timing,
) -> Result<bool, Fault> {
    // Past the script's end of a run the operator never took: not the run's (a run that ends
    // with its script records its ticks, as one with an end of its own does).
    if seen.open_end && !seen.taken_over && sample.topic_and_stamp().1.tick > seen.last_tick {
        return Ok(false);
    }
    let tipped_before = s.tipped_at_tick.is_some();
    // The flight recorder's replay and triggers see every sample (it holds what is written).
    if let Some(e) = sink.flight_take(&sample) {
        events.send(e);
    }
    let mut out = Recorded {
        seen,
        sink,
        events,
        s,
    };
    let talking = match &sample {
        Sample::Command(m) => out.record(topics::COMMAND, m),
        Sample::Key(m) => out.record(topics::KEY, m),
        Sample::Teleop(m) => out.record(topics::TELEOP, m),
        Sample::Feedback(m) => out.record(topics::FEEDBACK, m),
        Sample::Plan(m) => out.record(topics::PLAN, m),
        Sample::Joints(m) => out.record(topics::JOINTS, m),
        Sample::Event(m) => out.record(topics::EVENT, m),
        Sample::Status(m) => out.record(topics::STATUS, m),
        Sample::Truth(m) => out.record(topics::TRUTH, m),
        Sample::Remote(m) => out.record(topics::REMOTE, m),
        Sample::Link(m) => out.record(topics::LINK, m),
    }?;
    note(&sample, seen, sink, s, timing);
    // The plan (TIPPED) or the truth that first says the vehicle tipped over: said once.
    if let (false, Some(tick)) = (tipped_before, s.tipped_at_tick) {
        tracing::error!(tick, "the vehicle tipped over: its drives are stopped");
        events.send(event(
            tick,
            EventKind::VehicleTipped,
            Source::Launcher,
            tick as i64,
            "TIPPED: the vehicle tipped over; drives stopped",
        ));
    }
    Ok(talking)
}

/// Where a sample is recorded, and what its gaps are counted in.
struct Recorded<'r, 'a> {
    seen: &'r mut Seen,
    sink: &'r mut Sink<'a>,
    events: &'r Events,
    s: &'r mut RunSummary,
}

impl Recorded<'_, '_> {
    /// Records `m` on `topic`; a gap in its seqs is an Event and in the summary. Returns
    /// whether a service sent it (the launcher's own do not show that the graph is alive).
    fn record<T: hexapod_ipc_types::Stamped>(
        &mut self,
        topic: topics::Topic<T>,
        m: &T,
    ) -> Result<bool, Fault> {
        let stamp = *m.stamp();
        if let Some(gap) = self
            .seen
            .seqs
            .see(topic.name(), stamp.source, stamp.seq, stamp.tick)
        {
            tracing::error!("hexapod run: {gap}");
            let (a, b) = gap.ticks();
            self.events.send(event(
                self.seen.tick_now,
                EventKind::RecordingGap,
                Source::Launcher,
                gap.lost as i64,
                &format!("{}: ticks {a}-{b} lost", gap.topic),
            ));
            self.s.recording_gaps.push(gap);
        }
        for e in self.sink.write(topic, m)? {
            self.events.send(e);
        }
        Ok(stamp.source != Source::Launcher as u32)
    }
}

/// What a recorded sample tells the run: how far each stage has come, the 3D view, the
/// timing profile and the summary.
fn note(
    sample: &Sample,
    seen: &mut Seen,
    sink: &mut Sink<'_>,
    s: &mut RunSummary,
    timing: &mut hexapod_analysis::profile::Timing,
) {
    match *sample {
        Sample::Command(m) => {
            timing.command(&m);
            let by = hexapod_ipc_types::Driver::from_code(m.driver);
            if !matches!(
                by,
                hexapod_ipc_types::Driver::Script | hexapod_ipc_types::Driver::Unknown
            ) {
                // Not logged: the console owns the terminal (its input line says it).
                seen.taken_over = true;
            }
        }
        Sample::Remote(m) => timing.remote(&m),
        Sample::Key(_) | Sample::Teleop(_) | Sample::Link(_) => {}
        Sample::Feedback(m) => {
            sink.view(|v| v.feedback(m));
            timing.feedback(&m);
            seen.feedback_tick = seen.feedback_tick.max(m.stamp.tick);
            seen.heard = true;
        }
        Sample::Plan(m) => {
            sink.view(|v| v.plan(m));
            s.plan(&m);
            timing.plan(&m);
            seen.plan_tick = seen.plan_tick.max(m.stamp.tick);
        }
        Sample::Joints(m) => {
            timing.joints(&m);
            s.ticks = s.ticks.max(m.stamp.tick + 1);
            seen.joints_done |= m.stamp.tick >= seen.last_tick;
            seen.tick_now = m.stamp.tick;
        }
        Sample::Event(m) => {
            if m.kind == EventKind::FeedbackStale as u32 {
                s.feedback_stale += 1;
            }
            // The launcher's own events (start, exits, restarts, lateness) in the log too; a
            // service's log line it forwarded is in it already.
            if m.stamp.source == Source::Launcher as u32
                && m.kind != EventKind::Log as u32
                && m.kind != EventKind::MachineStall as u32
            {
                sink.log(&crate::service_log::LogLine::of_event(&m), m.stamp.tick);
            }
        }
        Sample::Status(m) => {
            timing.status(&m);
            if m.stamp.source == Source::Link as u32 {
                s.link_dropped = s.link_dropped.max(m.dropped);
                s.link_watchdog_stops = s.link_watchdog_stops.max(m.deadline_misses);
                seen.link_done |= m.stamp.tick >= seen.last_tick;
            }
        }
        Sample::Truth(m) => {
            sink.view(|v| v.truth(m));
            s.truth(&m, &mut seen.start_xy);
            seen.truth_done |= m.stamp.tick >= seen.last_tick;
            seen.truth_tick = seen.truth_tick.max(m.stamp.tick);
        }
    }
}

impl Loop<'_, '_> {
    /// Ticks recorded after a tip before the run ends.
    fn tip_grace_ticks(&self) -> u64 {
        (TIP_GRACE_S / self.opts.dt_s()).ceil() as u64
    }

    /// Records every sample until the run is complete, interrupted or faulted, then ends it
    /// ([`Loop::stop`]).
    pub(crate) fn record(&mut self) -> anyhow::Result<()> {
        let mut seen = Seen::new(
            self.end_tick,
            self.opts.graph.device().is_none(),
            self.opts.open_end,
        );
        self.run(&mut seen)?;
        self.stop(&mut seen);
        Ok(())
    }

    /// The loop of [`Loop::record`].
    fn run(&mut self, seen: &mut Seen) -> anyhow::Result<()> {
        let mut watch = LateWatch::new(self.opts.dt_s());
        let mut last_progress = Instant::now();
        // A silent graph (a paused vehicle): an Event after a second, a fault after a minute.
        let mut silent_reported = false;
        loop {
            let Some(any) = self.take_samples(seen) else {
                return Ok(());
            };
            if self.drain.failed() {
                let why = self.drain.failure();
                self.summary.faults.push(format!("{why:#}"));
                return Ok(());
            }
            if let Some(stop) = self.pass(seen, &mut watch)? {
                if let Err(f) = stop {
                    self.summary.faults.push(f.to_string());
                }
                return Ok(());
            }
            let tip_grace = self.tip_grace_ticks();
            let s = &mut *self.summary;
            if let Some(t) = s.tipped_at_tick
                && s.ticks > t + tip_grace
            {
                // The aftermath of a tip is recorded for a second; then the run ends.
                return Ok(());
            }
            // A run that waits for its driver, untaken at the script's end: over (its services
            // have no end of their own, so the graph never falls silent to say so).
            if self.opts.open_end && !seen.taken_over && seen.complete() {
                return Ok(());
            }
            if any {
                if silent_reported {
                    silent_reported = false;
                    self.events.send(event(
                        seen.tick_now,
                        EventKind::ServiceRecovered,
                        Source::Launcher,
                        last_progress.elapsed().as_millis() as i64,
                        "the graph is talking again",
                    ));
                }
                last_progress = Instant::now();
                continue;
            }
            if seen.complete() && !(self.opts.open_end && seen.taken_over) {
                // Complete, and one more pass found nothing: the samples published between
                // the last ticks' Joints and their Feedback are all recorded.
                return Ok(());
            }
            let silent = last_progress.elapsed();
            if self.quiet(seen, silent, &mut silent_reported) {
                return Ok(());
            }
            // Sleep a little: the drain wakes on the Joints, and the loop on what it queued.
            self.drain
                .wait(Duration::from_secs_f64(self.opts.dt_s().min(0.005)))?;
        }
    }

    /// Up to a pass's budget of samples recorded: whether a service sent any, or `None` when
    /// a fault ends the run (in the summary).
    fn take_samples(&mut self, seen: &mut Seen) -> Option<bool> {
        let mut any = false;
        for _ in 0..PASS_BUDGET {
            let Some(sample) = self.drain.next() else {
                break;
            };
            match one(
                sample,
                seen,
                self.sink,
                self.events,
                self.summary,
                self.timing,
            ) {
                Ok(talking) => any |= talking,
                Err(f) => {
                    self.summary.faults.push(f.to_string());
                    return None;
                }
            }
        }
        Some(any)
    }

    /// The graph has said nothing for `silent`: a vehicle that ended before the control path
    /// did, a silent vehicle (an Event, once), or a stall (a fault). Whether the run is over.
    fn quiet(&mut self, seen: &Seen, silent: Duration, silent_reported: &mut bool) -> bool {
        let simulated = self.opts.graph.device().is_none();
        let s = &mut *self.summary;
        if seen.truth_done
            && self.opts.clock().ticks_by_time()
            && !self.opts.open_end
            && silent > END_GRACE
        {
            // The vehicle has run to its end, and the control path, late after a stall,
            // left its last ticks out (a real-time planner skips a backlog): the run is
            // over (and ended early, which the run's summary says).
            self.events.send(event(
                seen.tick_now,
                EventKind::ServiceLate,
                Source::Launcher,
                seen.last_tick.saturating_sub(s.ticks.saturating_sub(1)) as i64,
                "the vehicle ended before the control path reached its last tick",
            ));
            s.late_episodes += 1;
            return true;
        }
        if self.opts.clock().ticks_by_time() && silent > SILENT_EVENT && !*silent_reported {
            // The vehicle (or its line) went quiet: recorded, and waited for.
            *silent_reported = true;
            s.late_episodes += 1;
            s.vehicle_silent += 1;
            self.events.send(event(
                seen.tick_now,
                EventKind::ServiceLate,
                if simulated { Source::Sim } else { Source::Link },
                silent.as_millis() as i64,
                "the vehicle is silent",
            ));
        }
        let limit = if !seen.heard {
            START_STALL
        } else if !self.opts.clock().ticks_by_time() {
            LOCKSTEP_STALL
        } else {
            REALTIME_STALL
        };
        if silent > limit && !self.services.restarting() {
            s.faults.push(format!(
                "the graph stalled for {} s{}",
                limit.as_secs(),
                if seen.heard {
                    ""
                } else {
                    " at its start: no Feedback ever came"
                }
            ));
            return true;
        }
        false
    }

    /// A pass's work besides the samples: stalls, logs, the 3D view, lockstep progress,
    /// lateness, hang-up, the console, supervision and Ctrl-C. `Some` ends the run (with a
    /// fault, or not).
    fn pass(
        &mut self,
        seen: &mut Seen,
        watch: &mut LateWatch,
    ) -> anyhow::Result<Option<Result<(), Fault>>> {
        let (s, events, tick_now) = (&mut *self.summary, self.events, seen.tick_now);
        for stall in self.probe.iter().flat_map(StallProbe::drain) {
            send_stall(events, self.timing, tick_now, stall);
        }
        if let Some(logs) = &self.services.logs {
            for line in logs.drain() {
                if line.level >= crate::service_log::Level::Warning && !line.evented {
                    let text = format!("{}: {}", line.service, line.message);
                    events.send(event(
                        tick_now,
                        EventKind::Log,
                        Source::Launcher,
                        line.level as i64,
                        &text,
                    ));
                }
                self.sink.log(&line, tick_now);
            }
        }
        match self.sink.write_view() {
            Ok(None) => {}
            Ok(Some(e)) => events.send(e),
            Err(f) => return Ok(Some(Err(f))),
        }
        self.sink.progress(s.ticks.saturating_sub(1))?;
        if self.opts.clock().ticks_by_time()
            && s.ticks > 0
            && let Some(e) = watch.update(
                tick_now,
                seen.truth_tick,
                seen.feedback_tick,
                seen.plan_tick,
                s.ticks - 1,
            )
        {
            if e.kind == EventKind::ServiceLate as u32 {
                s.late_episodes += 1;
            }
            events.send(e);
        }
        if self
            .snapshot_asked
            .is_some_and(|h| matches!(h.read_signal(), Ok(Some(_))))
        {
            self.sink.flight_trigger(tick_now, "hexapod snapshot");
        }
        if self
            .hangup
            .is_some_and(|h| matches!(h.read_signal(), Ok(Some(_))))
        {
            // The terminal went away (its window closed): stop as on Ctrl-C, before the
            // console's failing restarts.
            s.interrupted = true;
            return Ok(Some(Ok(())));
        }
        if self.opts.console && self.services.console_closed() {
            s.interrupted = true;
            s.console_closed = true;
            return Ok(Some(Ok(())));
        }
        // Reap and restart, and look for Ctrl-C, every pass.
        if let Err(f) = self
            .services
            .supervise(&self.opts.graph.supervision, events, tick_now)
        {
            return Ok(Some(Err(f)));
        }
        if self.graph.wait(Duration::ZERO).is_err() {
            s.interrupted = true;
            return Ok(Some(Ok(())));
        }
        Ok(None)
    }
}

impl Loop<'_, '_> {
    /// The end of a run: an early end is a fault; the cause of a failed run is an Event, once;
    /// the Stopped event; then the samples the drain still holds, each recorded (a write
    /// error is a fault).
    fn stop(&mut self, seen: &mut Seen) {
        let tick_now = seen.tick_now;
        if let Some(p) = self.probe.take() {
            let (rest, _) = p.finish();
            for stall in rest {
                send_stall(self.events, self.timing, tick_now, stall);
            }
        }
        let s = &mut *self.summary;
        if !s.interrupted && s.faults.is_empty() && !s.tipped_over && s.ticks < self.end_tick {
            s.faults.push(format!(
                "the run ended early: the control path reached tick {} of {}",
                s.ticks, self.end_tick
            ));
        }
        if let Some((tick, why)) = self.sink.lost() {
            s.recording_lost_from_tick = Some(tick);
            s.recording_error = Some(why);
        }
        let outcome = match s.failure() {
            Some(why) => {
                tracing::error!("hexapod run failed: {why}");
                self.events.send(event(
                    tick_now,
                    EventKind::RunFailed,
                    Source::Launcher,
                    0,
                    &why,
                ));
                StopReason::Fault
            }
            None if s.interrupted => StopReason::Interrupted,
            None => StopReason::Clean,
        };
        self.events.send(event(
            tick_now,
            EventKind::Stopped,
            Source::Launcher,
            i64::from(outcome as u32),
            "graph stopped",
        ));
        // The stop event is recorded before the recording closes.
        std::thread::sleep(Duration::from_millis(5));
        if let Err(e) = self.drain.stop() {
            s.faults.push(format!("{e:#}"));
        }
        while let Some(sample) = self.drain.next() {
            if let Err(f) = one(sample, seen, self.sink, self.events, s, self.timing) {
                s.faults.push(f.to_string());
                break;
            }
        }
        // A snapshot asked for in the run's last second: written with what there is.
        if let Some(e) = self.sink.flight_write() {
            self.events.send(e);
        }
    }
}
