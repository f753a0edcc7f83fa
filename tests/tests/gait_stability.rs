//! UNSTABLE in Dual Tripod (OSU Hexapod, default gait): as in the precision modes, the gait
//! refuses a body motion that would take the support feet's static margin below the threshold.
//! The driving slows down (the body waits while the hovering tripod is put down) and never
//! stalls or tips. The threshold is raised above the margins of a normal walk so that the
//! safeguard has work to do; the vehicle file's own 3 in never binds on flat ground.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::Path;

use hexapod_closed_loop::ClosedLoop;
use hexapod_closed_loop::gait_bench::sequence;
use hexapod_planner::foot::{Foot, static_margin_m};
use hexapod_planner::{Command, Mode, Plan, Planner, Warnings};
use hexapod_sim::Scenario;
use hexapod_vehicle::Vehicle;

const DT: f64 = 0.01;
/// The raised threshold, m (a straight walk's tripod margin is about 0.15 m).
const THRESHOLD_M: f64 = 0.17;
/// Margins are equal within this, m.
const EPS_M: f64 = 1e-9;

/// A loop on flat ground whose planner has the raised threshold (or the file's), stood up.
fn stood(threshold_m: Option<f64>) -> ClosedLoop {
    let scenario = Scenario::from_toml_str(
        "name = \"flat\"\nvehicle = \"../vehicles/osu-hexapod.toml\"\n",
        "gait-stability test",
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/scenarios"),
    )
    .unwrap();
    let mut config = scenario.simulator.vehicle().config().clone();
    if let Some(t) = threshold_m {
        config.thresholds.static_margin_m = t;
    }
    let planner = Planner::new(Vehicle::from_config(config).unwrap());
    let mut cl = ClosedLoop::with_planner(scenario, planner, DT);
    sequence(&mut cl, Mode::Normalize, 60_000).unwrap();
    sequence(&mut cl, Mode::TripodInitialize, 10_000).unwrap();
    cl
}

/// The static margin of a plan's support feet at an attitude (the level frame the planner
/// judges in).
fn margin(plan: &Plan, pitch_rad: f64, roll_rad: f64) -> Option<f64> {
    let feet: Vec<Foot> = plan
        .feet
        .iter()
        .map(|f| Foot {
            phase: f.phase,
            ..Foot::standing(f.desired_pos_body_m)
        })
        .collect();
    static_margin_m(&feet, pitch_rad, roll_rad, None)
}

/// Drives `axes` for 20 s: the distance covered (m), the heading change (rad), and the ticks
/// with UNSTABLE. Every tick, judged at the attitude the planner measured: a body motion never
/// took the margin of an unchanged support set lower while it was below the threshold.
fn drive(cl: &mut ClosedLoop, axes: [f64; 3]) -> (f64, f64, usize) {
    let threshold = cl.planner().vehicle().config().thresholds.static_margin_m;
    let start = cl.simulator().truth(cl.sim_state()).pose;
    let mut unstable = 0;
    let mut last: Option<Plan> = None;
    for _ in 0..2000 {
        let t = cl.step(&Command::new(Mode::DualTripod, axes));
        assert!(!t.truth.tipped_over, "{axes:?}: tipped over");
        assert_eq!(t.plan.special_count, 0, "{axes:?}: SpecialSection");
        if t.plan.warnings.has(Warnings::UNSTABLE) {
            unstable += 1;
            assert_eq!(
                t.plan.body.linear_m_s.norm(),
                0.0,
                "UNSTABLE, yet the body moved"
            );
        }
        let measured = cl.simulator().scales().decode(&t.feedback);
        let (pitch, roll) = (measured.pitch_rad, measured.roll_rad);
        if let Some(before) = &last
            && before.feet.map(|f| f.phase) == t.plan.feet.map(|f| f.phase)
            && let (Some(m0), Some(m1)) =
                (margin(before, pitch, roll), margin(&t.plan, pitch, roll))
        {
            assert!(
                m1 >= threshold - EPS_M || m1 >= m0 - EPS_M,
                "{axes:?} tick {}: the body moved the margin to {m1} from {m0}",
                t.plan.tick
            );
        }
        last = Some(t.plan);
    }
    let end = cl.simulator().truth(cl.sim_state()).pose;
    (
        (end.position_world_m - start.position_world_m).xy().norm(),
        end.yaw_rad - start.yaw_rad,
        unstable,
    )
}

#[test]
fn dual_tripod_refuses_a_motion_below_the_margin_and_slows_down_instead() {
    for axes in [[0.0, 1.0, 0.0], [0.7, 0.7, 0.5]] {
        let (free_m, free_rad, none) = drive(&mut stood(None), axes);
        assert_eq!(none, 0, "{axes:?}: UNSTABLE at the file's threshold");
        let (m, rad, unstable) = drive(&mut stood(Some(THRESHOLD_M)), axes);
        assert!(unstable > 0, "{axes:?}: the raised threshold never bound");
        // Slower, never stalled: most of the free walk's distance and turn.
        assert!(m >= 0.8 * free_m, "{axes:?}: {m} m of {free_m}");
        if axes[2] != 0.0 {
            assert!(rad >= 0.8 * free_rad, "{axes:?}: {rad} rad of {free_rad}");
        }
    }
}
