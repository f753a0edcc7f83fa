//! `hexapod-servo`: for each Plan(n), with Feedback(n), the Jacobian servo -> Joints(n).

use std::collections::VecDeque;
use std::time::Duration;

use clap::Parser;
use hexapod_ipc_types::graph::Graph;
use hexapod_ipc_types::{Feedback, Joints, Plan, Source, Stamp, monotonic_ns};
use hexapod_servo::{ServoParams, ipc, servo};
use hexapod_vehicle::Vehicle;

/// Feedback kept to match plans against.
const RECENT_FEEDBACK: usize = 16;

#[derive(Parser)]
struct Args {
    /// The vehicle file.
    #[arg(long)]
    vehicle: std::path::PathBuf,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let vehicle = Vehicle::load(&args.vehicle)?;
    let params = ServoParams::default();
    let graph = Graph::join("servo")?;
    let plans = graph.subscriber::<Plan>("plan")?;
    let feedback = graph.reader::<Feedback>("feedback")?;
    let joints = graph.publisher::<Joints>("joints")?;
    // The last few Feedback: two may arrive before a plan (a vehicle catching up), and each
    // plan is served with exactly the Feedback it was made from.
    let mut recent: VecDeque<Feedback> = VecDeque::with_capacity(RECENT_FEEDBACK);
    let mut seq = 0;
    while graph.wait(Duration::ZERO).is_ok() {
        if !plans.wait(Duration::from_millis(200))? {
            // Idle: a restarted link gets the last joints.
            joints.refresh()?;
        }
        while let Some(plan) = plans.try_recv()? {
            while let Some(fb) = feedback.try_recv()? {
                if recent.len() == RECENT_FEEDBACK {
                    recent.pop_front();
                }
                recent.push_back(fb);
            }
            let Some(fb) = recent
                .iter()
                .rev()
                .find(|f| f.stamp.seq == plan.feedback_seq)
                .copied()
            else {
                continue;
            };
            let out = servo(
                &vehicle,
                &params,
                &ipc::joint_positions(&fb),
                &ipc::targets(&plan),
                true,
            );
            seq += 1;
            let stamp = Stamp {
                tick: plan.stamp.tick,
                seq,
                t_pub_ns: 0,
                source: Source::Servo as u32,
                flags: 0,
            };
            let mut sample = ipc::joints(&out, stamp, plan.stamp.seq, fb.stamp.seq, true);
            // Stamped as it is published (hexapod profile's stage boundary).
            sample.stamp.t_pub_ns = monotonic_ns();
            joints.send(sample)?;
        }
    }
    Ok(())
}
