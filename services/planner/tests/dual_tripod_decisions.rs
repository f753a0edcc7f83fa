//! One test per decision of docs/decisions.md for Close Maneuvering (Dual Tripod).
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use hexapod_planner::context::Context;
use hexapod_planner::foot::{Foot, FootPhase, RateType, TransferState};
use hexapod_planner::modes::dual_tripod::{DualTripod, SupportState};
use hexapod_planner::modes::special_section::{SpecialSection, SpecialState};
use hexapod_planner::{Command, Mode, Planner, Warnings};
use hexapod_vehicle::body_motion::PlanarVelocity;
use hexapod_vehicle::{
    GaitProfile, LEG_COUNT, LegId, Tripod, Vehicle, VehicleConfig, bundled_vehicles_dir,
};
use nalgebra::{Point3, Vector3};

/// The OSU Hexapod with the seed's gait profile: these are the listing's decisions (the default
/// profile's rules have tests of their own in `gait`, `velocity_governor` and the closed loop).
fn osu() -> Vehicle {
    let v = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap();
    let mut config = v.config().clone();
    config.gait.profile = GaitProfile::Seed;
    Vehicle::from_config(config).unwrap()
}

fn ctx(v: &Vehicle, contact: [bool; LEG_COUNT]) -> Context<'_> {
    Context {
        push_n: [0.0; hexapod_vehicle::LEG_COUNT],
        vehicle: v,
        contact,
        load_n: contact.map(|c| if c { 400.0 } else { 0.0 }),
        actual_pos_body_m: core::array::from_fn(|i| v.stance_foot_body_m(LegId::ALL[i])),
        pitch_rad: 0.0,
        roll_rad: 0.0,
        dt_s: 0.01,
        step_height_m: v.config().gait.step_height_m,
    }
}

/// Tripod A supporting at its equilibrium points, B hovering at the transfer height.
fn tripod_stance(v: &Vehicle) -> [Foot; LEG_COUNT] {
    core::array::from_fn(|i| {
        let leg = LegId::ALL[i];
        let mut f = Foot::standing(v.stance_foot_body_m(leg));
        if leg.tripod() == Tripod::B {
            f.phase = FootPhase::Transfer;
            f.transfer = TransferState::Return;
            f.desired_pos_body_m.z = v.config().geometry.transfer_height_m;
        }
        f
    })
}

const FORWARD: PlanarVelocity = PlanarVelocity {
    u_m_s: 0.02794,
    v_m_s: 0.0,
    r_rad_s: 0.0,
};

/// Runs one Dual Tripod tick with support foot 1 at `r` (fraction of R_A) and `r_prev` last tick.
fn tick_with_foot1(
    v: &Vehicle,
    r: f64,
    r_prev: f64,
) -> (DualTripod, [Foot; LEG_COUNT], Warnings, Vector3<f64>) {
    let ra = v.config().geometry.reach_radius_m;
    let mut feet = tripod_stance(v);
    feet[0].desired_pos_body_m.x -= r * ra;
    let mut radius = [0.0; LEG_COUNT];
    let mut past = [0.0; LEG_COUNT];
    radius[0] = r * ra;
    past[0] = r_prev * ra;
    let mut dual = DualTripod::default();
    let mut warnings = Warnings::default();
    let c = ctx(v, [true, false, false, true, true, false]);
    let body = dual.gait(
        &mut feet,
        (&radius, &past),
        &FORWARD,
        None,
        &c,
        &mut warnings,
    );
    (dual, feet, warnings, body.linear_m_s)
}

fn lowering(feet: &[Foot; LEG_COUNT]) -> bool {
    Tripod::B
        .legs()
        .iter()
        .all(|l| feet[l.index()].transfer == TransferState::PlaceDown)
}

