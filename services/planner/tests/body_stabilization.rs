//! Body Stabilization's state machine (AX 8.6): Stop, Calculate, MoveBody at the stabilization
//! speed in the body plane, arrival within the tolerance, early stop at a kinematic limit.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use hexapod_planner::context::Context;
use hexapod_planner::foot::Foot;
use hexapod_planner::modes::body_stabilization::{BodyStabilization, StabilizeState};
use hexapod_planner::modes::{ModePlanner, ModeTick, Outcome};
use hexapod_planner::stability::{OspParams, SupportBoundary, find_optimum};
use hexapod_planner::{Command, Mode};
use hexapod_planner::{Warnings, foot};
use hexapod_vehicle::body_motion::PlanarVelocity;
use hexapod_vehicle::{LEG_COUNT, LegId, Vehicle, bundled_vehicles_dir};
use nalgebra::{Point3, Vector2};

fn osu() -> Vehicle {
    Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap()
}

fn ctx(v: &Vehicle) -> Context<'_> {
    Context {
        push_n: [0.0; hexapod_vehicle::LEG_COUNT],
        vehicle: v,
        contact: [true; LEG_COUNT],
        load_n: [200.0; LEG_COUNT],
        actual_pos_body_m: core::array::from_fn(|i| v.stance_foot_body_m(LegId::ALL[i])),
        pitch_rad: 0.0,
        roll_rad: 0.0,
        dt_s: 0.01,
        step_height_m: v.config().gait.step_height_m,
    }
}

/// Six support feet, each at its stance point shifted by `dx[i]` R_A along X.
fn feet(v: &Vehicle, dx: [f64; LEG_COUNT]) -> [Foot; LEG_COUNT] {
    let ra = v.config().geometry.reach_radius_m;
    core::array::from_fn(|i| {
        let mut p = v.stance_foot_body_m(LegId::ALL[i]);
        p.x += dx[i] * ra;
        Foot::standing(p)
    })
}

fn run(
    v: &Vehicle,
    mut f: [Foot; LEG_COUNT],
) -> (BodyStabilization, Warnings, usize, [Foot; LEG_COUNT]) {
    let mut s = BodyStabilization::default();
    s.enter(&f);
    let mut w = Warnings::default();
    let c = ctx(v);
    let command = Command::new(Mode::Optimize, [0.0; 3]);
    let tick = ModeTick {
        command: &command,
        velocity: PlanarVelocity::default(),
        radius_m: &[0.0; LEG_COUNT],
        past_radius_m: &[0.0; LEG_COUNT],
        critical: &[false; LEG_COUNT],
        normalized: true,
    };
    for t in 0..100_000 {
        let Outcome { body, done, .. } = s.step(&tick, &mut f, &c, &mut w);
        if s.state == StabilizeState::MoveBody && !done {
            let speed = body.linear_m_s.norm();
            assert!(
                speed <= v.config().stabilization.speed_m_s + 1e-12 && body.linear_m_s.z == 0.0
            );
        }
        foot::mix(&mut f, &body, c.dt_s);
        if done {
            return (s, w, t, f);
        }
    }
    panic!("did not finish");
}

#[test]
fn the_body_moves_to_the_osp_at_the_stabilization_speed_and_stops_within_the_tolerance() {
    let v = osu();
    // Every foot 0.4 R_A ahead of its equilibrium: the OSP lies ahead.
    let start = feet(&v, [0.4; LEG_COUNT]);
    let support: Vec<Point3<f64>> = start.iter().map(|f| f.desired_pos_body_m).collect();
    let b = SupportBoundary::new(&support, &Point3::origin(), 0.0, 0.0).unwrap();
    let osp = find_optimum(
        &b,
        Vector2::zeros(),
        &OspParams::from_config(&v.config().stabilization),
    );
    let (s, w, ticks, end) = run(&v, start);
    assert!(!w.has(Warnings::BODY_LIMIT));
    let moved = s.present_ab_m;
    assert!((moved - osp.ab_m).norm() <= v.config().stabilization.arrival_tolerance_m);
    // The feet moved back by the body's displacement (they stay on the ground).
    let shift = start[0].desired_pos_body_m - end[0].desired_pos_body_m;
    assert!((shift.xy() - moved).norm() < 1e-9);
    // At 0.6 in/s: the time it takes, give or take the Stop and Calculate ticks.
    let expected = (osp.ab_m.norm() - v.config().stabilization.arrival_tolerance_m)
        / v.config().stabilization.speed_m_s
        / 0.01;
    assert!(
        (ticks as f64 - expected).abs() < 5.0,
        "{ticks} ticks, expected about {expected}"
    );
}

#[test]
fn it_stops_early_at_a_kinematic_limit() {
    let v = osu();
    // Front and rear feet well ahead, the middle pair far behind: reaching the OSP would push
    // the middle feet out of their reach circles.
    let (s, w, _, end) = run(&v, feet(&v, [0.9, 0.9, -0.95, -0.95, 0.9, 0.9]));
    assert!(w.has(Warnings::BODY_LIMIT));
    let osp = s.osp_ab_m.unwrap();
    assert!(
        (osp - s.present_ab_m).norm() > v.config().stabilization.arrival_tolerance_m,
        "it stopped short of the OSP"
    );
    for leg in LegId::ALL {
        assert!(
            v.reach(leg)
                .radius_fraction(&end[leg.index()].desired_pos_body_m)
                <= 1.0 + 1e-9,
            "{leg} left its reach circle"
        );
    }
}
