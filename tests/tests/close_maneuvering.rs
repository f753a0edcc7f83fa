//! Close Maneuvering acceptance in closed loop on the simulator, both vehicle files: Normalize
//! Body and Tripod Initialize from an arbitrary pose, straight walks in eight directions, turning
//! in place and on an arc, a sudden reversal, and ten minutes of random joystick.
//! Everything is judged from the simulator's truth, not from the plan.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::sync::OnceLock;

use hexapod_closed_loop::{ClosedLoop, Tick};
use hexapod_planner::foot::FootPhase;
use hexapod_planner::{Command, Mode, Planner};
use hexapod_sim::Scenario;
use hexapod_vehicle::{
    GaitProfile, LEG_COUNT, LegId, LegKinematics, Tripod, Vehicle, bundled_vehicles_dir,
};
use nalgebra::{Point2, Vector2};

const DT: f64 = 0.01;
const VEHICLES: [&str; 3] = ["osu-hexapod.toml", "asv.toml", "phantomx.toml"];
const IN: f64 = 0.0254;

/// A standing pose that is not normalized: tilted, low, feet scattered in their reach areas.
fn arbitrary_scenario(file: &str) -> Scenario {
    let v = Vehicle::load(bundled_vehicles_dir().join(file)).unwrap();
    let g = &v.config().geometry;
    let offsets = [
        (0.45, 0.2),
        (-0.3, -0.4),
        (0.1, 0.5),
        (-0.5, 0.1),
        (0.35, -0.35),
        (-0.2, 0.45),
    ];
    let feet: Vec<String> = LegId::ALL
        .iter()
        .map(|&leg| {
            let c = v.reach(leg).centre_xy_m;
            let (dx, dy) = offsets[leg.index()];
            format!(
                "[{}, {}, {}]",
                c.x + dx * g.reach_radius_m,
                c.y + dy * g.reach_radius_m,
                -0.9 * g.normalized_body_height_m
            )
        })
        .collect();
    let text = format!(
        "vehicle = \"{}\"\n[initial]\npitch_rad = 0.05\nroll_rad = -0.035\nheight_m = {}\nfoot_pos_body_m = [{}]\n",
        bundled_vehicles_dir().join(file).display(),
        0.9 * g.normalized_body_height_m,
        feet.join(", ")
    );
    Scenario::from_toml_str(&text, file, std::path::Path::new(".")).unwrap()
}

/// Runs `mode` until the sequence returns to Halt (or `max_ticks`); returns the ticks taken.
fn run_sequence(cl: &mut ClosedLoop, mode: Mode, max_ticks: usize) -> usize {
    for t in 0..max_ticks {
        let tick = cl.step(&Command {
            mode,
            axes: [0.0; 3],
            ..Command::HALT
        });
        assert!(!tick.truth.tipped_over, "{mode:?}: tipped at tick {t}");
        if t > 0 && tick.plan.mode == Mode::Halt {
            return t;
        }
    }
    panic!("{mode:?} did not finish in {max_ticks} ticks");
}

/// Measured (sim joint) feet in the body frame.
fn feet_body(cl: &ClosedLoop) -> [nalgebra::Point3<f64>; LEG_COUNT] {
    cl.simulator().feet_body(cl.sim_state())
}

/// Both vehicles normalized and tripod-initialized from the arbitrary pose, computed once.
fn initialized() -> &'static Vec<(String, ClosedLoop)> {
    static LOOPS: OnceLock<Vec<(String, ClosedLoop)>> = OnceLock::new();
    LOOPS.get_or_init(|| initialize(None))
}

/// The same with the seed's gait profile.
fn initialized_seed() -> &'static Vec<(String, ClosedLoop)> {
    static LOOPS: OnceLock<Vec<(String, ClosedLoop)>> = OnceLock::new();
    LOOPS.get_or_init(|| initialize(Some(GaitProfile::Seed)))
}

fn initialize(profile: Option<GaitProfile>) -> Vec<(String, ClosedLoop)> {
    VEHICLES
        .iter()
        .map(|&file| {
            let scenario = arbitrary_scenario(file);
            let mut config = scenario.simulator.vehicle().config().clone();
            if let Some(p) = profile {
                config.gait.profile = p;
            }
            let planner = Planner::new(Vehicle::from_config(config).unwrap());
            let mut cl = ClosedLoop::with_planner(scenario, planner, DT);
            run_sequence(&mut cl, Mode::Normalize, 30_000);
            run_sequence(&mut cl, Mode::TripodInitialize, 5_000);
            (file.to_owned(), cl)
        })
        .collect()
}

