//! Chapter 3's courses in the closed loop (`hexapod course`): a short curve driven through each
//! joystick assignment by the scripted pure-pursuit operator, and collisions counted when the
//! course leads the vehicle into an obstacle. The bundled courses load.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use hexapod_closed_loop::course::{ASSIGNMENTS, Course, bundled_courses_dir, run_course};
use hexapod_input::assignment::Assignment;

const DT: f64 = 0.01;

fn course(extra: &str) -> Course {
    let text = format!(
        "name = \"short\"\nvehicle = \"../vehicles/asv.toml\"\n[course]\ncentreline_m = [[0.0, 0.0], [2.0, 0.0], [4.0, 1.0]]\nwidth_m = 5.0\nlookahead_m = 2.0\ntime_limit_s = 200.0\n{extra}"
    );
    Course::from_toml_str(&text, "short", &bundled_courses_dir()).unwrap()
}

#[test]
fn a_short_curve_is_driven_through_each_assignment_within_its_lane() {
    // Posts 3.1 m beside the start of the lane, where the turning-centre operator turns the
    // ASV to drive sideways: clear of its corners turning in place (they sweep 3.07 m). (At
    // 2.9 m a leg hovering in its swing passes within centimetres of them.)
    let c = course(
        "[[terrain.cylinders]]\nat_m = [2.5, 3.6]\nradius_m = 0.5\nheight_m = 1.0\n[[terrain.cylinders]]\nat_m = [2.5, -3.6]\nradius_m = 0.5\nheight_m = 1.0\n",
    );
    for assignment in ASSIGNMENTS {
        let r = run_course(&c, assignment, DT).unwrap();
        println!("{r:?}");
        assert!(r.finished && !r.tipped, "{assignment:?}: {r:?}");
        assert_eq!(r.collisions, 0, "{assignment:?}: {r:?}");
        assert!(
            r.max_off_m < 1.0 && r.off_lane_fraction == 0.0,
            "{assignment:?}: {r:?}"
        );
        assert!(
            r.command_changes > 0,
            "{assignment:?}: the operator moved the stick"
        );
    }
}

/// A post taller than the ASV's belly (1.1 m) on the centreline: the body runs into it. (A
/// shorter one passes between the legs, under the body, and is no collision.)
#[test]
fn a_post_on_the_centreline_is_a_collision() {
    let c = course("[[terrain.cylinders]]\nat_m = [2.5, 0.25]\nradius_m = 0.3\nheight_m = 2.0\n");
    let r = run_course(&c, Assignment::Velocity, DT).unwrap();
    println!("{r:?}");
    assert!(r.collisions >= 1 && r.collision_ticks > 10, "{r:?}");
}

#[test]
fn the_bundled_courses_load() {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(bundled_courses_dir()).unwrap() {
        let path = entry.unwrap().path();
        let c = Course::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(c.spec.centreline_m.len() >= 2);
        assert!(
            !c.scenario.simulator.terrain().config().cylinders.is_empty(),
            "{}: obstacles",
            c.name
        );
        names.push(c.name);
    }
    names.sort();
    assert_eq!(names, ["obstacle-field", "road"]);
}
