//! Shared helpers for the simulator's tests: scenarios from inline TOML and a Cartesian
//! "servo" that turns foot rates into drive codes through the vehicle's inverse Jacobian.
#![allow(dead_code)]

use hexapod_sim::sim::joint_positions;
use hexapod_sim::{Scenario, SimState, Simulator};
use hexapod_vehicle::data_link::{Drives, drive_code};
use hexapod_vehicle::{LEG_COUNT, LegKinematics, bundled_vehicles_dir};
use nalgebra::Vector3;

/// The tick of every test.
pub const DT: f64 = 0.01;

/// A scenario on a bundled vehicle file from inline TOML (without the `vehicle` key).
pub fn scenario(vehicle_file: &str, body: &str) -> Scenario {
    let text = format!(
        "vehicle = \"{}\"\n{body}",
        bundled_vehicles_dir().join(vehicle_file).display()
    );
    Scenario::from_toml_str(&text, "test scenario", std::path::Path::new("."))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Drive codes that move each foot at the given body-frame rate (zero rate = stop).
pub fn drives_for(
    sim: &Simulator,
    state: &SimState,
    foot_rate_body_m_s: &[Vector3<f64>; LEG_COUNT],
) -> Drives {
    let q = joint_positions(state);
    Drives(core::array::from_fn(|i| {
        let leg = &sim.vehicle().legs()[i];
        let qd = leg
            .joint_rates(&q[i], &foot_rate_body_m_s[i])
            .expect("regular leg");
        core::array::from_fn(|j| drive_code(qd.0[j], leg.limits().rate[j]))
    }))
}

/// One foot at `rate`, the others stopped.
pub fn one_foot(leg_index: usize, rate: Vector3<f64>) -> [Vector3<f64>; LEG_COUNT] {
    let mut r = [Vector3::zeros(); LEG_COUNT];
    r[leg_index] = rate;
    r
}

/// Sum of the measured vertical loads (-F_z of the decoded body-frame foot forces).
pub fn measured_total_load_n(
    sim: &Simulator,
    feedback: &hexapod_vehicle::data_link::FeedbackWords,
) -> f64 {
    let m = sim.scales().decode(feedback);
    m.foot_force_body_n.iter().map(|f| -f.z).sum()
}