#[test]
fn normalize_then_initialize_reach_the_normalized_tripod_stance() {
    for (file, cl) in initialized() {
        let v = cl.simulator().vehicle();
        let cfg = v.config();
        let feet = feet_body(cl);
        for leg in LegId::ALL {
            let p = feet[leg.index()];
            let off = (Vector2::new(p.x, p.y) - v.reach(leg).centre_xy_m.coords).norm();
            assert!(
                off <= cfg.rates.arrival_tolerance_m,
                "{file} {leg}: {off} m from equilibrium XY"
            );
        }
        let truth = cl.simulator().truth(cl.sim_state());
        assert_eq!(
            truth.contact,
            [true, false, false, true, true, false],
            "{file}: tripod A down, B up"
        );
        for leg in Tripod::B.legs() {
            assert!(
                feet[leg.index()].z
                    >= cfg.geometry.transfer_height_m - cfg.rates.arrival_tolerance_m
            );
        }
        // Body height as the seed measures it (mean depth of the support feet below the body)...
        let depth = -Tripod::A
            .legs()
            .iter()
            .map(|l| feet[l.index()].z)
            .sum::<f64>()
            / 3.0;
        assert!(
            (depth - 18.0 * IN * cfg.geometry.normalized_body_height_m / 0.4572).abs()
                <= cfg.normalize.height_tolerance_m,
            "{file}: depth {depth}"
        );
        // ...and the true height above the ground, which is less by the feet's compression.
        let compression = v.weight_n() / (3.0 * cl.simulator().params().foot_stiffness_n_per_m);
        let height = truth.pose.position_world_m.z;
        assert!(
            (height + compression - depth).abs() < 0.003,
            "{file}: height {height}, compression {compression}"
        );
        assert!(
            truth.pose.roll_rad.abs() < 2f64.to_radians()
                && truth.pose.pitch_rad.abs() < 2f64.to_radians(),
            "{file}: not level"
        );
    }
}

/// Walks for `ticks` under a constant command; returns the ticks.
fn walk(cl: &mut ClosedLoop, axes: [f64; 3], ticks: usize) -> Vec<Tick> {
    (0..ticks)
        .map(|_| {
            cl.step(&Command {
                mode: Mode::DualTripod,
                axes,
                ..Command::HALT
            })
        })
        .collect()
}

#[test]
fn full_stick_in_eight_directions_walks_the_commanded_distance_without_special_sections() {
    for (file, base) in initialized() {
        let speed = base
            .simulator()
            .vehicle()
            .config()
            .joystick
            .tripod_linear_m_s;
        for k in 0..8 {
            // A joystick's circular gate: full stick is a unit deflection in every direction.
            let angle = k as f64 * std::f64::consts::FRAC_PI_4;
            let (lateral, fore) = (-(angle.sin()), angle.cos()); // + lateral = right = -Y
            let mut cl = base.clone();
            let start = cl.simulator().truth(cl.sim_state()).pose;
            let ticks = walk(&mut cl, [lateral, fore, 0.0], 6000);
            let end = ticks.last().unwrap().truth.pose;
            assert!(
                ticks.iter().all(|t| !t.truth.tipped_over),
                "{file} {k}: tipped"
            );
            assert_eq!(
                ticks.last().unwrap().plan.special_count,
                0,
                "{file} direction {k}: SpecialSection"
            );
            let moved = (end.position_world_m - start.position_world_m).xy();
            let want = Vector2::new(angle.cos(), angle.sin()) * speed * 60.0;
            let err = (moved - want).norm() / want.norm();
            assert!(
                err < 0.05,
                "{file} direction {k}: moved {moved:?}, commanded {want:?} ({:.1} %)",
                err * 100.0
            );
        }
    }
}

