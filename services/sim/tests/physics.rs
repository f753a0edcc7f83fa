//! Simulator acceptance: loads, drift, inclines, lifting, tipping, platforms, stops, watchdog,
//! quantization and determinism.

mod common;

use common::{DT, drives_for, measured_total_load_n, one_foot, scenario};
use hexapod_sim::actuator::Stop;
use hexapod_vehicle::data_link::{
    Drives, STATUS_JOINT_AT_LIMIT, STATUS_TIPPED_OVER, STATUS_WATCHDOG_TRIPPED,
};
use hexapod_vehicle::{LEG_COUNT, LegId};
use nalgebra::Vector3;

const VEHICLES: [&str; 3] = ["osu-hexapod.toml", "asv.toml", "phantomx.toml"];

#[test]
fn six_feet_on_flat_ground_carry_the_weight_and_do_not_drift() {
    for file in VEHICLES {
        let s = scenario(file, "");
        let sim = &s.simulator;
        let start = s.initial_state;
        assert!(
            start.anchors.iter().all(Option::is_some),
            "{file}: all six feet down"
        );
        let mut state = start;
        let mut feedback = sim.sensors(&state);
        for _ in 0..10_000 {
            (state, feedback) = sim.step(&state, Some(&Drives::STOP), DT);
        }
        let w = sim.vehicle().weight_n();
        let measured = measured_total_load_n(sim, &feedback);
        assert!(
            (measured - w).abs() < 0.01 * w,
            "{file}: measured {measured} N vs weight {w} N"
        );
        let drift = (state.pose.position_world_m - start.pose.position_world_m).norm();
        assert!(drift < 1e-3, "{file}: drift {drift} m");
        for (a, b) in [
            (state.pose.roll_rad, start.pose.roll_rad),
            (state.pose.pitch_rad, start.pose.pitch_rad),
            (state.pose.yaw_rad, start.pose.yaw_rad),
        ] {
            assert!((a - b).abs().to_degrees() < 0.01, "{file}: attitude drift");
        }
        assert!(state.tipped_over.is_none());
    }
}

const INCLINE: &str = "[terrain.base]\nkind = \"incline\"\nslope_rad = 0.3490658503988659\n";

/// The vehicle was set on the 20 deg incline parallel to it and its body then levelled: the CG
/// now projects downhill of the footprint, so the down-slope feet carry more.
#[test]
fn on_an_incline_with_the_body_level_down_slope_feet_carry_more() {
    for file in VEHICLES {
        let s = scenario(file, &format!("{INCLINE}[initial]\nfeet = \"terrain\"\n"));
        let sim = &s.simulator;
        let (state, feedback) = sim.step(&s.initial_state, Some(&Drives::STOP), DT);
        assert!(
            state.pose.pitch_rad.abs() < 0.01 && state.pose.roll_rad.abs() < 1e-6,
            "{file}: level body"
        );
        let f = sim
            .scales()
            .decode(&feedback)
            .foot_force_body_n
            .map(|f| -f.z);
        let (front, middle, rear) = (f[0] + f[1], f[2] + f[3], f[4] + f[5]);
        assert!(
            rear > middle && middle > front,
            "{file}: front {front} middle {middle} rear {rear}"
        );
        assert!(
            (f[0] - f[1]).abs() < 0.02 * f[0],
            "{file}: left/right symmetric {f:?}"
        );
        let w = sim.vehicle().weight_n();
        assert!(
            (front + middle + rear - w).abs() < 0.01 * w,
            "{file}: total {}",
            front + middle + rear
        );
    }
}

/// Control: feet centred below the level body on the same incline share the weight evenly by
/// symmetry; the ordering above comes from where the CG is, not from the slope alone.
#[test]
fn on_an_incline_with_feet_centred_below_the_body_loads_are_even() {
    let s = scenario(
        VEHICLES[0],
        &format!("{INCLINE}[initial]\nfeet = \"body\"\n"),
    );
    let sim = &s.simulator;
    let (_, feedback) = sim.step(&s.initial_state, Some(&Drives::STOP), DT);
    let f = sim
        .scales()
        .decode(&feedback)
        .foot_force_body_n
        .map(|f| -f.z);
    let mean = f.iter().sum::<f64>() / 6.0;
    assert!(f.iter().all(|x| (x - mean).abs() < 0.03 * mean), "{f:?}");
}

