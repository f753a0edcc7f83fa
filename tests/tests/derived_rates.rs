//! A vehicle file may ask for its Dual Tripod rates and full stick derived from its legs
//! (`[gait] full_stick = "derived"`, `hexapod_vehicle::walk_limits`) instead of listing them.
//! The PhantomX kit with its servos' unloaded speed (5 rad/s) then walks at 80 mm/s and turns at
//! 0.3 rad/s or more in the default profile, its seed profile keeps the listed rates, and the
//! governor never holds a fast foot short of its switch circle, where it would wait for the
//! hovering tripod for good (an arc at the full stick walks on).
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::{Path, PathBuf};

use hexapod_closed_loop::gait_bench::{DriveReport, run_drive_on, sequence};
use hexapod_closed_loop::{ClosedLoop, servo_speed};
use hexapod_planner::{Command, Mode};
use hexapod_sim::Scenario;
use hexapod_vehicle::{GaitProfile, Vehicle, VehicleConfig, bundled_vehicles_dir};

const DT: f64 = 0.01;

/// The bundled PhantomX file with its joints at 5 rad/s and its rates derived, a transfer
/// using 0.55 of them and the governor keeping 0.15 s in reserve.
fn derived_phantomx(tag: &str) -> PathBuf {
    derived_phantomx_with(tag, 0.55, 0.15)
}

/// As [`derived_phantomx`], with `share` and `reserve_s`.
fn derived_phantomx_with(tag: &str, share: f64, reserve_s: f64) -> PathBuf {
    derived_phantomx_led(tag, share, reserve_s, 0.0)
}