/// The stride of a support foot per cycle: how far it travels in the body frame between its
/// touchdown and its lift-off, against the seed's theoretical 1.56 R_A (a foot placed at the
/// front edge and lifted at the switch circle behind). The touchdown comes later than the
/// foothold because the foot descends while tracking its ground point.
#[test]
fn stride_per_cycle_walking_straight() {
    for (file, base) in initialized() {
        let ra = base.simulator().vehicle().config().geometry.reach_radius_m;
        let mut cl = base.clone();
        let ticks = walk(&mut cl, [0.0, 1.0, 0.0], 6000);
        let mut strides = Vec::new();
        let mut touchdown: [Option<nalgebra::Point3<f64>>; LEG_COUNT] = [None; LEG_COUNT];
        for w in ticks.windows(2) {
            for (i, down) in touchdown.iter_mut().enumerate() {
                let (a, b) = (&w[0].plan.feet[i], &w[1].plan.feet[i]);
                if a.phase == FootPhase::Transfer && b.phase == FootPhase::Support {
                    *down = Some(b.desired_pos_body_m);
                }
                if a.phase == FootPhase::Support
                    && b.phase == FootPhase::Transfer
                    && let Some(t) = down.take()
                {
                    strides.push((a.desired_pos_body_m - t).xy().norm() / ra);
                }
            }
        }
        assert!(strides.len() >= 6, "{file}: {} strides", strides.len());
        let mean = strides.iter().sum::<f64>() / strides.len() as f64;
        println!(
            "{file}: stride per cycle {mean:.3} R_A (theory 1.56 R_A) over {} support phases",
            strides.len()
        );
        assert!(mean > 1.0 && mean <= 1.56 + 0.02, "{file}: {mean}");
    }
}

/// Least-squares circle through points: centre and radius.
fn fit_circle(points: &[Point2<f64>]) -> (Point2<f64>, f64) {
    // Solve x^2 + y^2 + D x + E y + F = 0.
    let mut a = nalgebra::Matrix3::zeros();
    let mut b = nalgebra::Vector3::zeros();
    for p in points {
        let row = nalgebra::Vector3::new(p.x, p.y, 1.0);
        a += row * row.transpose();
        b += row * -(p.x * p.x + p.y * p.y);
    }
    let s = a.lu().solve(&b).unwrap();
    let c = Point2::new(-s.x / 2.0, -s.y / 2.0);
    (c, (c.coords.norm_squared() - s.z).sqrt())
}

/// Heading turned and the path of the body origin over a walk.
fn turn_and_path(
    cl: &mut ClosedLoop,
    axes: [f64; 3],
    ticks: usize,
) -> (f64, f64, Vec<Point2<f64>>, Vec<Tick>) {
    let start = cl.simulator().truth(cl.sim_state()).pose;
    let odo0 = cl.planner().state().odometry().yaw_rad;
    let ticks = walk(cl, axes, ticks);
    let last = ticks.last().unwrap();
    let path = ticks
        .iter()
        .map(|t| Point2::from((t.truth.pose.position_world_m - start.position_world_m).xy()))
        .collect();
    (
        last.truth.pose.yaw_rad - start.yaw_rad,
        last.plan.odometry.yaw_rad - odo0,
        path,
        ticks,
    )
}

/// At a twist the gait sustains, turning in place and walking an arc match the joystick command:
/// heading change and turning centre within 5 %.
#[test]
fn turning_in_place_and_on_an_arc_match_the_command() {
    for (file, base) in initialized() {
        let j = base.simulator().vehicle().config().joystick.clone();
        // Turn in place at 40 % twist for 60 s.
        let mut cl = base.clone();
        let (turned, _, path, ticks) = turn_and_path(&mut cl, [0.0, 0.0, 0.4], 6000);
        let want = 0.4 * j.tripod_angular_rad_s * 60.0;
        assert!(
            ((turned - want) / want).abs() < 0.05,
            "{file}: turned {turned} rad of {want}"
        );
        let drift = path.last().unwrap().coords.norm();
        assert!(
            drift < 0.05 * base.simulator().vehicle().config().geometry.reach_radius_m,
            "{file}: the turning centre moved {drift} m"
        );
        assert!(ticks.iter().all(|t| !t.truth.tipped_over));
        assert_eq!(
            ticks.last().unwrap().plan.special_count,
            0,
            "{file}: turn in place"
        );
        // An arc: 70 % forward with 20 % twist (the outer feet at about the rated linear speed);
        // the turning centre is at (0, u/r) from the start.
        let mut cl = base.clone();
        let (turned, _, path, ticks) = turn_and_path(&mut cl, [0.0, 0.7, 0.2], 6000);
        let radius_cmd = 0.7 * j.tripod_linear_m_s / (0.2 * j.tripod_angular_rad_s);
        let (centre, radius) = fit_circle(&path);
        assert!(
            ((radius - radius_cmd) / radius_cmd).abs() < 0.05,
            "{file}: radius {radius} vs {radius_cmd}"
        );
        assert!(
            (centre - Point2::new(0.0, radius_cmd)).norm() < 0.05 * radius_cmd,
            "{file}: centre {centre}"
        );
        let want = 0.2 * j.tripod_angular_rad_s * 60.0;
        assert!(
            ((turned - want) / want).abs() < 0.05,
            "{file}: arc heading {turned} vs {want}"
        );
        assert!(ticks.iter().all(|t| !t.truth.tipped_over));
        assert_eq!(ticks.last().unwrap().plan.special_count, 0, "{file}: arc");
    }
}