#[test]
fn lifting_a_foot_lifts_it_and_its_load_moves_to_the_others() {
    for file in VEHICLES {
        let s = scenario(file, "");
        let sim = &s.simulator;
        let before = s.initial_state.force_n;
        let lift = sim.vehicle().config().rates.sequence_lift_m_s;
        let mut state = s.initial_state;
        let leg3 = LegId::ALL[2].index();
        for _ in 0..150 {
            let d = drives_for(sim, &state, &one_foot(leg3, Vector3::new(0.0, 0.0, lift)));
            state = sim.step(&state, Some(&d), DT).0;
        }
        let truth = sim.truth(&state);
        let ground = sim
            .terrain()
            .height_m(truth.feet_world_m[leg3].x, truth.feet_world_m[leg3].y);
        let clearance = truth.feet_world_m[leg3].z - ground;
        assert!(
            clearance > 0.5 * lift,
            "{file}: foot 3 only {clearance} m above ground"
        );
        assert!(!truth.contact[leg3] && truth.force_n[leg3] == 0.0);
        let rest: f64 = truth.force_n.iter().sum();
        let w = sim.vehicle().weight_n();
        assert!(
            (rest - w).abs() < 1e-6 * w,
            "{file}: the other five carry {rest} of {w}"
        );
        for neighbour in [0, 4] {
            assert!(
                truth.force_n[neighbour] > before[neighbour],
                "{file}: leg {} did not take load",
                neighbour + 1
            );
        }
        assert!(state.tipped_over.is_none());
    }
}

/// Tripod A (1, 4, 5) down, tripod B (2, 3, 6) held at the transfer height.
fn tripod_stance(file: &str) -> hexapod_sim::Scenario {
    let probe = scenario(file, "");
    let v = probe.simulator.vehicle();
    let g = &v.config().geometry;
    let feet: Vec<String> = LegId::ALL
        .iter()
        .map(|&leg| {
            let c = v.reach(leg).centre_xy_m;
            let z = if leg.tripod() == hexapod_vehicle::Tripod::A {
                -g.normalized_body_height_m
            } else {
                g.transfer_height_m
            };
            format!("[{}, {}, {}]", c.x, c.y, z)
        })
        .collect();
    scenario(
        file,
        &format!("[initial]\nfoot_pos_body_m = [{}]\n", feet.join(", ")),
    )
}

fn lift_for(s: &hexapod_sim::Scenario, leg_index: usize, ticks: usize) -> hexapod_sim::SimState {
    let sim = &s.simulator;
    let lift = sim.vehicle().config().rates.sequence_lift_m_s;
    let mut state = s.initial_state;
    for _ in 0..ticks {
        let d = drives_for(
            sim,
            &state,
            &one_foot(leg_index, Vector3::new(0.0, 0.0, lift)),
        );
        state = sim.step(&state, Some(&d), DT).0;
        if state.tipped_over.is_some() {
            break;
        }
    }
    state
}

/// The PhantomX's lifted tripod hangs 20 mm above the ground: when a support foot is lifted,
/// the body rolls only until a lifted foot touches down and catches it.
#[test]
fn a_small_hexapod_is_caught_by_its_lifted_tripod() {
    let s = tripod_stance("phantomx.toml");
    let state = lift_for(&s, 0, 1000);
    assert!(state.tipped_over.is_none());
    let caught: Vec<usize> = [1, 2, 5]
        .into_iter()
        .filter(|&i| state.anchors[i].is_some())
        .collect();
    assert!(
        !caught.is_empty(),
        "a foot of tripod B touched down: {:?}",
        state.anchors
    );
    assert!(
        state.pose.roll_rad.abs() > 0.01,
        "the body rolled towards leg 1"
    );
}

