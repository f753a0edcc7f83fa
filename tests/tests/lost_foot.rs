//! LOST FOOT in closed loop (OSU Hexapod, default gait): the ground gives way under a support
//! foot. The planner sees it from the force within a tick or two, stops the body, searches the
//! foot down, and walks on once it stands again; where there is no ground within reach it places
//! the foot at a second foothold. The vehicle never tips and never stands on fewer than three
//! loaded feet.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::Path;

use hexapod_closed_loop::gait_bench::sequence;
use hexapod_closed_loop::{ClosedLoop, Tick};
use hexapod_planner::foot::FootPhase;
use hexapod_planner::modes::lost_foot::LOST_AFTER_TICKS;
use hexapod_planner::{Command, Mode, Warnings};
use hexapod_sim::Scenario;

const DT: f64 = 0.01;
/// Leg 1 (right front? the leg numbering of the vehicle file): the foot the ground fails under.
const LEG: usize = 0;

fn configs() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/scenarios")
}

/// The drive of both tests: forward at full stick.
const FORWARD: [f64; 3] = [0.0, 1.0, 0.0];

/// A moment of the drive on flat ground when all six feet are down and stay down for a while:
/// its tick and leg 1's world XY then. The terrain of the tests is the same up to that tick (a
/// covered pit is flat ground until it opens), so the drive reaches the same moment.
fn six_down() -> (u64, [f64; 2]) {
    let mut cl = stood(&flat_scenario());
    let mut ticks = Vec::new();
    run(
        &mut cl,
        &Command::new(Mode::DualTripod, FORWARD),
        1500,
        &mut ticks,
    );
    let all = |t: &Tick| t.truth.contact.iter().all(|&c| c);
    for k in 300..ticks.len() - 10 {
        if ticks[k..k + 10].iter().all(all) {
            let p = ticks[k].truth.feet_world_m[LEG];
            eprintln!(
                "six down from sim tick {} ({} ticks)",
                ticks[k].truth.tick,
                ticks[k..].iter().take_while(|t| all(t)).count()
            );
            return (ticks[k].truth.tick, [p.x, p.y]);
        }
    }
    panic!("never six feet down for 10 ticks");
}

fn flat_scenario() -> String {
    "name = \"flat\"\nvehicle = \"../vehicles/osu-hexapod.toml\"\n".to_owned()
}

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml_str(text, "lost-foot test", &configs()).unwrap()
}

/// A loop that ran N and I on `text`'s terrain.
fn stood(text: &str) -> ClosedLoop {
    let mut cl = ClosedLoop::new(scenario(text), DT);
    sequence(&mut cl, Mode::Normalize, 60_000).unwrap();
    sequence(&mut cl, Mode::TripodInitialize, 10_000).unwrap();
    cl
}

/// Steps `n` ticks under `command`, each upright and on at least three loaded feet.
fn run(cl: &mut ClosedLoop, command: &Command, n: usize, ticks: &mut Vec<Tick>) {
    for _ in 0..n {
        let t = cl.step(command);
        assert!(!t.truth.tipped_over, "tipped over at tick {}", t.plan.tick);
        let loaded = t.truth.contact.iter().filter(|&&c| c).count();
        assert!(loaded >= 3, "tick {}: {loaded} loaded feet", t.plan.tick);
        ticks.push(t);
    }
}

/// The scenario with a pit of `depth_m` and half-width `half_m` under leg 1 that opens while
/// all six feet are down; and the sim tick it opens at.
fn pit_opening(depth_m: f64, half_m: f64) -> (String, u64) {
    let (tick, [x, y]) = six_down();
    let open = tick + 2;
    (
        format!(
            "{}[[terrain.ditches]]\nx_m = [{}, {}]\ny_m = [{}, {}]\ndepth_m = {depth_m}\nopens_at_s = {}\n",
            flat_scenario(),
            x - half_m,
            x + half_m,
            y - half_m,
            y + half_m,
            open as f64 * DT
        ),
        open,
    )
}

/// Drives forward on `text` until `ticks_after` ticks after sim tick `open`.
fn drive_past(text: &str, open: u64, ticks_after: u64) -> (ClosedLoop, Vec<Tick>) {
    let mut cl = stood(text);
    let n = (open + ticks_after - cl.sim_state().tick) as usize;
    let mut ticks = Vec::new();
    run(
        &mut cl,
        &Command::new(Mode::DualTripod, FORWARD),
        n,
        &mut ticks,
    );
    (cl, ticks)
}

