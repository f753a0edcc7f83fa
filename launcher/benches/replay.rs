//! `hexapod replay --check` throughput: loading a golden recording, and checking it (planner and
//! servo re-run on every tick, every output compared). Target: at least 200 000 ticks/s.
#![allow(missing_docs, clippy::unwrap_used)]

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hexapod_launcher::replay::Recording;
use hexapod_recording::recording::RecordedRun;

fn replay(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../recordings/golden/walk-short.mcap");
    let run = RecordedRun::load(&path).unwrap();
    let recording = Recording::from_run(&run).unwrap();
    let ticks = recording.plans().len() as u64;
    let mut g = c.benchmark_group("replay");
    g.throughput(Throughput::Elements(ticks));
    g.bench_function("load walk-short", |b| {
        b.iter(|| RecordedRun::load(black_box(&path)).unwrap())
    });
    g.bench_function("check walk-short", |b| {
        b.iter(|| black_box(&recording).check().unwrap())
    });
    g.finish();
}

criterion_group!(benches, replay);
criterion_main!(benches);