#[test]
fn lifting_the_wrong_foot_of_a_tripod_stance_tips_the_vehicle_over() {
    // Not the PhantomX: its lifted tripod catches it (above).
    for file in ["osu-hexapod.toml", "asv.toml"] {
        let s = tripod_stance(file);
        let sim = &s.simulator;
        assert_eq!(
            s.initial_state.anchors.map(|a| a.is_some()),
            [true, false, false, true, true, false]
        );
        // Leg 1 is one of the three support feet: without it the CG is outside {4, 5}.
        let tipped = lift_for(&s, 0, 1000);
        assert!(
            tipped.tipped_over.is_some(),
            "{file}: lifting support foot 1 must tip the vehicle"
        );
        let feedback = sim.sensors(&tipped);
        assert_ne!(feedback.status[0] & STATUS_TIPPED_OVER, 0);
        // Integration stops: nothing moves any more, whatever is commanded.
        let (later, _) = sim.step(
            &tipped,
            Some(&drives_for(
                sim,
                &tipped,
                &[Vector3::new(0.01, 0.0, 0.0); LEG_COUNT],
            )),
            DT,
        );
        assert_eq!((later.pose, later.joints), (tipped.pose, tipped.joints));
        // Controls: a transfer foot (leg 2) can be lifted further, and from six feet leg 1 can be lifted.
        assert!(
            lift_for(&s, 1, 150).tipped_over.is_none(),
            "{file}: lifting transfer foot 2"
        );
        assert!(
            lift_for(&scenario(file, ""), 0, 150).tipped_over.is_none(),
            "{file}: six feet, lift 1"
        );
    }
}

/// Foot 1 held at the transfer height over `terrain`, the other five standing.
fn lowering_contact(file: &str, terrain: &str) -> (f64, usize) {
    let probe = scenario(file, "");
    let v = probe.simulator.vehicle();
    let g = &v.config().geometry;
    let feet: Vec<String> = LegId::ALL
        .iter()
        .map(|&leg| {
            let c = v.reach(leg).centre_xy_m;
            let z = if leg.index() == 0 {
                g.transfer_height_m
            } else {
                -g.normalized_body_height_m
            };
            format!("[{}, {}, {}]", c.x, c.y, z)
        })
        .collect();
    let s = scenario(
        file,
        &format!(
            "{terrain}[initial]\nfoot_pos_body_m = [{}]\n",
            feet.join(", ")
        ),
    );
    let sim = &s.simulator;
    let place = sim.vehicle().config().rates.sequence_place_m_s;
    let threshold = sim.vehicle().config().thresholds.contact_tripod_n;
    let mut state = s.initial_state;
    assert!(state.anchors[0].is_none());
    let mut contact_z = None;
    let mut ticks_to_threshold = 0;
    for _ in 0..2000 {
        let d = drives_for(sim, &state, &one_foot(0, Vector3::new(0.0, 0.0, -place)));
        let (next, feedback) = sim.step(&state, Some(&d), DT);
        state = next;
        let truth = sim.truth(&state);
        if contact_z.is_none() && truth.contact[0] {
            contact_z = Some(truth.feet_world_m[0].z);
        }
        if contact_z.is_some() {
            ticks_to_threshold += 1;
            if -sim.scales().decode(&feedback).foot_force_body_n[0].z >= threshold {
                break;
            }
        }
    }
    (contact_z.expect("foot 1 touched down"), ticks_to_threshold)
}

#[test]
fn a_foot_lowered_onto_a_platform_touches_down_higher_by_its_height() {
    let (flat_z, ticks) = lowering_contact(VEHICLES[0], "");
    let platform = "[[terrain.platforms]]\nx_m = [0.4, 0.8]\ny_m = [0.4, 0.85]\nheight_m = 0.1\n";
    let (raised_z, _) = lowering_contact(VEHICLES[0], platform);
    assert!(
        ((raised_z - flat_z) - 0.1).abs() < 2e-3,
        "touchdown {flat_z} m on flat, {raised_z} m on the platform"
    );
    // The compliant foot builds force over a few ticks, as a load cell sees it.
    assert!(
        (2..20).contains(&ticks),
        "{ticks} ticks from touchdown to the contact threshold"
    );
}

