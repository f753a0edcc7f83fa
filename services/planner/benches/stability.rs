//! Stability cost (issue: ESM per call under 2 us; OSP search under 1 ms).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hexapod_planner::stability::{OspParams, SupportBoundary, find_optimum};
use hexapod_vehicle::{LegId, Vehicle, bundled_vehicles_dir};
use nalgebra::{Point3, Vector2};

fn stability(c: &mut Criterion) {
    let v = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).expect("osu");
    let slope = 20f64.to_radians().tan();
    // The seed's 20 deg incline with the body level, six feet down (Figure 5.21).
    let six: Vec<Point3<f64>> = LegId::ALL
        .iter()
        .map(|&l| {
            let p = v.stance_foot_body_m(l);
            Point3::new(p.x, p.y, p.z + p.x * slope)
        })
        .collect();
    let tripod: Vec<Point3<f64>> = hexapod_vehicle::Tripod::A
        .legs()
        .iter()
        .map(|&l| v.stance_foot_body_m(l))
        .collect();
    let cg = Point3::origin();
    c.bench_function("esm/six_feet_incline/build_and_evaluate", |b| {
        b.iter(|| {
            let s = SupportBoundary::new(black_box(&six), &cg, 0.0, 0.0).expect("boundary");
            black_box(s.esm_m(&Vector2::zeros()))
        })
    });
    let s = SupportBoundary::new(&six, &cg, 0.0, 0.0).expect("boundary");
    c.bench_function("esm/six_feet_incline/evaluate", |b| {
        b.iter(|| black_box(s.esm_m(black_box(&Vector2::new(0.01, 0.02)))))
    });
    let params = OspParams::from_config(&v.config().stabilization);
    c.bench_function("osp/six_feet_incline", |b| {
        b.iter(|| {
            let s = SupportBoundary::new(black_box(&six), &cg, 0.0, 0.0).expect("boundary");
            black_box(find_optimum(&s, Vector2::zeros(), &params))
        })
    });
    c.bench_function("osp/tripod_level", |b| {
        b.iter(|| {
            let s = SupportBoundary::new(black_box(&tripod), &cg, 0.0, 0.0).expect("boundary");
            black_box(find_optimum(&s, Vector2::new(0.05, -0.03), &params))
        })
    });
}

criterion_group!(benches, stability);
criterion_main!(benches);