/// As [`derived_phantomx_with`], its feet's rates led by `lead_s` (`[gait] drive_lead_s`).
fn derived_phantomx_led(tag: &str, share: f64, reserve_s: f64, lead_s: f64) -> PathBuf {
    let text = servo_speed::phantomx_toml(share, reserve_s, lead_s).unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("derived-rates-{tag}"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("phantomx-derived.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn stood(vehicle: &Path) -> ClosedLoop {
    let text = format!(
        "name = \"flat\"\nvehicle = {:?}\n",
        vehicle.display().to_string()
    );
    let scenario = Scenario::from_toml_str(&text, "derived rates", Path::new(".")).unwrap();
    let mut cl = ClosedLoop::new(scenario, DT);
    sequence(&mut cl, Mode::Normalize, 60_000).unwrap();
    sequence(&mut cl, Mode::TripodInitialize, 10_000).unwrap();
    cl
}

#[test]
fn the_full_stick_comes_from_the_servos_in_the_default_profile_only() {
    let path = derived_phantomx("stick");
    let derived = Vehicle::load(&path).unwrap();
    let j = &derived.config().joystick;
    assert!(j.tripod_linear_m_s >= 0.08, "{j:?}");
    assert!(j.tripod_angular_rad_s >= 0.3, "{j:?}");
    // The transfer rates are the servos' too, and faster than the listed (scaled) ones.
    let listed = VehicleConfig::load(&path).unwrap();
    assert!(
        derived.config().rates.dual_tripod_return_m_s > 4.0 * listed.rates.dual_tripod_return_m_s
    );
    // The seed profile walks at the listed rates.
    let mut seed = listed.clone();
    seed.gait.profile = GaitProfile::Seed;
    let seed = Vehicle::from_config(seed).unwrap();
    assert_eq!(seed.config().joystick, listed.joystick);
    assert_eq!(seed.config().rates, listed.rates);
    // Slower joints, a slower full stick.
    let mut slow = listed;
    slow.leg = match slow.leg {
        hexapod_vehicle::config::LegConfig::Arthropod(mut a) => {
            a.joint_rate_limit = [2.5; 3];
            hexapod_vehicle::config::LegConfig::Arthropod(a)
        }
        other => other,
    };
    let slow = Vehicle::from_config(slow).unwrap();
    assert!(slow.config().joystick.tripod_linear_m_s < 0.75 * j.tripod_linear_m_s);
}

/// A gait-bench drive of the vehicle file `path` in the default profile: `lines` of the drive
/// (its ground and stick) for `seconds`.
fn drive_on(path: &Path, lines: &str, seconds: f64) -> DriveReport {
    run_drive_on(path, lines, seconds, DT).unwrap()
}

/// Drives `axes` for `seconds`: the body's travel and turn, and the feet that slipped.
fn drive(cl: &mut ClosedLoop, axes: [f64; 3], seconds: f64) -> (f64, f64, usize) {
    let start = cl.simulator().truth(cl.sim_state()).pose;
    let command = Command::new(Mode::DualTripod, axes);
    let mut slipped = 0;
    for _ in 0..(seconds / DT).round() as u64 {
        let t = cl.step(&command);
        assert!(!t.truth.tipped_over, "{axes:?}: tipped");
        slipped += t.truth.slipped.iter().filter(|&&s| s).count();
    }
    let end = cl.simulator().truth(cl.sim_state()).pose;
    (
        (end.position_world_m - start.position_world_m).xy().norm(),
        end.yaw_rad - start.yaw_rad,
        slipped,
    )
}

#[test]
fn the_phantomx_at_its_servos_speed_walks_straight_turns_and_never_waits_on_an_arc() {
    let path = derived_phantomx("walk");
    let mut cl = stood(&path);
    let j = cl.planner().vehicle().config().joystick.clone();
    let (walked, _, slipped) = drive(&mut cl, [0.0, 1.0, 0.0], 20.0);
    println!("forward: {walked} m of {}", j.tripod_linear_m_s * 20.0);
    // As far as the stick asks, not more, and no foot slips: a foot that came down while its
    // drives still lagged its swing was dragged once anchored, and the body ran 6 % ahead.
    let asked = j.tripod_linear_m_s * 20.0;
    assert!(
        (walked - asked).abs() <= 0.03 * asked,
        "forward: walked {walked} m of {asked}"
    );
    assert_eq!(slipped, 0, "forward: slipped feet");
    let (_, turned, _) = drive(&mut cl, [0.0, 0.0, 1.0], 20.0);
    println!("turn: {turned} rad of {}", j.tripod_angular_rad_s * 20.0);
    assert!(
        turned >= 0.95 * j.tripod_angular_rad_s * 20.0,
        "turned {turned} rad"
    );
    // Forward with half twist: outer feet move faster than the full stick's straight line, the
    // governor slows the body, and the gait goes on (it once stopped here for good).
    let (moved, arc_turned, _) = drive(&mut cl, [0.0, 1.0, 0.5], 20.0);
    println!("arc: {moved} m, {arc_turned} rad");
    assert!(
        arc_turned >= 0.5 * 0.5 * j.tripod_angular_rad_s * 20.0,
        "arc: turned {arc_turned} rad, moved {moved} m"
    );
}

/// The seed's stick asks 1.4 times the full stick on a full diagonal, more with twist. A full
/// stick derived from the legs is what a support foot keeps up with, so the stick is held to
/// it in every direction: full forward and full twist pass, a full diagonal (and any corner)
/// moves its fastest foot at the full stick's speed, the way and the turning centre kept.
#[test]
fn a_full_stick_from_the_legs_asks_for_no_more_than_they_allow_in_any_direction() {
    let derived = Vehicle::load(derived_phantomx("envelope")).unwrap();
    let j = &derived.config().joystick;
    let envelope = j
        .tripod_envelope
        .expect("the derived full stick's envelope");
    let velocity = |axes| Command::new(Mode::DualTripod, axes).tripod_velocity(j);
    let forward = velocity([0.0, 1.0, 0.0]);
    assert_eq!(forward.u_m_s, j.tripod_linear_m_s);
    assert_eq!(velocity([0.0, 0.0, 1.0]).r_rad_s, j.tripod_angular_rad_s);
    for axes in [
        [1.0, 1.0, 0.0],
        [1.0, 1.0, 1.0],
        [-1.0, 1.0, -1.0],
        [0.0, 1.0, 1.0],
    ] {
        let v = velocity(axes);
        let fastest = envelope.fastest_foot_m_s(&v);
        assert!(
            (fastest - j.tripod_linear_m_s).abs() < 1e-12,
            "{axes:?}: {fastest} m/s"
        );
        // Every axis alike (each of these is full forward).
        let k = v.u_m_s / j.tripod_linear_m_s;
        assert!(k < 1.0, "{axes:?}");
        assert!((v.v_m_s + k * axes[0] * j.tripod_linear_m_s).abs() < 1e-12);
        assert!((v.r_rad_s - k * axes[2] * j.tripod_angular_rad_s).abs() < 1e-12);
    }
    // The listed rates keep the seed's stick, axis by axis.
    let listed = Vehicle::load(bundled_vehicles_dir().join("phantomx.toml")).unwrap();
    let j = &listed.config().joystick;
    assert!(j.tripod_envelope.is_none());
    let v = Command::new(Mode::DualTripod, [1.0, 1.0, 1.0]).tripod_velocity(j);
    assert_eq!(
        (v.u_m_s, v.v_m_s, v.r_rad_s),
        (
            j.tripod_linear_m_s,
            -j.tripod_linear_m_s,
            j.tripod_angular_rad_s
        )
    );
}

/// A random drive of `seed` followed without a tip, along 90 % of its path or more, and no joint
/// asked past its rate limit.
fn assert_follows_the_stick(seed: u64, r: &DriveReport) {
    assert!(!r.tipped, "seed {seed}");
    assert!(
        r.path_ratio.is_some_and(|p| p >= 0.9),
        "seed {seed}: {:?}",
        r.path_ratio
    );
    assert_eq!(
        r.rate_limited_ticks, 0,
        "seed {seed}: a joint past its limit"
    );
}

/// A random stick on flat ground (each axis redrawn every 3 s, five seeds of 120 s), at the
/// servos' speed: a transfer using 0.8 of what the joints allow (above it the servo's position
/// correction has too little left) and a reserve of 0.3 s give 87 mm/s and 0.35 rad/s at the
/// full stick, and the body follows 90 % of the stick's path or more on each drive, with no
/// joint asked to move faster than its limit, no tip, no run of SpecialSections and a support
/// foot lost no more than once in 10 s (a fast place-down pressed into the ground lifted the
/// body off the other tripod once every 1.3 s).
#[test]
fn the_phantomx_at_its_servos_speed_follows_a_random_stick() {
    let path = derived_phantomx_with("random", 0.8, 0.3);
    let vehicle = Vehicle::load(&path).unwrap();
    let j = &vehicle.config().joystick;
    assert!(j.tripod_linear_m_s >= 0.08, "{j:?}");
    assert!(j.tripod_angular_rad_s >= 0.3, "{j:?}");
    for seed in 1..=5 {
        let stick = format!("stick = {{ kind = \"random\", seed = {seed}, every_s = 3.0 }}");
        let r = drive_on(&path, &stick, 120.0);
        println!(
            "seed {seed}: path {:?}, SpecialSections {}, slips {}, LOST FOOT {}",
            r.path_ratio, r.special_sections, r.slipped_feet, r.lost_feet
        );
        assert_follows_the_stick(seed, &r);
        assert_eq!(r.special_sections_in_a_row, 0, "seed {seed}");
        assert!(r.lost_feet <= 12, "seed {seed}: {} feet lost", r.lost_feet);
    }
}

/// At its servos' speed the PhantomX crosses the rough suite's 60 mm ditch (two thirds of its
/// reach area) as the listed one does. It once stood before it for good: a foot of the tripod
/// that carried the body rose alone to search, hovered over its foothold, and waited for an
/// order to come down that only the other tripod, standing with room, could give, while the
/// governor held the body for the feet at their circles.
#[test]
fn the_phantomx_at_its_servos_speed_crosses_a_ditch_two_thirds_as_wide_as_its_reach_area() {
    let path = derived_phantomx_with("ditch", 0.8, 0.3);
    let r = drive_on(
        &path,
        "ground = { kind = \"ditch\", width_m = 0.06, depth_m = 0.04, at_m = 0.2 }\n\
         stick = { kind = \"constant\", axes = [0.0, 1.0, 0.0] }",
        150.0,
    );
    assert!(!r.tipped);
    assert!(
        r.travel_ratio.is_some_and(|t| t >= 0.9),
        "{:?}",
        r.travel_ratio
    );
    assert_eq!(r.rate_limited_ticks, 0);
}

/// Led by the simulated drives' lag (30 ms, `[gait] drive_lead_s`), the PhantomX at its servos'
/// speed slips less on a random stick (a third fewer slipped feet over three seeds when it was
/// written) and follows more of its path: its feet touch down nearer where they were planned,
/// and the servo drags the anchored foot less far. The lead never asks a joint past its share
/// of the limit.
#[test]
fn feet_led_by_their_drives_lag_slip_less_at_the_servos_speed() {
    let plain = derived_phantomx_led("unled", 0.8, 0.3, 0.0);
    let led = derived_phantomx_led("led", 0.8, 0.3, 0.03);
    let (mut slips_plain, mut slips_led) = (0, 0);
    let (mut path_plain, mut path_led) = (0.0, 0.0);
    for seed in 1..=3 {
        let stick = format!("stick = {{ kind = \"random\", seed = {seed}, every_s = 3.0 }}");
        let (p, l) = (
            drive_on(&plain, &stick, 120.0),
            drive_on(&led, &stick, 120.0),
        );
        println!(
            "seed {seed}: slips {} led {}, path {:?} led {:?}",
            p.slipped_feet, l.slipped_feet, p.path_ratio, l.path_ratio
        );
        assert_follows_the_stick(seed, &l);
        slips_plain += p.slipped_feet;
        slips_led += l.slipped_feet;
        path_plain += p.path_ratio.unwrap();
        path_led += l.path_ratio.unwrap();
    }
    assert!(
        slips_led * 4 <= slips_plain * 3,
        "led {slips_led} slipped feet, not led {slips_plain}"
    );
    assert!(
        path_led >= path_plain,
        "path led {path_led}, not led {path_plain}"
    );
}

/// The PhantomX at its servos' speed touches down a millimetre or two short of its plan (the
/// drives lag the swing's end), and is set down where it stands: straight, sideways and
/// turning at the full stick no foot slips (the servo once dragged each anchored foot the rest
/// of the way: 447 slipped feet in 30 s sideways, 180 turning). And a plan set down where it
/// stands has not moved: every tripod interchange lifts the tripod (the set-down read as a
/// step outward at the switch circle, ordered the tripod just put down up again, and put it
/// down at once: a quarter of the interchanges did nothing).
#[test]
fn the_phantomx_at_its_servos_speed_is_down_where_it_touched_and_every_interchange_is_a_step() {
    use hexapod_planner::foot::FootPhase;
    use hexapod_vehicle::Tripod;
    let path = derived_phantomx_led("touchdown", 0.8, 0.3, 0.03);
    let mut cl = stood(&path);
    for axes in [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]] {
        let command = Command::new(Mode::DualTripod, axes);
        let (mut slipped, mut lifts) = (0, 0);
        let mut airborne = [false; 2];
        let mut first = None;
        let mut last = 0;
        for _ in 0..(20.0 / DT).round() as u64 {
            let t = cl.step(&command);
            assert!(!t.truth.tipped_over, "{axes:?}: tipped");
            slipped += t.truth.slipped.iter().filter(|&&s| s).count();
            first.get_or_insert(t.plan.interchange_count);
            last = t.plan.interchange_count;
            for (k, tripod) in [Tripod::A, Tripod::B].into_iter().enumerate() {
                let up = tripod
                    .legs()
                    .iter()
                    .all(|l| t.plan.feet[l.index()].phase == FootPhase::Transfer);
                lifts += usize::from(up && !airborne[k]);
                airborne[k] = up;
            }
        }
        let interchanges = last - first.unwrap_or(last);
        println!("{axes:?}: {slipped} slipped feet, {interchanges} interchanges, {lifts} lifts");
        assert_eq!(slipped, 0, "{axes:?}: slipped feet");
        assert!(interchanges >= 20, "{axes:?}: {interchanges} interchanges");
        assert!(
            (interchanges as i64 - lifts as i64).abs() <= 1,
            "{axes:?}: {interchanges} interchanges, {lifts} lifts"
        );
    }
}
