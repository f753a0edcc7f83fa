//! Rough ground in Dual Tripod at full stick (default gait): flights of steps one, two and three
//! step heights up and three down, the README's ditch scenario and a narrow deep ditch (OSU Hexapod), and a
//! ditch too deep for any foot (ASV) are crossed without a tip. A swing that meets a riser is
//! stopped at its face, feels the push and rises over it (the elevator reflex); a foot that
//! hovers while the body sinks is not carried into the ground; a foot that finds no ground
//! searches beside it (the searching reflex). On an incline steeper than its legs can stand
//! level on, the PhantomX tilts its body toward the ground as far as its reach needs.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::Path;

use hexapod_closed_loop::ClosedLoop;
use hexapod_closed_loop::gait_bench::{Design, DriveReport, Suite, run_drive, sequence};
use hexapod_planner::{Command, Mode, Warnings};
use hexapod_sim::Scenario;
use hexapod_vehicle::{GaitProfile, LegId};

const DT: f64 = 0.01;

fn scenarios_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/scenarios")
}

fn stood(scenario: Scenario) -> ClosedLoop {
    let mut cl = ClosedLoop::new(scenario, DT);
    sequence(&mut cl, Mode::Normalize, 60_000).unwrap();
    sequence(&mut cl, Mode::TripodInitialize, 10_000).unwrap();
    cl
}

/// What a drive did.
#[derive(Debug, Default)]
struct Drive {
    /// Forward travel of the body, m.
    travel_m: f64,
    /// The vehicle tipped.
    tipped: bool,
    /// Ticks a swinging foot was held at a face of the ground.
    face_ticks: u64,
    /// The planner said `TIPPED`.
    tipped_warning: bool,
    /// Lowest the body's true height above the ground under its origin went, m.
    min_clearance_m: f64,
}

/// Drives straight forward at full stick until the body is `past_m` ahead of where it stood,
/// the vehicle tips, or the stick has asked for `past_m / min_travel_ratio`.
fn forward(mut cl: ClosedLoop, past_m: f64, min_travel_ratio: f64) -> Drive {
    let speed = cl.planner().vehicle().config().joystick.tripod_linear_m_s;
    let start = cl.simulator().truth(cl.sim_state()).pose.position_world_m;
    let mut d = Drive {
        min_clearance_m: f64::INFINITY,
        ..Drive::default()
    };
    let command = Command::new(Mode::DualTripod, [0.0, 1.0, 0.0]);
    let ticks = (past_m / min_travel_ratio / speed / DT).ceil() as u64;
    for _ in 0..ticks {
        let t = cl.step(&command);
        let face = cl.sim_state().face_push_n.iter().any(|f| f.norm() > 0.0);
        d.face_ticks += u64::from(face);
        d.tipped_warning |= t.plan.warnings.has(Warnings::TIPPED);
        let p = t.truth.pose.position_world_m;
        let ground = cl.simulator().terrain().height_m(p.x, p.y);
        d.min_clearance_m = d.min_clearance_m.min(p.z - ground);
        d.travel_m = p.x - start.x;
        if t.truth.tipped_over {
            d.tipped = true;
            break;
        }
        if d.travel_m >= past_m {
            break;
        }
    }
    d
}

/// A flight of `count` steps of `rise_m`, up or down (treads 0.5 m), the first edge 1 m ahead.
fn flight(rise_m: f64, count: usize, down: bool) -> Scenario {
    let mut text = String::from("name = \"steps\"\nvehicle = \"../vehicles/osu-hexapod.toml\"\n");
    for k in 0..count {
        // Platforms combine by their highest: step k covers from its edge onward (up), or from
        // behind the start to its edge (down).
        let edge = 1.0 + 0.5 * k as f64;
        let (x, height) = if down {
            ([-50.0, edge], rise_m * (count - k) as f64)
        } else {
            ([edge, 50.0], rise_m * (k + 1) as f64)
        };
        text += &format!(
            "[[terrain.platforms]]\nx_m = [{}, {}]\ny_m = [-50.0, 50.0]\nheight_m = {height}\n",
            x[0], x[1]
        );
    }
    Scenario::from_toml_str(&text, "steps", &scenarios_dir()).unwrap()
}

/// Where the rear feet have left an obstacle whose far edge is `x_m` ahead (they stand about
/// 0.6 m behind the body's origin).
fn rear_feet_past(cl: &ClosedLoop, x_m: f64) -> f64 {
    let rear = LegId::ALL
        .iter()
        .map(|&l| cl.planner().vehicle().reach(l).centre_xy_m.x)
        .fold(f64::INFINITY, f64::min);
    x_m - rear + cl.planner().vehicle().config().geometry.reach_radius_m
}