#[test]
fn a_foot_whose_ground_gives_way_is_found_again_and_walking_resumes() {
    let (text, open) = pit_opening(0.03, 0.03);
    let (cl, ticks) = drive_past(&text, open, 1000);
    let at = |k: u64| ticks.iter().position(|t| t.truth.tick == k).unwrap();
    // The foot hung in the air when the ground went...
    let gone = at(open);
    assert!(!ticks[gone].truth.contact[LEG], "leg 1 kept its ground");
    // ...and the planner flagged it within a tick or two of the feedback.
    let flagged = ticks
        .iter()
        .position(|t| t.plan.warnings.has(Warnings::lost_foot(LEG)))
        .expect("no LOST FOOT 1");
    assert!(flagged > gone, "flagged before the ground went");
    assert!(
        flagged - gone <= usize::from(LOST_AFTER_TICKS) + 1,
        "LOST FOOT {} ticks after the ground went",
        flagged - gone
    );
    assert!(
        Warnings(ticks[flagged].plan.warnings.0)
            .texts()
            .contains(&"LOST FOOT 1".to_owned())
    );
    // While it is searched for, the body stands still; on its last tick the foot is support
    // again, on the bottom of the pit.
    let found = flagged
        + ticks[flagged..]
            .iter()
            .position(|t| !t.plan.warnings.has(Warnings::lost_foot(LEG)))
            .expect("leg 1 never found again")
        - 1;
    for t in &ticks[flagged..=found] {
        assert_eq!(t.plan.body.linear_m_s.xy().norm(), 0.0, "body moved");
    }
    let back = &ticks[found];
    assert_eq!(back.plan.feet[LEG].phase, FootPhase::Support);
    assert!(back.truth.contact[LEG], "support without contact");
    let z = back.truth.feet_world_m[LEG].z;
    assert!((z + 0.03).abs() < 0.005, "leg 1 on the pit's bottom: z {z}");
    assert_eq!(ticks.last().unwrap().plan.lost_foot_count, 1);
    // Walking resumes: over the rest of the drive the body covers most of what was asked.
    let from = ticks[found].truth.pose.position_world_m;
    let to = ticks.last().unwrap().truth.pose.position_world_m;
    let asked = cl.planner().vehicle().config().joystick.tripod_linear_m_s
        * (ticks.len() - found) as f64
        * DT;
    assert!(
        to.x - from.x > 0.8 * asked,
        "walked {} m of {asked}",
        to.x - from.x
    );
}

#[test]
fn with_no_ground_in_reach_the_foot_is_placed_at_a_second_foothold() {
    let (text, open) = pit_opening(1.0, 0.04);
    let (_, ticks) = drive_past(&text, open, 1500);
    assert!(
        ticks
            .iter()
            .any(|t| t.plan.warnings.has(Warnings::no_ground(LEG))),
        "the search reached the bottom of the reach: NO GROUND 1"
    );
    let found = ticks
        .iter()
        .rposition(|t| t.plan.warnings.has(Warnings::lost_foot(LEG)))
        .expect("no LOST FOOT 1");
    assert!(found + 1 < ticks.len(), "still searching");
    let t = &ticks[found];
    assert_eq!(t.plan.feet[LEG].phase, FootPhase::Support);
    assert!(t.truth.contact[LEG], "support without contact");
    let lost_at = ticks.iter().position(|t| t.truth.tick == open).unwrap();
    let p = t.truth.feet_world_m[LEG];
    let q = ticks[lost_at].truth.feet_world_m[LEG];
    assert!(
        (p.xy() - q.xy()).norm() > 0.04,
        "placed beside the pit: ({}, {}) against ({}, {})",
        p.x,
        p.y,
        q.x,
        q.y
    );
    assert!(p.z.abs() < 0.01, "on the ground: z {}", p.z);
}

#[test]
fn with_no_ground_at_either_foothold_the_foot_rejoins_its_tripod_and_walking_resumes() {
    let (text, open) = pit_opening(1.0, 0.12);
    let (_, ticks) = drive_past(&text, open, 1500);
    let last_lost = ticks
        .iter()
        .rposition(|t| t.plan.warnings.has(Warnings::lost_foot(LEG)))
        .expect("no LOST FOOT 1");
    let first_lost = ticks
        .iter()
        .position(|t| t.plan.warnings.has(Warnings::lost_foot(LEG)))
        .unwrap();
    let no_ground = ticks[first_lost..=last_lost]
        .iter()
        .filter(|t| t.plan.warnings.has(Warnings::no_ground(LEG)))
        .count();
    assert!(
        no_ground >= 2,
        "both searches reach the bottom ({no_ground})"
    );
    // Given up: a transfer foot again, and the body moves on five feet.
    let after = &ticks[last_lost + 1];
    assert_eq!(after.plan.feet[LEG].phase, FootPhase::Transfer);
    assert!(!after.truth.contact[LEG]);
    assert_eq!(
        after.plan.lost_foot_count, 1,
        "one loss, not one per search"
    );
    let moved = ticks[last_lost + 1..]
        .iter()
        .any(|t| t.plan.body.linear_m_s.x > 0.0);
    assert!(moved, "walking resumed");
}
