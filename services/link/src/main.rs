//! `hexapod-link`: the serial link driver. Feedback frames from the vehicle become Feedback(n)
//! samples; Joints(n) samples become drive frames, each followed by a Status(n) sample stamped
//! with the time the Joints arrived (the last hop of the control path, for profiling), its
//! watchdog stops and the frames dropped so far. The same driver serves the simulator's
//! pseudo-terminal and a real `/dev/tty*` device.

use std::io::{Read, Write};
use std::time::Duration;

use clap::Parser;
use hexapod_ipc_types::graph::Graph;
use hexapod_ipc_types::{Feedback, Joints, Source, Stamp, Status, monotonic_ns};

/// `Status::state` of a running service.
const STATE_RUNNING: u32 = 1;
use hexapod_link::ipc;
use hexapod_vehicle::Vehicle;
use hexapod_vehicle::data_link::wire::{Decoder, Frame, Payload};
use hexapod_vehicle::data_link::{Drives, FeedbackScales};

#[derive(Parser)]
struct Args {
    /// The serial device (the simulator's pseudo-terminal or a real port).
    #[arg(long)]
    device: String,
    /// Baud rate (ignored by a pseudo-terminal).
    #[arg(long, default_value_t = 1_000_000)]
    baud: u32,
    /// The vehicle file (for the feedback scales).
    #[arg(long)]
    vehicle: std::path::PathBuf,
    /// Lockstep: never send anything unasked (a zero-drive frame would be an extra tick).
    #[arg(long)]
    lockstep: bool,
    /// Without fresh Joints for this long, send zero drive (real time only).
    #[arg(long, default_value_t = 0.1)]
    watchdog_s: f64,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let scales = FeedbackScales::for_vehicle(&Vehicle::load(&args.vehicle)?);
    let port = serialport::new(&args.device, args.baud)
        .timeout(Duration::from_millis(20))
        .open_native()?;
    let mut writer = port.try_clone_native()?;
    // The termination request reaches one node of the process: the reader is told explicitly.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let dropped = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let reader = {
        let (stop, dropped) = (stop.clone(), dropped.clone());
        std::thread::spawn(move || receive(port, scales, &stop, &dropped))
    };
    let graph = Graph::join("link")?;
    let joints = graph.subscriber::<Joints>("joints")?;
    let status = graph.publisher::<Status>("status")?;
    let mut seq = 0u32;
    let mut last_tick = 0;
    // Zero-drive frames sent because the servo was silent.
    let mut watchdog_stops = 0u64;
    while graph.wait(Duration::ZERO).is_ok() {
        if reader.is_finished() {
            break; // the line failed (unplugged, hung up): its error ends the link
        }
        let woken = joints.wait(Duration::from_secs_f64(args.watchdog_s))?;
        let mut sent = false;
        while let Some(j) = joints.try_recv()? {
            if j.stamp.tick < last_tick {
                // Older than what is on the wire already (a restarted servo's history).
                continue;
            }
            let received_ns = monotonic_ns();
            seq = seq.wrapping_add(1);
            last_tick = j.stamp.tick;
            writer.write_all(
                &Frame {
                    seq,
                    tick: j.stamp.tick,
                    payload: Payload::Drives(ipc::drives(&j)),
                }
                .encode(),
            )?;
            sent = true;
            // The drives of this tick are on the wire: one health sample per tick, stamped with
            // the time the Joints arrived (it closes the control path for `hexapod profile`).
            status.send(Status {
                stamp: Stamp {
                    tick: j.stamp.tick,
                    seq: u64::from(seq),
                    t_pub_ns: received_ns,
                    source: Source::Link as u32,
                    flags: 0,
                },
                service: Source::Link as u32,
                state: STATE_RUNNING,
                restarts: 0,
                deadline_misses: watchdog_stops,
                dropped: dropped.load(std::sync::atomic::Ordering::Relaxed),
            })?;
        }
        if !woken && !sent && !args.lockstep {
            // The servo is silent: zero drive (design.md section 6).
            watchdog_stops += 1;
            seq = seq.wrapping_add(1);
            writer.write_all(
                &Frame {
                    seq,
                    tick: last_tick,
                    payload: Payload::Drives(Drives::STOP),
                }
                .encode(),
            )?;
        }
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    drop(writer);
    reader
        .join()
        .map_err(|_| anyhow::anyhow!("link reader panicked"))??;
    Ok(())
}

/// Reads the line, publishing each new feedback tick once (duplicates are dropped by tick).
fn receive(
    mut port: serialport::TTYPort,
    scales: FeedbackScales,
    stop: &std::sync::atomic::AtomicBool,
    dropped: &std::sync::atomic::AtomicU64,
) -> anyhow::Result<()> {
    let graph = Graph::join("link-rx")?;
    let publisher = graph.publisher::<Feedback>("feedback")?;
    let mut decoder = Decoder::new();
    let mut buf = [0u8; 4096];
    let mut last: Option<u64> = None;
    let mut seq = 0;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) && graph.wait(Duration::ZERO).is_ok() {
        match port.read(&mut buf) {
            // Readable and empty: the far end hung up (a pseudo-terminal closed, a USB adapter
            // pulled). The link exits with the reason; the supervisor decides what follows.
            Ok(0) => anyhow::bail!("the serial line hung up"),
            Ok(n) => decoder.push(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted
                ) =>
            {
                // Idle line: a restarted planner, servo or input gets the last feedback.
                publisher.refresh()?;
                continue;
            }
            Err(e) => return Err(e.into()),
        }
        while let Some(frame) = decoder.next_frame() {
            let Payload::Feedback(words) = frame.payload else {
                continue;
            };
            if last.is_some_and(|t| frame.tick <= t) {
                continue;
            }
            last = Some(frame.tick);
            seq += 1;
            let stamp = Stamp {
                tick: frame.tick,
                seq,
                t_pub_ns: 0,
                source: Source::Link as u32,
                flags: 0,
            };
            let stats = decoder.stats();
            dropped.store(stats.dropped_frames(), std::sync::atomic::Ordering::Relaxed);
            let mut sample = ipc::feedback(&words, &scales, stamp, &stats);
            // Stamped as it is published: the control path's clock starts here.
            sample.stamp.t_pub_ns = monotonic_ns();
            publisher.send(sample)?;
        }
    }
    Ok(())
}