#[test]
fn support_legs_push_the_body_without_the_feet_sliding() {
    let s = scenario(VEHICLES[0], "");
    let sim = &s.simulator;
    let start = sim.truth(&s.initial_state);
    let mut state = s.initial_state;
    let back = [Vector3::new(-0.02, 0.0, 0.0); LEG_COUNT];
    for _ in 0..200 {
        state = sim
            .step(&state, Some(&drives_for(sim, &state, &back)), DT)
            .0;
    }
    let end = sim.truth(&state);
    let moved = end.pose.position_world_m - start.pose.position_world_m;
    assert!(
        moved.x > 0.03 && moved.y.abs() < 1e-3,
        "body moved {moved:?}"
    );
    for i in 0..LEG_COUNT {
        assert_eq!(
            end.feet_world_m[i],
            start.feet_world_m[i],
            "foot {} moved on the ground",
            i + 1
        );
    }
}

/// Support feet whose legs pull them apart are held by friction (leg and contact compliance)
/// up to the slip distance, then slide, and the slip is reported.
#[test]
fn feet_slip_only_past_the_slip_distance() {
    let s = scenario(VEHICLES[0], "");
    let sim = &s.simulator;
    let slip = sim.params().slip_distance_m;
    let mut state = s.initial_state;
    let start = sim.truth(&state);
    // Feet 1 and 2 pulled outward (apart), the others held: inconsistent with a rigid motion.
    let mut rates = [Vector3::zeros(); LEG_COUNT];
    rates[0] = Vector3::new(0.0, 0.01, 0.0);
    rates[1] = Vector3::new(0.0, -0.01, 0.0);
    let mut first_slip = None;
    for tick in 0..300 {
        state = sim
            .step(&state, Some(&drives_for(sim, &state, &rates)), DT)
            .0;
        let t = sim.truth(&state);
        if first_slip.is_none() && t.slipped.iter().any(|&x| x) {
            first_slip = Some(tick);
        }
    }
    let end = sim.truth(&state);
    let tick = first_slip.expect("pulling the feet apart makes them slip");
    // 1 cm/s apart, shared between the two feet: slip starts after about slip / (0.5 cm/s).
    assert!(
        tick as f64 * DT > 0.5 * slip / 0.005,
        "slipped after {tick} ticks"
    );
    let spread = |t: &hexapod_sim::Truth| (t.feet_world_m[0] - t.feet_world_m[1]).norm();
    assert!(spread(&end) > spread(&start) + 0.01, "the feet slid apart");
    assert!(
        end.feet_world_m[4] == start.feet_world_m[4],
        "held feet stay"
    );
}

#[test]
fn joint_limits_are_hard_stops_reported_in_the_status() {
    let s = tripod_stance(VEHICLES[0]);
    let sim = &s.simulator;
    let leg2 = LegId::ALL[1].index();
    let max = hexapod_vehicle::LegKinematics::limits(&sim.vehicle().legs()[leg2]).max;
    let mut drives = Drives::STOP;
    drives.0[leg2][0] = 255; // hip yaw at full positive rate
    let mut state = s.initial_state;
    let mut feedback = sim.sensors(&state);
    for _ in 0..300 {
        (state, feedback) = sim.step(&state, Some(&drives), DT);
    }
    assert_eq!(state.joints[leg2][0].position, max[0]);
    assert_eq!(state.joints[leg2][0].rate, 0.0);
    assert_eq!(state.stops[leg2][0], Stop::Max);
    assert_ne!(feedback.status[0] & STATUS_JOINT_AT_LIMIT, 0);
    assert_eq!(feedback.status[1 + leg2], 1 << 3);
    // Reversing leaves the stop and clears the status.
    drives.0[leg2][0] = 1;
    (state, feedback) = sim.step(&state, Some(&drives), DT);
    assert!(state.joints[leg2][0].position < max[0]);
    assert_eq!(feedback.status[1 + leg2], 0);
}

