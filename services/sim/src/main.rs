//! `hexapod-sim`: the simulated vehicle at the far end of the serial link. It creates a
//! pseudo-terminal pair, writes the slave's path to `--pty-path-file` for the link driver,
//! answers drive frames with feedback frames, and publishes the ground truth.
//!
//! Lockstep: each drive frame for tick n is integrated at once and answered with the feedback of
//! tick n+1. Real time: one step per period with the latest drives (the vehicle's own watchdog
//! zeroes them when none arrive).

use std::io::{Read, Write};
use std::time::{Duration, Instant};

use clap::Parser;
use hexapod_ipc_types::graph::Graph;
use hexapod_ipc_types::{Source, Stamp, Truth, monotonic_ns};
use hexapod_sim::Scenario;
use hexapod_sim::sim::truth_message;
use hexapod_vehicle::data_link::Drives;
use hexapod_vehicle::data_link::wire::{Decoder, Frame, Payload};
use serialport::SerialPort as _;

#[derive(Parser)]
struct Args {
    /// The scenario file.
    #[arg(long)]
    scenario: std::path::PathBuf,
    /// Tick period, s.
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Answer each drive frame at once instead of pacing by the clock.
    #[arg(long)]
    lockstep: bool,
    /// Where to write the pseudo-terminal's path.
    #[arg(long)]
    pty_path_file: std::path::PathBuf,
    /// Test aid: before every Nth feedback frame, put line noise on the wire (junk bytes, a sync
    /// pattern, and a copy of the frame with a flipped bit), to exercise the link's resync.
    #[arg(long)]
    line_noise_every: Option<u64>,
    /// Send nothing until this file exists (the launcher creates it once every service listens).
    #[arg(long)]
    start_file: Option<std::path::PathBuf>,
    /// The scenario's end: the run covers ticks 0..end-1, so the last feedback sent is for
    /// end-1; the vehicle then stands idle.
    #[arg(long)]
    end_tick: Option<u64>,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let scenario = Scenario::load(&args.scenario)?;
    let (mut master, slave) = serialport::TTYPort::pair()?;
    let path = slave
        .name()
        .ok_or_else(|| anyhow::anyhow!("the pseudo-terminal has no name"))?;
    let tmp = args.pty_path_file.with_extension("tmp");
    std::fs::write(&tmp, &path)?;
    std::fs::rename(&tmp, &args.pty_path_file)?;
    master.set_timeout(Duration::from_millis(10))?;
    let graph = Graph::join("sim")?;
    let truth = graph.publisher::<Truth>("truth")?;
    let sim = &scenario.simulator;
    let mut state = scenario.initial_state;
    let mut feedback = sim.sensors(&state);
    let (mut tick, mut seq, mut frame_seq) = (0u64, 0u64, 0u32);
    let mut decoder = Decoder::new();
    let mut buf = [0u8; 4096];
    let mut publish = |tick: u64, state: &hexapod_sim::SimState| -> anyhow::Result<()> {
        seq += 1;
        let stamp = Stamp {
            tick,
            seq,
            t_pub_ns: monotonic_ns(),
            source: Source::Sim as u32,
            flags: 0,
        };
        truth.send(truth_message(&sim.truth(state), stamp))?;
        Ok(())
    };
    if let Some(start) = &args.start_file {
        while !start.exists() {
            if graph.wait(Duration::from_millis(2)).is_err() {
                return Ok(());
            }
        }
    }
    publish(0, &state)?;
    let noise_every = args.line_noise_every.filter(|&n| n > 0);
    let mut send = |master: &mut serialport::TTYPort, tick: u64, fb| -> anyhow::Result<()> {
        frame_seq = frame_seq.wrapping_add(1);
        let frame = Frame {
            seq: frame_seq,
            tick,
            payload: Payload::Feedback(fb),
        }
        .encode();
        if noise_every.is_some_and(|n| tick % n == n - 1) {
            // Junk, a false sync, then the frame with one bit flipped, then the frame itself.
            let mut corrupt = frame.clone();
            let at = 3 + (tick as usize * 7) % (corrupt.len() - 3);
            corrupt[at] ^= 1 << (tick % 8);
            master.write_all(&[0x00, 0xA5, 0x13, 0x5A, 0xFF, 0xA5, 0x5A, 0x07])?;
            master.write_all(&corrupt)?;
        }
        master.write_all(&frame)?;
        Ok(())
    };
    send(&mut master, 0, feedback)?;
    let mut last_sent = Instant::now();
    let mut next_step = Instant::now() + Duration::from_secs_f64(args.dt);
    let mut pending: Option<Drives> = None;
    while graph.wait(Duration::ZERO).is_ok() {
        let ended = args.end_tick.is_some_and(|end| tick + 1 >= end);
        if !args.lockstep {
            // Real time: never sleep past the next step (the period is the vehicle's clock);
            // past the scenario's end there is no next step, and the vehicle just stands by
            // (without this it would poll the line with a zero timeout until stopped).
            let left = if ended {
                Duration::from_millis(10)
            } else {
                next_step.saturating_duration_since(Instant::now())
            };
            master.set_timeout(left.min(Duration::from_millis(10)))?;
        }
        match master.read(&mut buf) {
            Ok(n) => decoder.push(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted
                ) => {}
            Err(e) => return Err(e.into()),
        }
        while let Some(frame) = decoder.next_frame() {
            let Payload::Drives(d) = frame.payload else {
                continue;
            };
            if args.end_tick.is_some_and(|end| tick + 1 >= end) {
                continue;
            }
            if args.lockstep {
                if frame.tick != tick {
                    continue; // not for the tick we are at
                }
                (state, feedback) = sim.step(&state, Some(&d), args.dt);
                tick += 1;
                send(&mut master, tick, feedback)?;
                publish(tick, &state)?;
                last_sent = Instant::now();
            } else {
                pending = Some(d);
            }
        }
        if args.end_tick.is_some_and(|end| tick + 1 >= end) {
            continue;
        }
        if args.lockstep {
            // Until the link is listening, repeat the current feedback (it drops duplicates).
            if last_sent.elapsed() > Duration::from_millis(100) {
                send(&mut master, tick, feedback)?;
                last_sent = Instant::now();
            }
        } else if Instant::now() >= next_step {
            (state, feedback) = sim.step(&state, pending.take().as_ref(), args.dt);
            tick += 1;
            send(&mut master, tick, feedback)?;
            publish(tick, &state)?;
            next_step += Duration::from_secs_f64(args.dt);
        }
    }
    drop(slave);
    Ok(())
}