#[test]
fn the_switch_circle_is_0_56_ra_and_needs_outward_motion() {
    let v = osu();
    let (dual, feet, _, _) = tick_with_foot1(&v, 0.561, 0.559);
    assert!(
        lowering(&feet) && dual.tripod_down[1] && dual.support_state[0] == SupportState::State3
    );
    let (_, feet, _, _) = tick_with_foot1(&v, 0.559, 0.557);
    assert!(!lowering(&feet), "inside the switch circle");
    let (dual, feet, _, _) = tick_with_foot1(&v, 0.7, 0.71);
    assert!(
        !lowering(&feet) && dual.support_state[0] == SupportState::State1,
        "moving inward"
    );
    // The listing's 0.5 is a configuration option.
    let text = std::fs::read_to_string(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap();
    let listing = Vehicle::from_config(
        VehicleConfig::from_toml_str(
            &text.replace("switch_fraction = 0.56", "switch_fraction = 0.5"),
            "t",
        )
        .unwrap(),
    )
    .unwrap();
    let (_, feet, _, _) = tick_with_foot1(&listing, 0.53, 0.52);
    assert!(lowering(&feet));
}

#[test]
fn the_safety_circle_is_0_95_ra_and_starts_a_special_section_with_the_body_stopped() {
    let v = osu();
    let (dual, _, warnings, body) = tick_with_foot1(&v, 0.951, 0.949);
    assert_eq!(dual.special.map(|s| s.old), Some(Tripod::A));
    assert_eq!(dual.special_count, 1);
    assert!(warnings.has(Warnings::SPECIAL_SECTION));
    assert_eq!(body, Vector3::zeros());
    let (dual, feet, _, body) = tick_with_foot1(&v, 0.949, 0.947);
    assert!(dual.special.is_none() && lowering(&feet) && body.x > 0.0);
}

#[test]
fn a_rising_tripod_is_not_lowered() {
    let v = osu();
    let ra = v.config().geometry.reach_radius_m;
    let mut feet = tripod_stance(&v);
    for l in Tripod::B.legs() {
        feet[l.index()].transfer = TransferState::LiftOff;
        feet[l.index()].desired_pos_body_m.z = -0.35;
    }
    feet[0].desired_pos_body_m.x -= 0.6 * ra;
    let (mut radius, mut past) = ([0.0; LEG_COUNT], [0.0; LEG_COUNT]);
    radius[0] = 0.6 * ra;
    past[0] = 0.59 * ra;
    let mut dual = DualTripod::default();
    let c = ctx(&v, [true, false, false, true, true, false]);
    dual.gait(
        &mut feet,
        (&radius, &past),
        &FORWARD,
        None,
        &c,
        &mut Warnings::default(),
    );
    assert!(
        Tripod::B
            .legs()
            .iter()
            .all(|l| feet[l.index()].transfer == TransferState::LiftOff)
    );
    assert!(!dual.tripod_down[1]);
}

#[test]
fn a_descending_foot_stops_at_the_lower_z_limit_with_a_warning_and_never_lands_out_of_reach() {
    let v = osu();
    let g = &v.config().geometry;
    let mut feet = tripod_stance(&v);
    feet[1].transfer = TransferState::PlaceDown;
    feet[1].desired_pos_body_m.z = g.foot_z_min_m - 1e-6;
    feet[2].transfer = TransferState::PlaceDown;
    // Foot 3 hovering beyond the safety circle, behind.
    feet[2].desired_pos_body_m.x -= 0.99 * g.reach_radius_m;
    let mut dual = DualTripod::default();
    dual.tripod_down[1] = true;
    let mut warnings = Warnings::default();
    let c = ctx(&v, [true, false, false, true, true, false]);
    dual.gait(
        &mut feet,
        (&[0.0; LEG_COUNT], &[0.0; LEG_COUNT]),
        &FORWARD,
        None,
        &c,
        &mut warnings,
    );
    assert!(warnings.has(Warnings::no_ground(LegId::ALL[1].index())));
    assert_eq!(
        (feet[1].planned_rate_m_s, feet[1].rate_type),
        (Vector3::zeros(), RateType::Relative)
    );
    // Foot 3 descends and moves back toward its equilibrium point.
    assert_eq!(feet[2].rate_type, RateType::Absolute);
    assert!(feet[2].planned_rate_m_s.x > 0.0 && feet[2].planned_rate_m_s.z < 0.0);
}

#[test]
fn special_section_touchdown_sets_ground_and_only_the_old_tripod_is_lifted_and_returned() {
    let v = osu();
    let g = &v.config().geometry;
    let mut feet = tripod_stance(&v);
    // B in PlaceDown when the SpecialSection started; it touches down now.
    for l in Tripod::B.legs() {
        feet[l.index()].transfer = TransferState::PlaceDown;
    }
    let mut s = SpecialSection::new(Tripod::A, GaitProfile::Seed);
    let mut w = Warnings::default();
    assert!(s.step(
        &mut feet,
        &FORWARD,
        &ctx(&v, [true, false, false, true, true, false]),
        &mut w
    ));
    assert_eq!(s.state, SpecialState::LegsDown);
    assert!(s.step(&mut feet, &FORWARD, &ctx(&v, [true; LEG_COUNT]), &mut w));
    for l in Tripod::B.legs() {
        // The fix of AX 5.11: a foot that touches down is Ground, not left in PlaceDown.
        assert_eq!(
            (feet[l.index()].phase, feet[l.index()].transfer),
            (FootPhase::Support, TransferState::Ground)
        );
    }
    assert_eq!(s.state, SpecialState::LiftTripod);
    // LiftTripod lifts A only; it ends when A is up, whatever B's feet read.
    s.step(&mut feet, &FORWARD, &ctx(&v, [true; LEG_COUNT]), &mut w);
    for l in Tripod::A.legs() {
        assert_eq!(feet[l.index()].phase, FootPhase::Transfer);
        assert!(feet[l.index()].planned_rate_m_s.z > 0.0);
        feet[l.index()].desired_pos_body_m.z = g.transfer_height_m;
    }
    for l in Tripod::B.legs() {
        assert_eq!(feet[l.index()].planned_rate_m_s, Vector3::zeros());
    }
    s.step(
        &mut feet,
        &FORWARD,
        &ctx(&v, [false, true, true, false, false, true]),
        &mut w,
    );
    assert_eq!(s.state, SpecialState::ReturnTripod);
    // ReturnTripod with old = B computes B's return vectors too (the listing's missing VectSub).
    let mut feet_b = tripod_stance(&v);
    let mut sb = SpecialSection {
        state: SpecialState::ReturnTripod,
        ..SpecialSection::new(Tripod::B, GaitProfile::Seed)
    };
    sb.step(
        &mut feet_b,
        &FORWARD,
        &ctx(&v, [true, false, false, true, true, false]),
        &mut w,
    );
    for l in Tripod::B.legs() {
        let f = &feet_b[l.index()];
        assert_eq!(f.rate_type, RateType::Absolute);
        // Towards the forward foothold: +x, and up from the stance height.
        assert!(f.planned_rate_m_s.x > 0.0, "{l}: {:?}", f.planned_rate_m_s);
    }
}

/// The seed's two design alternatives (L961, L1303-1306), switched in the vehicle file: the
/// original SpecialSection returns the lifted tripod to its equilibrium points, and the
/// reach-centre foothold puts every transfer foot there, while the default goes to the arc
/// foothold ahead of the motion.
#[test]
fn the_original_special_section_and_the_reach_centre_foothold_aim_at_the_equilibrium_point() {
    use hexapod_planner::gait::place_point;
    use hexapod_vehicle::{FootholdRule, SpecialSectionRule};
    let with = |special: SpecialSectionRule, foothold: FootholdRule| {
        let mut config = osu().config().clone();
        config.gait.special_section = special;
        config.gait.foothold = foothold;
        Vehicle::from_config(config).unwrap()
    };
    // Where ReturnTripod leaves each old-tripod foot (integrating its planned rates).
    let returned = |v: &Vehicle, rule: SpecialSectionRule| {
        let mut feet = tripod_stance(v);
        let mut s = SpecialSection {
            state: SpecialState::ReturnTripod,
            ..SpecialSection::walking(Tripod::B, GaitProfile::Seed, rule)
        };
        let c = ctx(v, [true, false, false, true, true, false]);
        let mut ticks = 0;
        while s.step(&mut feet, &FORWARD, &c, &mut Warnings::default()) {
            for f in &mut feet {
                f.desired_pos_body_m += f.planned_rate_m_s * c.dt_s;
            }
            ticks += 1;
            assert!(ticks < 10_000, "ReturnTripod never ended");
        }
        Tripod::B
            .legs()
            .map(|l| (l, feet[l.index()].desired_pos_body_m))
    };
    let revised = with(SpecialSectionRule::Revised, FootholdRule::Arc);
    let original = with(SpecialSectionRule::Original, FootholdRule::Arc);
    let tol = revised.config().rates.arrival_tolerance_m;
    let ra = revised.config().geometry.reach_radius_m;
    for ((leg, rev), (_, orig)) in returned(&revised, SpecialSectionRule::Revised)
        .into_iter()
        .zip(returned(&original, SpecialSectionRule::Original))
    {
        let e = revised.reach(leg).centre_xy_m;
        // Revised: ahead on the reach circle (the full stride); original: at the centre.
        assert!(
            (rev.xy() - (e + nalgebra::Vector2::new(ra, 0.0))).norm() <= 2.0 * tol,
            "{leg}: {rev}"
        );
        assert!((orig.xy() - e).norm() <= 2.0 * tol, "{leg}: {orig}");
    }
    // The footholds themselves.
    let centre = with(SpecialSectionRule::Revised, FootholdRule::ReachCentre);
    for leg in LegId::ALL {
        let f = Foot::standing(revised.stance_foot_body_m(leg));
        let e = revised.reach(leg).centre_xy_m;
        let arc = place_point(
            leg,
            &f,
            &FORWARD,
            GaitProfile::Seed,
            None,
            &ctx(&revised, [true; 6]),
        );
        let mid = place_point(
            leg,
            &f,
            &FORWARD,
            GaitProfile::Seed,
            None,
            &ctx(&centre, [true; 6]),
        );
        let ra = revised.config().geometry.reach_radius_m;
        assert!(
            ((arc.xy() - e).norm() - ra).abs() < 1e-9 && arc.x > e.x,
            "{leg}: {arc}"
        );
        assert!(
            (mid.xy() - e).norm() < 1e-12 && (mid.z - arc.z).abs() < 1e-12,
            "{leg}: {mid}"
        );
    }
}

/// Feedback of the vehicle standing level on six loaded feet at their stance points (built from
/// the vehicle's own kinematics: the planner never sees the simulator).
fn measured_flat() -> hexapod_vehicle::data_link::Measured {
    use hexapod_vehicle::LegKinematics;
    let v = osu();
    let load = v.weight_n() / 6.0;
    hexapod_vehicle::data_link::Measured {
        joint_position: core::array::from_fn(|i| {
            v.legs()[i]
                .inverse(&v.stance_foot_body_m(LegId::ALL[i]))
                .unwrap()
        }),
        joint_rate: [hexapod_vehicle::JointRates(Vector3::zeros()); LEG_COUNT],
        foot_force_body_n: [Vector3::new(0.0, 0.0, -load); LEG_COUNT],
        pitch_rad: 0.0,
        roll_rad: 0.0,
        status_flags: 0,
    }
}

#[test]
fn tripod_initialize_before_normalize_falls_back_to_halt_with_a_message() {
    let mut p = Planner::new(osu());
    let m = measured_flat();
    let plan = p.step(
        &m,
        &Command {
            mode: Mode::TripodInitialize,
            axes: [0.0; 3],
            ..Command::HALT
        },
        0.01,
    );
    assert!(plan.warnings.has(Warnings::NOT_NORMALIZED));
    assert!(
        plan.feet
            .iter()
            .all(|f| f.desired_rate_body_m_s == Vector3::zeros())
    );
    assert_eq!(p.state().mode(), Mode::Halt);
    // The command is consumed: still commanding I keeps the vehicle halted.
    let plan = p.step(
        &m,
        &Command {
            mode: Mode::TripodInitialize,
            axes: [0.0; 3],
            ..Command::HALT
        },
        0.01,
    );
    assert_eq!(plan.mode, Mode::Halt);
}

#[test]
fn a_joystick_change_acts_on_the_next_tick_without_filtering() {
    let mut p = Planner::new(osu());
    let m = measured_flat();
    p.step(
        &m,
        &Command {
            mode: Mode::DualTripod,
            axes: [0.0; 3],
            ..Command::HALT
        },
        0.01,
    );
    let plan = p.step(
        &m,
        &Command {
            mode: Mode::DualTripod,
            axes: [0.0, 1.0, 0.0],
            ..Command::HALT
        },
        0.01,
    );
    assert_eq!(plan.command.u_m_s, 0.02794);
    assert_eq!(plan.body.linear_m_s.x, 0.02794);
    let plan = p.step(
        &m,
        &Command {
            mode: Mode::DualTripod,
            axes: [0.0, -1.0, 0.0],
            ..Command::HALT
        },
        0.01,
    );
    assert_eq!(plan.body.linear_m_s.x, -0.02794);
}

/// Support feet use the foothold geometry: a foot placed for a command starts on its reach
/// circle (docs/decisions.md, test vector "Foothold"; the small-radius branch is a unit test of `foothold`).
#[test]
fn support_feet_start_from_point3_footholds() {
    let v = osu();
    let e = v.reach(LegId::ALL[0]).centre_xy_m;
    let p = hexapod_planner::foothold::foothold(
        &e,
        &FORWARD,
        &e,
        v.config().geometry.reach_radius_m,
        0.5,
        -0.254,
    );
    assert_eq!(
        p,
        Point3::new(e.x + v.config().geometry.reach_radius_m, e.y, -0.254)
    );
}

/// The default profile's SpecialSection lifts its tripod only onto one that carries the body,
/// as walking does (`safeguards::tip_ahead`): with every foot down and the carrying tripod's
/// margin short, the body backs off toward it first and the tripod stays down. (Astride the
/// PhantomX's steps three step heights high, a SpecialSection lifted a tripod onto a margin
/// of 3 mm and the vehicle rolled over its edge.) The seed's lifts at once.
#[test]
fn a_default_special_section_lifts_only_onto_a_tripod_that_carries_the_body() {
    let v = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap();
    assert_eq!(v.config().gait.profile, GaitProfile::Governed);
    let margin = v.config().thresholds.static_margin_m;
    // Every foot down at its equilibrium point, the body shifted toward tripod A's side (the
    // feet shifted the other way) until B, which is to carry it, has half the margin.
    let stance = |shift_y: f64| -> [Foot; LEG_COUNT] {
        core::array::from_fn(|i| {
            let p = v.stance_foot_body_m(LegId::ALL[i]);
            Foot::standing(Point3::new(p.x, p.y + shift_y, p.z))
        })
    };
    let b_margin = |feet: &[Foot; LEG_COUNT]| {
        let pts = Tripod::B
            .legs()
            .map(|l| feet[l.index()].desired_pos_body_m.xy());
        hexapod_vehicle::polygon::static_margin_m(&pts, &nalgebra::Point2::origin()).unwrap()
    };
    let mut shift = 0.0;
    while b_margin(&stance(shift)) > 0.5 * margin {
        shift += 0.001;
    }
    let c = ctx(&v, [true; LEG_COUNT]);
    for (profile, lifts) in [(GaitProfile::Governed, false), (GaitProfile::Seed, true)] {
        let mut feet = stance(shift);
        let mut s = SpecialSection {
            state: SpecialState::LegsDown,
            ..SpecialSection::walking(Tripod::A, profile, Default::default())
        };
        let rate = s.back_off(&feet, &c);
        s.step(&mut feet, &FORWARD, &c, &mut Warnings::default());
        assert_eq!(s.state == SpecialState::LiftTripod, lifts, "{profile:?}");
        if lifts {
            assert_eq!(rate, None);
        } else {
            // Toward B's centroid.
            let rate = rate.expect("a back-off");
            let centroid = Tripod::B
                .legs()
                .iter()
                .map(|l| feet[l.index()].desired_pos_body_m.coords.xy())
                .sum::<nalgebra::Vector2<f64>>()
                / 3.0;
            assert!(
                rate.xy().dot(&centroid) > 0.0,
                "{rate:?} toward {centroid:?}"
            );
        }
    }
    // With the margin there, it lifts in the default profile too.
    let mut feet = stance(0.0);
    let mut s = SpecialSection {
        state: SpecialState::LegsDown,
        ..SpecialSection::walking(Tripod::A, GaitProfile::Governed, Default::default())
    };
    assert_eq!(s.back_off(&feet, &c), None);
    s.step(&mut feet, &FORWARD, &c, &mut Warnings::default());
    assert_eq!(s.state, SpecialState::LiftTripod);
}

/// In the default profile a foot of the returning tripod that touches ground on its way is down
/// where it stands, as in LegsDown: carried on to a foothold lower than the ground it met, it
/// was pressed into it and levered the body off its support (the PhantomX at its servos' speed
/// astride three step heights down). The others go on; in the seed's profile it goes on too.
#[test]
fn a_returning_foot_that_touches_is_down_where_it_stands_in_the_default_profile() {
    let seed = osu();
    let mut config = seed.config().clone();
    config.gait.profile = GaitProfile::Governed;
    let governed = Vehicle::from_config(config).unwrap();
    // B returning; its first foot (leg 2, RF) meets ground.
    let contact = [true, true, false, true, true, false];
    for (v, profile, down) in [
        (&governed, GaitProfile::Governed, true),
        (&seed, GaitProfile::Seed, false),
    ] {
        let mut feet = tripod_stance(v);
        let mut s = SpecialSection {
            state: SpecialState::ReturnTripod,
            ..SpecialSection::walking(
                Tripod::B,
                profile,
                hexapod_vehicle::SpecialSectionRule::Revised,
            )
        };
        let c = ctx(v, contact);
        assert!(s.step(&mut feet, &FORWARD, &c, &mut Warnings::default()));
        let rf = &feet[1];
        assert_eq!(rf.phase == FootPhase::Support, down, "{profile:?}");
        assert_eq!(rf.transfer == TransferState::Ground, down, "{profile:?}");
        assert_eq!(rf.planned_rate_m_s == Vector3::zeros(), down, "{profile:?}");
        // The other returning feet go on toward their footholds.
        for l in [LegId::ALL[2], LegId::ALL[5]] {
            let f = &feet[l.index()];
            assert_eq!(f.transfer, TransferState::Return, "{l}");
            assert!(f.planned_rate_m_s.norm() > 0.0, "{l}");
        }
    }
}
