//! Cost per call of the leg kinematics (issue: FK, IK and Jacobian), for both vehicle files.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hexapod_vehicle::{LegId, LegKinematics, Vehicle, bundled_vehicles_dir};

fn kinematics(c: &mut Criterion) {
    for file in ["osu-hexapod.toml", "asv.toml"] {
        let vehicle = Vehicle::load(bundled_vehicles_dir().join(file)).expect("bundled vehicle");
        let leg = vehicle.leg(LegId::ALL[0]);
        let targets = vehicle.reach(LegId::ALL[0]).grid(3, 8, 3);
        let joints: Vec<_> = targets
            .iter()
            .map(|p| leg.inverse(p).expect("reachable"))
            .collect();
        let n = targets.len();
        let name = file.trim_end_matches(".toml");
        let mut i = 0usize;
        c.bench_function(&format!("{name}/forward"), |b| {
            b.iter(|| {
                i = (i + 1) % n;
                black_box(leg.forward(black_box(&joints[i])))
            })
        });
        c.bench_function(&format!("{name}/inverse"), |b| {
            b.iter(|| {
                i = (i + 1) % n;
                black_box(leg.inverse(black_box(&targets[i])))
            })
        });
        c.bench_function(&format!("{name}/jacobian"), |b| {
            b.iter(|| {
                i = (i + 1) % n;
                black_box(leg.jacobian(black_box(&joints[i])))
            })
        });
        c.bench_function(&format!("{name}/inverse_jacobian"), |b| {
            b.iter(|| {
                i = (i + 1) % n;
                black_box(leg.inverse_jacobian(black_box(&joints[i])))
            })
        });
    }
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