#[test]
fn the_watchdog_zeroes_the_drives_when_commands_stop() {
    let s = tripod_stance(VEHICLES[0]);
    let sim = &s.simulator;
    let timeout = sim.params().watchdog_timeout_s;
    let leg2 = LegId::ALL[1].index();
    let mut drives = Drives::STOP;
    drives.0[leg2][0] = 140;
    let mut state = sim.step(&s.initial_state, Some(&drives), DT).0;
    for _ in 0..20 {
        state = sim.step(&state, Some(&drives), DT).0;
    }
    let moving = state.joints[leg2][0].rate;
    assert!(moving > 0.0);
    // Silent for less than the timeout: the last command still holds.
    let quiet_ticks = (timeout / DT).floor() as usize - 1;
    for _ in 0..quiet_ticks {
        state = sim.step(&state, None, DT).0;
    }
    assert!(!state.watchdog_tripped && state.joints[leg2][0].rate > 0.9 * moving);
    // Past the timeout the drives go to zero and the joint stops.
    let mut feedback = sim.sensors(&state);
    for _ in 0..30 {
        (state, feedback) = sim.step(&state, None, DT);
    }
    assert!(state.watchdog_tripped);
    assert_ne!(feedback.status[0] & STATUS_WATCHDOG_TRIPPED, 0);
    assert!(
        state.joints[leg2][0].rate.abs() < 1e-3 * moving,
        "rate {}",
        state.joints[leg2][0].rate
    );
    // A new command clears it.
    (state, feedback) = sim.step(&state, Some(&drives), DT);
    assert!(!state.watchdog_tripped && feedback.status[0] & STATUS_WATCHDOG_TRIPPED == 0);
}

#[test]
fn sensors_are_ten_bit_quantized_truth() {
    let s = scenario(
        VEHICLES[0],
        "[initial]\npitch_rad = 0.05\nroll_rad = -0.03\n",
    );
    let sim = &s.simulator;
    let state = s.initial_state;
    let feedback = sim.sensors(&state);
    let words = feedback.to_words();
    assert!(words.iter().all(|&w| w <= 1023), "10 data bits per word");
    let m = sim.scales().decode(&feedback);
    let scales = sim.scales();
    for i in 0..LEG_COUNT {
        for j in 0..3 {
            let err = (m.joint_position[i].0[j] - state.joints[i][j].position).abs();
            assert!(err <= scales.joint_position[j].resolution() / 2.0 + 1e-12);
            assert!(err > 0.0 || state.joints[i][j].position == m.joint_position[i].0[j]);
        }
        let truth_force =
            state.pose.rotation().inverse() * Vector3::new(0.0, 0.0, -state.force_n[i]);
        let err = (m.foot_force_body_n[i] - truth_force).abs().max();
        assert!(
            err <= scales.foot_force.resolution() / 2.0 + 1e-9,
            "force error {err}"
        );
    }
    assert!((m.pitch_rad - state.pose.pitch_rad).abs() <= scales.attitude.resolution() / 2.0);
    assert!((m.roll_rad - state.pose.roll_rad).abs() <= scales.attitude.resolution() / 2.0);
    // Values below the resolution are lost: that is what quantization means.
    assert!(scales.foot_force.resolution() > 1.0 && scales.foot_force.resolution() < 5.0);
}

/// A deterministic drive pattern from a linear congruential generator.
fn pattern(seed: u64, tick: usize) -> Option<Drives> {
    let mut x = seed ^ (tick as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    if tick % 97 == 13 {
        return None; // an occasional missing command
    }
    let mut d = Drives::STOP;
    for leg in [1usize, 2, 5] {
        for j in 0..3 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            d.0[leg][j] = 118 + ((x >> 59) as u8); // 118..=149
        }
    }
    Some(d)
}

#[test]
fn same_inputs_give_the_same_bits() {
    let run = || {
        let s = tripod_stance(VEHICLES[0]);
        let sim = &s.simulator;
        let mut state = s.initial_state;
        let mut trace = Vec::new();
        for tick in 0..2000 {
            let d = pattern(7, tick);
            let (next, feedback) = sim.step(&state, d.as_ref(), DT);
            state = next;
            trace.push(format!("{:?}{:?}", state, feedback.to_words()));
        }
        trace
    };
    let (a, b) = (run(), run());
    assert_eq!(a.len(), b.len());
    assert!(a == b, "two runs diverged");
}