/// Drives `scenario` forward until every foot is past `far_edge_m`, at 70 % of the stick or
/// better, and asserts that it got there without a tip.
fn crosses(scenario: Scenario, far_edge_m: f64) -> Drive {
    let cl = stood(scenario);
    let past = rear_feet_past(&cl, far_edge_m);
    let d = forward(cl, past, 0.7);
    assert!(!d.tipped && !d.tipped_warning, "{d:?}");
    assert!(d.travel_m >= past, "past {past} m: {d:?}");
    d
}

#[test]
fn flights_of_steps_one_two_and_three_step_heights_high_are_climbed_without_a_tip() {
    for rise_m in [0.0508, 0.1016, 0.1524] {
        // Past the last riser (2 m ahead) with every foot.
        let d = crosses(flight(rise_m, 3, false), 2.0);
        assert!(
            d.face_ticks > 0,
            "rise {rise_m}: a swing met a riser: {d:?}"
        );
    }
}

#[test]
fn a_flight_of_steps_three_step_heights_down_is_walked_down_without_a_tip() {
    // Astride it the feet span 45 cm of height: the lowest tread is reached only at the
    // bottom of a leg's reach, where a foot that touches is down though it cannot press on.
    crosses(flight(0.1524, 3, true), 2.0);
}

#[test]
fn the_readmes_ditch_is_crossed_at_full_stick() {
    // The ditch is 1-1.25 m ahead.
    crosses(
        Scenario::load(scenarios_dir().join("ditch.toml")).unwrap(),
        1.25,
    );
}

#[test]
fn a_narrow_deep_ditch_is_crossed_and_the_body_never_sinks_into_it() {
    // 12 cm wide, 20 cm deep: inside the leg's vertical reach.
    let text = "name = \"narrow ditch\"\nvehicle = \"../vehicles/osu-hexapod.toml\"\n[[terrain.ditches]]\nx_m = [1.0, 1.12]\ny_m = [-5.0, 5.0]\ndepth_m = 0.2\n";
    let scenario = Scenario::from_toml_str(text, "narrow ditch", &scenarios_dir()).unwrap();
    let height = scenario
        .simulator
        .vehicle()
        .config()
        .geometry
        .normalized_body_height_m;
    let d = crosses(scenario, 1.12);
    // The body keeps well above the ground it walks on.
    assert!(d.min_clearance_m > 0.8 * height, "{d:?}");
}

#[test]
fn a_foot_that_finds_no_ground_in_a_ditch_searches_nearby_and_the_asv_crosses() {
    // 18 cm wide and 2 m deep: below the ASV's reach, even with the body lowered. A foot
    // placed over it finds no ground, rises, and tries forward, back and inward until it
    // stands beside the ditch.
    let text = "name = \"asv ditch\"\nvehicle = \"../vehicles/asv.toml\"\n[[terrain.ditches]]\nx_m = [3.0, 3.18]\ny_m = [-20.0, 20.0]\ndepth_m = 2.0\n";
    crosses(
        Scenario::from_toml_str(text, "asv ditch", &scenarios_dir()).unwrap(),
        3.18,
    );
}

#[test]
fn the_phantomx_stands_up_on_15_deg_with_its_body_tilted_and_walks_up_without_a_slip() {
    // Its legs reach 5 cm vertically over a stance 33 cm long: level on 15 deg, the uphill feet
    // stand above their reach, and lifting a tripod from there tipped it in Normalize Body.
    let slope_rad = 15f64.to_radians();
    let text = format!(
        "name = \"incline\"\nvehicle = \"../vehicles/phantomx.toml\"\n[terrain.base]\nkind = \"incline\"\nslope_rad = {slope_rad}\nuphill_heading_rad = 0.0\n"
    );
    let mut cl = stood(Scenario::from_toml_str(&text, "incline", &scenarios_dir()).unwrap());
    let g = cl.planner().vehicle().config().geometry.clone();
    let command = Command::new(Mode::DualTripod, [0.0, 1.0, 0.0]);
    let start = cl.simulator().truth(cl.sim_state()).pose.position_world_m;
    let mut slips = 0;
    for _ in 0..3000 {
        let t = cl.step(&command);
        assert!(!t.truth.tipped_over, "tipped");
        slips += t.truth.slipped.iter().filter(|&&s| s).count();
        // Nose up (negative pitch), short of the slope itself; every support foot in reach.
        let pitch = -t.truth.pose.pitch_rad;
        assert!(
            pitch > 5f64.to_radians() && pitch < slope_rad,
            "pitch {pitch}"
        );
        for f in t.plan.feet.iter().filter(|f| f.contact) {
            let z = f.desired_pos_body_m.z;
            assert!(
                z >= g.foot_z_min_m - 1e-3 && z <= g.foot_z_max_m + 1e-3,
                "z {z}"
            );
        }
    }
    let end = cl.simulator().truth(cl.sim_state()).pose.position_world_m;
    let speed = cl.planner().vehicle().config().joystick.tripod_linear_m_s;
    let along_slope_m = (end.x - start.x) / slope_rad.cos();
    assert!(along_slope_m > 0.7 * speed * 30.0, "{along_slope_m} m");
    assert_eq!(slips, 0);
}

