//! The operator's step height (OSU Hexapod, default gait, flat ground): the Command's
//! `step_height_m` sets how high a transfer foot rises above the ground it left, within the
//! vehicle file's `[gait]` range; a missing, broken or out-of-range request is the file's value
//! or the range's end. The walk keeps following the stick at every height.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::Path;

use hexapod_closed_loop::ClosedLoop;
use hexapod_closed_loop::gait_bench::sequence;
use hexapod_planner::{Command, Mode};
use hexapod_sim::Scenario;

const DT: f64 = 0.01;
/// Ticks before the feet are measured (two interchanges at full stick).
const WARM_UP_TICKS: usize = 300;

fn stood() -> ClosedLoop {
    let scenario = Scenario::from_toml_str(
        "name = \"flat\"\nvehicle = \"../vehicles/osu-hexapod.toml\"\n",
        "step-height test",
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/scenarios"),
    )
    .unwrap();
    let mut cl = ClosedLoop::new(scenario, DT);
    sequence(&mut cl, Mode::Normalize, 60_000).unwrap();
    sequence(&mut cl, Mode::TripodInitialize, 10_000).unwrap();
    cl
}

/// Walks forward for 10 s asking for `step_height_m`: the highest a foot rose above the flat
/// ground (truth), the step height the plans reported, and the distance walked.
fn walk(step_height_m: f64) -> (f64, f64, f64) {
    let mut cl = stood();
    let start = cl.simulator().truth(cl.sim_state()).pose.position_world_m;
    let command = Command {
        step_height_m,
        ..Command::new(Mode::DualTripod, [0.0, 1.0, 0.0])
    };
    let (mut top, mut reported) = (f64::NEG_INFINITY, 0.0);
    for k in 0..1000 {
        let t = cl.step(&command);
        assert!(!t.truth.tipped_over);
        assert_eq!(t.plan.special_count, 0);
        // After the first interchanges: Tripod Initialize leaves a tripod at the seed's height.
        if k >= WARM_UP_TICKS {
            top = t.truth.feet_world_m.iter().map(|p| p.z).fold(top, f64::max);
        }
        reported = t.plan.step_height_m;
    }
    let end = cl.simulator().truth(cl.sim_state()).pose.position_world_m;
    (top, reported, end.x - start.x)
}

#[test]
fn a_transfer_foot_rises_the_operators_step_height_within_the_vehicles_range() {
    let cfg = stood().planner().vehicle().config().clone();
    let range = cfg.gait.step_height_range(&cfg.geometry);
    let speed = cfg.joystick.tripod_linear_m_s;
    for (asked, expect) in [
        (0.0, range.default_m),
        (f64::NAN, range.default_m),
        (-0.05, range.default_m),
        (0.1016, 0.1016),
        (5.0, range.max_m),
        (0.001, range.min_m),
    ] {
        let (top, reported, walked) = walk(asked);
        assert_eq!(reported, expect, "asked {asked}");
        // The foot rises the step above the ground it left (the actuators lag a little).
        assert!(
            (top - expect).abs() < 0.15 * expect + 0.005,
            "asked {asked}: rose {top} m, expected {expect}"
        );
        assert!(
            walked > 0.95 * speed * 10.0,
            "asked {asked}: walked {walked}"
        );
    }
}