/// A leg swept through a box collides (seed Chapter 3's obstacle courses): foot 1 lifted, then
/// moved forward into a box standing 0.12 m ahead of it. Before, nothing touches; once the
/// shin reaches the box, the truth says leg 1 and nothing else, in the message's bits too.
#[test]
fn a_leg_swept_into_a_box_collides_and_the_truth_says_which() {
    let s = scenario(
        "osu-hexapod.toml",
        "[[terrain.boxes]]\nx_m = [0.70, 0.90]\ny_m = [0.40, 0.80]\nheight_m = 0.3\n",
    );
    let sim = &s.simulator;
    let mut state = s.initial_state;
    assert_eq!(sim.truth(&state).collisions, Default::default());
    let up = one_foot(0, Vector3::new(0.0, 0.0, 0.1));
    for _ in 0..100 {
        (state, _) = sim.step(&state, Some(&drives_for(sim, &state, &up)), DT);
    }
    assert!(!sim.truth(&state).collisions.any(), "lifted clear of it");
    let forward = one_foot(0, Vector3::new(0.1, 0.0, 0.0));
    let mut hit_at = None;
    for k in 0..200 {
        (state, _) = sim.step(&state, Some(&drives_for(sim, &state, &forward)), DT);
        let t = sim.truth(&state);
        if t.collisions.any() {
            hit_at = Some((k, t));
            break;
        }
    }
    let (k, t) = hit_at.expect("the swept leg reaches the box");
    assert!(k > 10, "not at once: after {k} ticks");
    assert!(!t.collisions.body && t.collisions.legs == [true, false, false, false, false, false]);
    let msg = hexapod_sim::sim::truth_message(&t, Default::default());
    assert_eq!(msg.collision, 0b10);
    // A vehicle file without [collision] shapes is not checked.
    let text =
        std::fs::read_to_string(hexapod_vehicle::bundled_vehicles_dir().join("osu-hexapod.toml"))
            .unwrap();
    let bare = &text[..text.find("[collision]").unwrap()];
    let mut config: hexapod_vehicle::VehicleConfig = toml::from_str(bare).unwrap();
    config.collision = None;
    let v = hexapod_vehicle::Vehicle::from_config(config).unwrap();
    let plain = hexapod_sim::Simulator::new(v, sim.terrain().clone(), *sim.params());
    assert!(!plain.truth(&state).collisions.any());
}

/// A block a little ahead of the first foot of `file`'s vehicle only, a quarter of its vertical
/// reach tall.
struct RiserAhead {
    s: hexapod_sim::Scenario,
    leg: usize,
    /// Where the foot stands at the start (world).
    foot0: nalgebra::Point3<f64>,
    face_x: f64,
    top: f64,
    /// The leg's vertical reach, m.
    reach: f64,
}

impl RiserAhead {
    fn of(file: &str) -> RiserAhead {
        let probe = scenario(file, "");
        let leg = LegId::ALL[0].index();
        let foot0 = probe.simulator.truth(&probe.initial_state).feet_world_m[leg];
        let g = &probe.simulator.vehicle().config().geometry;
        let reach = g.foot_z_max_m - g.foot_z_min_m;
        let face_x = foot0.x + 0.05 * reach;
        let top = foot0.z + 0.25 * reach;
        let s = scenario(
            file,
            &format!(
                "[[terrain.platforms]]\nx_m = [{face_x}, {}]\ny_m = [{}, {}]\nheight_m = {top}\n",
                face_x + 2.0 * reach,
                foot0.y - 0.1 * reach,
                foot0.y + 0.1 * reach
            ),
        );
        RiserAhead {
            s,
            leg,
            foot0,
            face_x,
            top,
            reach,
        }
    }
}