/// The rough suite's drives that tipped while this round was built (`make gait-bench-rough`
/// runs them all): a foot lost on a tread that pressed on to the Dual Tripod's threshold down a
/// flight of steps; a swinging foot that rode onto a rock and zeroed its sensor on the rock; a
/// foot rocking on a riser's edge that the simulator's balance took for a fall; a body leaning
/// with a flight of steps that the simulator's tilt limit took for one.
#[test]
fn the_rough_suites_drives_that_tipped_stand() {
    for name in [
        "asv steps down 3x",
        "asv rocks 1.5x 1",
        "phantomx steps up 1x",
        "phantomx steps up 3x",
        "phantomx steps down 3x",
    ] {
        let r = rough_suite_drive(name);
        assert!(!r.tipped, "{name}: tipped");
    }
}

/// Runs the rough suite's drives `names` and asserts that each crossed without a tip, at
/// `min_travel_ratio` of the stick or better.
fn walk_without_a_tip<const N: usize>(names: [&str; N], min_travel_ratio: f64) {
    for name in names {
        let r = rough_suite_drive(name);
        assert!(!r.tipped, "{name}");
        assert!(
            r.travel_ratio.is_some_and(|t| t >= min_travel_ratio),
            "{name}: {:?}",
            r.travel_ratio
        );
    }
}

/// Runs the rough suite's drive `name` in the default profile.
fn rough_suite_drive(name: &str) -> DriveReport {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/gait-rough.toml");
    let (suite, base) = Suite::load(&path).unwrap();
    let drive = suite.scenario.iter().find(|d| d.name == name).unwrap();
    run_drive(
        drive,
        &base,
        suite.dt_s,
        GaitProfile::Governed,
        Design::default(),
    )
    .unwrap()
}

#[test]
fn the_phantomx_crosses_a_ditch_two_thirds_as_wide_as_its_reach_area_and_walks_down_two_steps() {
    // The ditch: 60 mm wide, 40 mm deep, below its reach even with the body down, and the
    // reach area 90 mm across. Only the far side of the place circle, behind where the foot
    // failed, stands on ground; the foot tries it once the body is as low as it comes.
    // The steps: 2.5 cm each, half its vertical reach. A foot over the lower tread hangs at the
    // bottom of its reach while the body waits on UNSTABLE; the body comes down to it, and it
    // is down once it touches there.
    walk_without_a_tip(["phantomx ditch 60 mm", "phantomx steps down 2x"], 0.7);
}

/// The PhantomX up flights of steps two and three step heights high (2.5 and 3.7 cm each, half
/// and three quarters of its vertical reach, on treads shorter than its stance: 14 and 20 deg).
/// Astride them, a front foot was held at a riser at the top of its reach while a rear one hung
/// at the bottom of its own, and the gait stood for 40 s (69 and 42 % of the stick): the body
/// now turns about its centre of gravity for both (the static margin unchanged), and a raised
/// swing counts at its height in the stance the body tilts to. A rear foot being placed in a
/// riser's corner, already as high as its reach lets, goes on down to the ground there.
#[test]
fn the_phantomx_climbs_flights_two_and_three_step_heights_high() {
    walk_without_a_tip(["phantomx steps up 2x", "phantomx steps up 3x"], 0.8);
}

/// Three step heights down in the rough suite (the OSU Hexapod's 15 cm on 0.5 m treads, the
/// ASV's 45 cm on 1.5 m), at 70 % of the stick or better. Past the first riser the front foot
/// finds no ground by the bottom of its reach. It went straight on to other footholds, and
/// the one it found was back on the upper tread, at the back of its reach, which the next
/// stride lifted at once: the ASV stood in SpecialSections (67 % of the stick). It now hangs
/// while the body comes down two step heights, and reaches the lower tread.
#[test]
fn the_osu_hexapod_and_the_asv_walk_down_three_step_heights() {
    walk_without_a_tip(["osu steps down 3x", "asv steps down 3x"], 0.7);
}

/// The PhantomX three step heights down (3.7 cm on 10 cm treads, three quarters of its vertical
/// reach): its feet span three treads, 7.5 cm of height, and its rear feet have no room for the
/// body to come down, so the body must turn toward the lower treads. Its front foot now hangs
/// over its first foothold while the body turns, also in a SpecialSection, where it went
/// straight back to the upper tread and stepped back and forth for a minute (22 % of the stick
/// at the start of this round).
#[test]
fn the_phantomx_walks_down_three_step_heights() {
    walk_without_a_tip(["phantomx steps down 3x"], 0.7);
}