/// The default gait at full twist: the governor and the short step keep the turn in place
/// going, at least 90 % of the stick's yaw, with no SpecialSection after the first support cycle
/// (and none at all here).
#[test]
fn full_twist_turns_in_place_without_a_special_section_in_the_default_gait() {
    for (file, base) in initialized() {
        let j = base.simulator().vehicle().config().joystick.clone();
        let mut cl = base.clone();
        let (turned, _, path, ticks) = turn_and_path(&mut cl, [0.0, 0.0, 1.0], 3000);
        let want = j.tripod_angular_rad_s * 30.0;
        assert!(
            turned >= 0.9 * want,
            "{file}: turned {turned} rad of {want}"
        );
        assert_eq!(ticks.last().unwrap().plan.special_count, 0, "{file}");
        let drift = path.last().unwrap().coords.norm();
        assert!(
            drift < 0.05 * base.simulator().vehicle().config().geometry.reach_radius_m,
            "{file}: the turning centre moved {drift} m"
        );
        for (i, t) in ticks.iter().enumerate() {
            check_safe(file, &cl, t, i);
        }
    }
}

/// Under "LIMITED n%" the plan's command is the stick as the governor passes it, so the console's
/// plan line shows what the body is asked to do, not the whole stick.
#[test]
fn the_plans_command_is_the_governed_stick() {
    let (file, base) = &initialized()[0];
    let mut cl = base.clone();
    let joystick = cl.planner().vehicle().config().joystick.clone();
    let command = Command::new(Mode::DualTripod, [1.0, 1.0, 1.0]);
    let stick = command.tripod_velocity(&joystick);
    let mut governed = 0;
    for _ in 0..3000 {
        let plan = cl.step(&command).plan;
        let k = plan.speed_factor;
        governed += usize::from(k < 1.0);
        let c = plan.command;
        assert!(
            (c.u_m_s - stick.u_m_s * k).abs() < 1e-12,
            "{file}: {c:?} at {k}"
        );
        assert!(
            (c.v_m_s - stick.v_m_s * k).abs() < 1e-12,
            "{file}: {c:?} at {k}"
        );
        assert!(
            (c.r_rad_s - stick.r_rad_s * k).abs() < 1e-12,
            "{file}: {c:?} at {k}"
        );
    }
    assert!(
        governed > 0,
        "{file}: the governor never held the full stick back"
    );
}

/// A SpecialSection is Dual Tripod's: the operator who leaves D in the middle of one sees it end
/// at once, in Halt and through Normalize Body, on the console and in the recording.
#[test]
fn a_special_section_ends_on_screen_when_the_operator_leaves_dual_tripod() {
    let (file, base) = &initialized_seed()[0];
    let mut cl = base.clone();
    let twist = Command::new(Mode::DualTripod, [0.0, 0.0, 1.0]);
    let in_special = (0..6000).any(|_| cl.step(&twist).plan.special_section);
    assert!(
        in_special,
        "{file}: expected a SpecialSection at full twist"
    );
    let halt = cl.step(&Command::new(Mode::Halt, [0.0; 3]));
    assert!(
        !halt.plan.special_section,
        "{file}: still in a SpecialSection in Halt"
    );
    for t in 0..60_000 {
        let tick = cl.step(&Command::new(Mode::Normalize, [0.0; 3]));
        assert!(
            !tick.plan.special_section,
            "{file}: SpecialSection in {:?}",
            tick.plan.mode
        );
        if t > 0 && tick.plan.mode == Mode::Halt {
            return;
        }
    }
    panic!("{file}: Normalize Body did not finish");
}

