//! The rough-ground pace (`[gait] rough_joint_rate_share`): the PhantomX at its servos' speed
//! slows its whole gait where the ground under its stance slopes or a swing meets something,
//! and walks at its full stick elsewhere. At its full speed it slipped feet on the rough suite's
//! 15 deg incline and tipped down its flight of three step heights; at its rough pace it does
//! neither (docs/decisions.md, "How near the edge the fast gait walks on rough ground").
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::{Path, PathBuf};

use hexapod_closed_loop::gait_bench::{DriveReport, run_drive_on, sequence};
use hexapod_closed_loop::{ClosedLoop, servo_speed};
use hexapod_planner::rough_ground::Rough;
use hexapod_planner::{Command, Mode};
use hexapod_sim::Scenario;
use hexapod_vehicle::Vehicle;

const DT: f64 = 0.01;

/// The rough pace's share of what the joints allow.
const ROUGH_SHARE: f64 = 0.36;

/// The PhantomX at its servos' speed (a share of 0.8, a reserve of 0.3 s, led by 30 ms) with
/// its rough-ground pace, written for `tag`.
fn phantomx(tag: &str) -> PathBuf {
    let fast = servo_speed::phantomx_toml(0.8, 0.3, 0.03).unwrap();
    let text = servo_speed::with_rough_pace(&fast, ROUGH_SHARE).unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("rough-pace-{tag}"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("phantomx-rough-pace.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Stood on ground rising `slope_deg` forward.
fn stood(vehicle: &Path, slope_deg: f64) -> ClosedLoop {
    let text = format!(
        "name = \"incline\"\nvehicle = {:?}\n[terrain.base]\nkind = \"incline\"\nslope_rad = {}\nuphill_heading_rad = 0.0\n",
        vehicle.display().to_string(),
        slope_deg.to_radians()
    );
    let scenario = Scenario::from_toml_str(&text, "rough pace", Path::new(".")).unwrap();
    let mut cl = ClosedLoop::new(scenario, DT);
    sequence(&mut cl, Mode::Normalize, 60_000).unwrap();
    sequence(&mut cl, Mode::TripodInitialize, 10_000).unwrap();
    cl
}

/// Full stick forward for `seconds`: the body's speed along the ground, m/s, and each tick's
/// rough ground and stick factor.
fn forward(cl: &mut ClosedLoop, seconds: f64) -> (f64, Vec<(Option<Rough>, f64)>) {
    let start = cl.simulator().truth(cl.sim_state()).pose.position_world_m;
    let command = Command::new(Mode::DualTripod, [0.0, 1.0, 0.0]);
    let ticks = (seconds / DT).round() as usize;
    let seen: Vec<_> = (0..ticks)
        .map(|_| {
            let t = cl.step(&command);
            assert!(!t.truth.tipped_over, "tipped");
            (t.plan.rough_ground, t.plan.speed_factor)
        })
        .collect();
    let end = cl.simulator().truth(cl.sim_state()).pose.position_world_m;
    ((end - start).norm() / seconds, seen)
}

#[test]
fn the_phantomx_at_its_servos_speed_walks_at_its_full_stick_on_the_flat_and_slower_up_an_incline() {
    let path = phantomx("pace");
    let vehicle = Vehicle::load(&path).unwrap();
    let rough = vehicle.on_rough_ground().expect("a rough-ground pace");
    let full = vehicle.config().joystick.tripod_linear_m_s;
    let slow = rough.config().joystick.tripod_linear_m_s;
    println!("full stick {full} m/s, on rough ground {slow} m/s");
    assert!(full >= 0.08 && slow < 0.6 * full, "{full} {slow} m/s");
    // Every transfer rate slows by the shares' ratio.
    let ratio = ROUGH_SHARE / vehicle.config().gait.joint_rate_share;
    let (a, b) = (&vehicle.config().rates, &rough.config().rates);
    assert!((b.dual_tripod_lift_m_s / a.dual_tripod_lift_m_s - ratio).abs() < 1e-12);
    assert!((b.dual_tripod_return_m_s / a.dual_tripod_return_m_s - ratio).abs() < 1e-12);

    let (speed, seen) = forward(&mut stood(&path, 0.0), 10.0);
    assert!(seen.iter().all(|(r, _)| r.is_none()), "rough on the flat");
    assert!(speed >= 0.9 * full, "{speed} m/s on the flat");

    let (speed, seen) = forward(&mut stood(&path, 10.0), 10.0);
    for (rough, factor) in &seen {
        let Some(Rough::Slope(s)) = rough else {
            panic!("not rough on 10 deg: {rough:?}");
        };
        assert!((s.to_degrees() - 10.0).abs() < 2.0, "{s} rad");
        // The console's LIMITED: the stick held back to the rough pace (or further).
        assert!(*factor <= slow / full + 1e-12, "{factor}");
    }
    assert!(
        speed > 0.7 * slow && speed < 1.1 * slow,
        "{speed} m/s on 10 deg"
    );
}

/// A drive of the rough suite (`configs/gait-rough.toml`) on `path`.
fn drive(path: &Path, lines: &str, seconds: f64) -> DriveReport {
    run_drive_on(path, lines, seconds, DT).unwrap()
}

#[test]
fn at_its_rough_pace_the_phantomx_at_its_servos_speed_slips_no_foot_on_the_15_deg_incline() {
    let r = drive(
        &phantomx("incline"),
        "ground = { kind = \"incline\", slope_deg = 15.0, uphill_deg = 0.0 }\n\
         stick = { kind = \"random\", seed = 115, every_s = 10.0 }",
        120.0,
    );
    assert!(!r.tipped);
    assert_eq!(r.slipped_feet, 0);
    assert_eq!(r.rate_limited_ticks, 0);
}

#[test]
fn at_its_rough_pace_the_phantomx_at_its_servos_speed_walks_down_three_step_heights_without_a_tip()
{
    let r = drive(
        &phantomx("steps"),
        "ground = { kind = \"steps\", rise_m = 0.037242, run_m = 0.1, count = 3, at_m = 0.2, down = true }\n\
         stick = { kind = \"constant\", axes = [0.0, 1.0, 0.0] }",
        150.0,
    );
    assert!(!r.tipped);
    assert!(
        r.travel_ratio.is_some_and(|t| t >= 0.7),
        "{:?}",
        r.travel_ratio
    );
}
