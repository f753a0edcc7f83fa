//! Simulator step cost (issue: ticks per second on one core; target at least 50 000).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hexapod_sim::Scenario;
use hexapod_sim::sim::joint_positions;
use hexapod_vehicle::data_link::{Drives, drive_code};
use hexapod_vehicle::{LegKinematics, bundled_vehicles_dir};
use nalgebra::Vector3;

fn load(file: &str, body: &str) -> Scenario {
    let text = format!(
        "vehicle = \"{}\"\n{body}",
        bundled_vehicles_dir().join(file).display()
    );
    Scenario::from_toml_str(&text, "bench", std::path::Path::new(".")).expect("bench scenario")
}

fn step(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim_step");
    group.throughput(Throughput::Elements(1));
    for (name, file, terrain) in [
        ("osu/flat", "osu-hexapod.toml", ""),
        (
            "osu/incline",
            "osu-hexapod.toml",
            "[terrain.base]\nkind = \"incline\"\nslope_rad = 0.349\n[initial]\nfeet = \"terrain\"\n",
        ),
        ("asv/flat", "asv.toml", ""),
    ] {
        let s = load(file, terrain);
        let sim = &s.simulator;
        // Standing still on six feet.
        let mut state = s.initial_state;
        group.bench_function(format!("{name}/standing"), |b| {
            b.iter(|| {
                let (next, feedback) = sim.step(black_box(&state), Some(&Drives::STOP), 0.01);
                state = next;
                black_box(feedback)
            })
        });
        // All six support legs pushing the body forward: contacts, least squares and balance
        // all work every tick.
        let q = joint_positions(&s.initial_state);
        let push = Drives(core::array::from_fn(|i| {
            let leg = &sim.vehicle().legs()[i];
            let qd = leg
                .joint_rates(&q[i], &Vector3::new(-0.02, 0.0, 0.0))
                .expect("regular");
            core::array::from_fn(|j| drive_code(qd.0[j], leg.limits().rate[j]))
        }));
        let mut state = s.initial_state;
        let mut n = 0u32;
        group.bench_function(format!("{name}/walking"), |b| {
            b.iter(|| {
                n += 1;
                if n.is_multiple_of(500) {
                    state = s.initial_state; // stay inside the reach volumes
                }
                let (next, feedback) = sim.step(black_box(&state), Some(&push), 0.01);
                state = next;
                black_box(feedback)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