/// The seed's gait at full twist outruns the transfer (the corner feet move at more than twice
/// the rated linear speed): SpecialSections occur, each completes and walking resumes, and the
/// body turns as the planner commanded it (pauses included).
#[test]
fn pure_yaw_at_full_twist_special_sections_complete_and_walking_resumes_in_the_seed_gait() {
    for (file, base) in initialized_seed() {
        let mut cl = base.clone();
        let (turned, commanded, _, ticks) = turn_and_path(&mut cl, [0.0, 0.0, 1.0], 6000);
        let last = ticks.last().unwrap();
        assert!(
            last.plan.special_count > 0,
            "{file}: expected SpecialSections at full twist"
        );
        assert!(
            ((turned - commanded) / commanded).abs() < 0.05,
            "{file}: turned {turned} of the commanded {commanded} rad"
        );
        // Every SpecialSection ends, and the body turns between them.
        let mut in_special = false;
        let mut resumed = 0;
        for t in &ticks {
            if in_special && !t.plan.special_section {
                resumed += 1;
            }
            in_special = t.plan.special_section;
        }
        assert!(
            resumed as u64 + u64::from(in_special) >= last.plan.special_count,
            "{file}: a SpecialSection did not complete"
        );
        assert!(ticks.iter().all(|t| !t.truth.tipped_over));
        println!(
            "{file}: pure yaw at full twist for 60 s: {} SpecialSections, {} interchanges, turned {:.2} of {:.2} rad commanded by the joystick",
            last.plan.special_count,
            last.plan.interchange_count,
            turned,
            base.simulator()
                .vehicle()
                .config()
                .joystick
                .tripod_angular_rad_s
                * 60.0
        );
    }
}

/// The invariants of a safe walk, checked at every tick.
fn check_safe(file: &str, cl: &ClosedLoop, t: &Tick, i: usize) {
    let v = cl.simulator().vehicle();
    assert!(!t.truth.tipped_over, "{file} tick {i}: tipped over");
    // At least one tripod fully on the ground.
    let down = |tripod: Tripod| tripod.legs().iter().all(|l| t.truth.contact[l.index()]);
    assert!(
        down(Tripod::A) || down(Tripod::B),
        "{file} tick {i}: no tripod supports ({:?})",
        t.truth.contact
    );
    // No support foot outside its reach circle; nothing non-finite.
    for leg in LegId::ALL {
        let f = &t.plan.feet[leg.index()];
        assert!(
            f.desired_pos_body_m.iter().all(|x| x.is_finite())
                && f.desired_rate_body_m_s.iter().all(|x| x.is_finite())
        );
        if f.phase == FootPhase::Support {
            let r = v.reach(leg).radius_from_centre_m(&f.desired_pos_body_m);
            assert!(
                r <= v.config().geometry.reach_radius_m * 1.001,
                "{file} tick {i}: {leg} support foot at {r} m"
            );
        }
    }
    // No joint against its hard stop, every joint inside its limits.
    assert!(
        cl.sim_state()
            .stops
            .iter()
            .flatten()
            .all(|s| *s == hexapod_sim::actuator::Stop::None),
        "{file} tick {i}: joint at a stop"
    );
    let q = hexapod_sim::sim::joint_positions(cl.sim_state());
    for (k, leg) in v.legs().iter().enumerate() {
        assert!(
            leg.limits().contains(&q[k]),
            "{file} tick {i}: leg {} outside its joint limits",
            k + 1
        );
    }
}

#[test]
fn a_sudden_reversal_is_safe() {
    for (file, base) in initialized() {
        let mut cl = base.clone();
        for (axes, ticks) in [
            ([0.0, 1.0, 0.0], 2500),
            ([0.0, -1.0, 0.0], 3000),
            ([1.0, 0.0, 0.0], 1500),
            ([-1.0, 0.0, 0.0], 1500),
        ] {
            for i in 0..ticks {
                let t = cl.step(&Command {
                    mode: Mode::DualTripod,
                    axes,
                    ..Command::HALT
                });
                check_safe(file, &cl, &t, i);
            }
        }
    }
}