/// A foot in the air that runs into a riser stops at its face (it does not pass into the
/// block, nor stand on it), the face pushes back and the foot's force sensor feels it; lifted
/// above the top, it goes on over the block and lands on it.
#[test]
fn a_swinging_foot_stops_at_a_riser_feels_it_and_goes_over_it_when_lifted() {
    // The OSU Hexapod: the ASV's pantograph lifts a foot only its short vertical stroke, and
    // the PhantomX's drive codes are too coarse for this hand-driven foot path.
    {
        let file = "osu-hexapod.toml";
        let RiserAhead {
            s,
            leg,
            face_x,
            top,
            reach,
            ..
        } = RiserAhead::of(file);
        let sim = &s.simulator;
        let rates = &sim.vehicle().config().rates;
        let (lift, along) = (rates.sequence_lift_m_s, rates.sequence_return_m_s);
        let mut state = s.initial_state;
        let drive = |state: &mut hexapod_sim::SimState, rate: Vector3<f64>, ticks: usize| {
            let mut fb = None;
            for _ in 0..ticks {
                let d = drives_for(sim, state, &one_foot(leg, rate));
                let (next, f) = sim.step(state, Some(&d), DT);
                *state = next;
                fb = Some(f);
            }
            fb
        };
        // Up a little (well below the top), then forward into the face.
        let rise_ticks = ((0.1 * reach / lift) / DT).ceil() as usize;
        drive(&mut state, Vector3::new(0.0, 0.0, lift), rise_ticks);
        let push_ticks = ((0.2 * reach / along) / DT).ceil() as usize;
        let fb = drive(&mut state, Vector3::new(along, 0.0, 0.0), push_ticks).unwrap();
        let truth = sim.truth(&state);
        let foot = truth.feet_world_m[leg];
        assert!(state.tipped_over.is_none(), "{file}");
        assert!(
            !truth.contact[leg],
            "{file}: not standing on the block's side"
        );
        assert!(
            foot.x <= face_x + 1e-3 * reach,
            "{file}: the foot stopped at the face at {face_x}, not at {}",
            foot.x
        );
        let measured = sim.scales().decode(&fb);
        let push = measured.foot_force_body_n[leg];
        assert!(
            push.x > 0.05 * sim.vehicle().weight_n(),
            "{file}: the foot's sensor feels the face: {push:?}"
        );
        // Lifted above the top, on over the block, and down onto it.
        let over_ticks = (((top + 0.05 * reach) / lift) / DT).ceil() as usize;
        drive(&mut state, Vector3::new(0.0, 0.0, lift), over_ticks);
        drive(&mut state, Vector3::new(along, 0.0, 0.0), push_ticks);
        let down_ticks = ((0.4 * reach / lift) / DT).ceil() as usize;
        drive(&mut state, Vector3::new(0.0, 0.0, -lift), down_ticks);
        let truth = sim.truth(&state);
        assert!(
            truth.contact[leg],
            "{file}: landed: foot {:?}, top {top}, face {face_x}",
            truth.feet_world_m[leg]
        );
        assert!(
            (truth.feet_world_m[leg].z - top).abs() < 1e-6,
            "{file}: on the block's top: {:?}",
            truth.feet_world_m[leg]
        );
        assert!(truth.feet_world_m[leg].x > face_x, "{file}");
    }
}

/// A standing foot dragged along the ground toward a riser slips, and stops at the riser's
/// foot: its ground point never passes into the block (a contact once slid on into the step
/// at the height it had stood at, and walked on inside the solid; a PhantomX front foot ended
/// 17 cm into a flight of steps, its leg stretched past its reach, and the gait stalled).
/// Lifted, it leaves the ground outside the face too.
#[test]
fn a_standing_foot_dragged_into_a_riser_slips_only_to_its_foot() {
    let RiserAhead {
        s,
        leg,
        foot0,
        face_x,
        reach,
        ..
    } = RiserAhead::of("osu-hexapod.toml");
    let sim = &s.simulator;
    let along = sim.vehicle().config().rates.sequence_return_m_s;
    let mut state = s.initial_state;
    assert!(state.anchors[leg].is_some(), "the foot stands");
    let mut slipped = false;
    // Forward along the ground, three times as far as the face is ahead.
    let push_ticks = ((3.0 * (face_x - foot0.x) / along) / DT).ceil() as usize;
    let outside = |state: &hexapod_sim::SimState| {
        state.anchors[leg].is_none_or(|a| a.x <= face_x)
            && sim.truth(state).feet_world_m[leg].x <= face_x + hexapod_sim::sim::FACE_M
    };
    for _ in 0..push_ticks {
        let d = drives_for(sim, &state, &one_foot(leg, Vector3::new(along, 0.0, 0.0)));
        state = sim.step(&state, Some(&d), DT).0;
        assert!(state.tipped_over.is_none(), "{:?}", state.tipped_over);
        slipped |= state.slipped[leg];
        assert!(
            outside(&state),
            "into the riser at {face_x}: {:?}",
            state.anchors[leg]
        );
    }
    assert!(slipped, "the dragged foot slipped");
    let a = state.anchors[leg].expect("still standing");
    assert!(
        a.x > foot0.x + 0.5 * (face_x - foot0.x),
        "it slid toward the face: {a:?}"
    );
    assert!(
        (a.z - foot0.z).abs() < 1e-9,
        "on the ground it stood on: {a:?}"
    );
    // Up off the ground, beside the face and not in it.
    let lift = sim.vehicle().config().rates.sequence_lift_m_s;
    for _ in 0..((0.1 * reach / lift) / DT).ceil() as usize {
        let d = drives_for(sim, &state, &one_foot(leg, Vector3::new(0.0, 0.0, lift)));
        state = sim.step(&state, Some(&d), DT).0;
        assert!(
            outside(&state),
            "into the riser at {face_x}: {:?}",
            sim.truth(&state).feet_world_m[leg]
        );
    }
    assert!(state.anchors[leg].is_none(), "lifted off");
}

/// A foot that slides up a riser's face to within a millimetre or two of its top (less than
/// `FACE_M`) still meets the edge: pushed on, it stays at the face and does not stand on the
/// tread's edge (the balance once took it there at one trial pose and off at the next, and
/// found no equilibrium). Lowered there, in the riser's corner, it stands on the ground it came
/// from, not on the tread above it.
#[test]
fn a_foot_just_under_a_risers_top_meets_its_edge_and_stands_in_its_corner_on_the_ground_below() {
    let RiserAhead {
        s,
        leg,
        foot0,
        face_x,
        top,
        reach,
    } = RiserAhead::of("osu-hexapod.toml");
    let sim = &s.simulator;
    let rates = &sim.vehicle().config().rates;
    let (lift, along) = (rates.sequence_lift_m_s, rates.sequence_return_m_s);
    let mut state = s.initial_state;
    let drive = |state: &mut hexapod_sim::SimState, rate: Vector3<f64>, ticks: usize| {
        for _ in 0..ticks {
            let d = drives_for(sim, state, &one_foot(leg, rate));
            let (next, _) = sim.step(state, Some(&d), DT);
            *state = next;
            assert!(state.tipped_over.is_none(), "{:?}", state.tipped_over);
        }
    };
    // Up a little, into the face, then up the face to just under the top, and on.
    let rise_ticks = ((0.1 * reach / lift) / DT).ceil() as usize;
    drive(&mut state, Vector3::new(0.0, 0.0, lift), rise_ticks);
    let push_ticks = ((0.2 * reach / along) / DT).ceil() as usize;
    drive(&mut state, Vector3::new(along, 0.0, 0.0), push_ticks);
    let just_under = top - 0.5 * hexapod_sim::sim::FACE_M;
    for _ in 0..100_000 {
        if sim.truth(&state).feet_world_m[leg].z >= just_under {
            break;
        }
        drive(&mut state, Vector3::new(0.0, 0.0, 0.1 * lift), 1);
    }
    assert!(sim.truth(&state).feet_world_m[leg].z >= just_under);
    let at_ticks = ((0.1 * reach / along) / DT).ceil() as usize;
    drive(&mut state, Vector3::new(along, 0.0, 0.0), at_ticks);
    let truth = sim.truth(&state);
    let foot = truth.feet_world_m[leg];
    assert!(foot.z < top, "{foot:?}");
    assert!(!truth.contact[leg], "on the tread's edge: {foot:?}");
    assert!(
        foot.x <= face_x + 1e-3 * reach,
        "past the face at {face_x}: {foot:?}"
    );
    // Down in the corner: on the ground below.
    let down_ticks = ((0.4 * reach / lift) / DT).ceil() as usize;
    drive(&mut state, Vector3::new(0.0, 0.0, -lift), down_ticks);
    let truth = sim.truth(&state);
    let foot = truth.feet_world_m[leg];
    assert!(truth.contact[leg], "{foot:?}");
    assert!(
        (foot.z - foot0.z).abs() < 1e-6,
        "on the ground below: {foot:?}"
    );
}