#[test]
fn ten_minutes_of_random_joystick_are_safe() {
    for (file, base) in initialized() {
        let mut cl = base.clone();
        let mut x: u64 = 0x5DEE_CE66_D1CE_4E5B;
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut tick = 0;
        let mut segments = 0;
        while tick < 60_000 {
            // Piecewise constant: a new deflection every 0.5 to 5 s.
            let hold = (50.0 + rnd() * 450.0) as usize;
            let (a, m) = (rnd() * std::f64::consts::TAU, rnd().sqrt());
            let axes = [m * a.cos(), m * a.sin(), 2.0 * rnd() - 1.0];
            for _ in 0..hold.min(60_000 - tick) {
                let t = cl.step(&Command {
                    mode: Mode::DualTripod,
                    axes,
                    ..Command::HALT
                });
                check_safe(file, &cl, &t, tick);
                tick += 1;
            }
            segments += 1;
        }
        let last = cl.step(&Command {
            mode: Mode::DualTripod,
            axes: [0.0; 3],
            ..Command::HALT
        });
        println!(
            "{file}: 10 min random, {segments} commands, {} interchanges, {} SpecialSections",
            last.plan.interchange_count, last.plan.special_count
        );
    }
}

/// The Vertut assignment through the operator, closing its loop on the plan's odometry as the
/// input service does: half twist sets the heading 45 degrees left of the heading at entry, and
/// the body turns to it and holds it while it walks straight on (seed L642-647).
#[test]
fn the_vertut_twist_sets_the_heading_and_the_path_stays_straight() {
    use hexapod_input::assignment::Assignment;
    use hexapod_input::vertut::Pose;
    use hexapod_input::{Input, Operator, OperatorConfig};
    for (file, base) in initialized() {
        let mut cl = base.clone();
        let v = cl.simulator().vehicle().clone();
        let j = &v.config().joystick;
        let config = OperatorConfig {
            assignment: Assignment::Vertut,
            ..OperatorConfig::default()
        };
        let range_rad = config.vertut_heading_range_rad;
        let mut op = Operator::new(
            config,
            j.tripod_linear_m_s,
            j.tripod_angular_rad_s,
            v.config().gait.step_height_range(&v.config().geometry),
        );
        let script = Input {
            mode: b'D',
            axes: [0.0, 0.5, 0.5],
            ..Input::HALT
        };
        let start = cl.simulator().truth(cl.sim_state()).pose;
        let entry_yaw = cl.planner().state().odometry().yaw_rad;
        let mut pose = None;
        let mut last = None;
        for _ in 0..3000 {
            op.set_pose(pose);
            let c = op.command(&[], None, &script);
            let t = cl.step(&Command {
                mode: Mode::DualTripod,
                axes: c.axes,
                ..Command::HALT
            });
            assert!(!t.truth.tipped_over, "{file}: tipped");
            let o = t.plan.odometry;
            pose = Some(Pose {
                x_m: o.x_m,
                y_m: o.y_m,
                yaw_rad: o.yaw_rad,
            });
            last = Some(t);
        }
        let last = last.unwrap();
        let set = entry_yaw + 0.5 * range_rad;
        let truth_turn = last.truth.pose.yaw_rad - start.yaw_rad;
        assert!(
            (last.plan.odometry.yaw_rad - set).abs() < 0.02
                && (truth_turn - 0.5 * range_rad).abs() < 0.05,
            "{file}: odometry {} set {set}, true turn {truth_turn}",
            last.plan.odometry.yaw_rad
        );
        // The path kept the entry heading: the body walked along its initial x axis, crabbing
        // once turned (the turn's own few centimetres aside).
        let d = last.truth.pose.position_world_m - start.position_world_m;
        let (s, c) = start.yaw_rad.sin_cos();
        let (along, across) = (c * d.x + s * d.y, -s * d.x + c * d.y);
        let expected = 0.5 * j.tripod_linear_m_s * 30.0;
        assert!(
            along > 0.8 * expected && across.abs() < 0.05 * along,
            "{file}: along {along} across {across}, expected about {expected}"
        );
    }
}
