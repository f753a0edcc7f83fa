//! Planner step cost (issue: report the planner step cost).

use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use hexapod_planner::{Command, ManualSub, Mode, Planner};
use hexapod_vehicle::data_link::Measured;
use hexapod_vehicle::{JointRates, LEG_COUNT, LegId, LegKinematics, Vehicle, bundled_vehicles_dir};
use nalgebra::Vector3;

/// More than this machine's caches (a cloud vCPU's share of L3 is a few MB).
const EVICT_BYTES: usize = 32 << 20;

fn standing(v: &Vehicle) -> Measured {
    Measured {
        joint_position: core::array::from_fn(|i| {
            v.legs()[i]
                .inverse(&v.stance_foot_body_m(LegId::ALL[i]))
                .expect("stance")
        }),
        joint_rate: [JointRates(Vector3::zeros()); LEG_COUNT],
        foot_force_body_n: [Vector3::new(0.0, 0.0, -v.weight_n() / 6.0); LEG_COUNT],
        pitch_rad: 0.0,
        roll_rad: 0.0,
        status_flags: 0,
    }
}

fn planner(c: &mut Criterion) {
    let v = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).expect("osu");
    let m = standing(&v);
    let mut p = Planner::new(v.clone());
    c.bench_function("planner_step/halt", |b| {
        b.iter(|| black_box(p.step(black_box(&m), &Command::HALT, 0.01)))
    });
    // Dual Tripod on six loaded feet with full stick: SupportPhase, foothold, mixing, ESM.
    let walk = Command {
        mode: Mode::DualTripod,
        axes: [0.3, 0.9, 0.2],
        ..Command::HALT
    };
    let mut p = Repeated::new(&v);
    c.bench_function("planner_step/dual_tripod", |b| b.iter(|| p.step(&m, &walk)));
    // The same step as the graph runs it: once a millisecond, after other processes ran on its
    // core, its caches cold. Between steps (untimed) a buffer larger than the caches is
    // written through, evicting the planner's code and data.
    let mut evict = vec![0u8; EVICT_BYTES];
    step_after(
        c,
        "planner_step/dual_tripod_cold_cache",
        &v,
        &m,
        &walk,
        || {
            for line in evict.chunks_mut(64) {
                line[0] = line[0].wrapping_add(1);
            }
        },
    );
    // What a graph's step pays that a loop of steps does not, one cause at a time. Between
    // steps (untimed): a system call that gives the CPU up and gets it straight back (the
    // spin of a waiting service), then a round trip through another process on the same CPU
    // (a hop of the control path: the CPU runs another address space meanwhile).
    let name = "planner_step/dual_tripod_after_syscall";
    step_after(c, name, &v, &m, &walk, std::thread::yield_now);
    if let Some(mut other) = OtherProcess::on_this_cpu() {
        let name = "planner_step/dual_tripod_after_process_switch";
        step_after(c, name, &v, &m, &walk, || other.round_trip());
    }
    // Precision Footing: every safeguard runs each tick (critical feet, UNSTABLE two ticks
    // ahead, the limits one tick ahead).
    for (name, command) in [
        (
            "planner_step/foot_control",
            Command {
                leg: Some(LegId::ALL[0]),
                ..Command::new(Mode::FootControl, [0.2, 0.5, 0.3])
            },
        ),
        (
            "planner_step/linear_motion",
            Command::new(Mode::LinearMotion, [0.2, 0.5, 0.1]),
        ),
        (
            "planner_step/manual_tripod",
            Command {
                sub_mode: Some(ManualSub::Transfer),
                ..Command::new(Mode::ManualTripod, [0.2, 0.5, 0.3])
            },
        ),
    ] {
        let mut p = Repeated::new(&v);
        c.bench_function(name, |b| b.iter(|| p.step(&m, &command)));
    }
}

/// A planner stepped again and again, started afresh every 300 steps (walking on, it would
/// leave its reach circles).
struct Repeated {
    vehicle: Vehicle,
    planner: Planner,
    steps: u32,
}

impl Repeated {
    fn new(vehicle: &Vehicle) -> Repeated {
        Repeated {
            vehicle: vehicle.clone(),
            planner: Planner::new(vehicle.clone()),
            steps: 0,
        }
    }

    fn step(&mut self, m: &Measured, command: &Command) {
        self.steps += 1;
        if self.steps.is_multiple_of(300) {
            self.planner = Planner::new(self.vehicle.clone());
        }
        black_box(self.planner.step(black_box(m), command, 0.01));
    }
}

/// The step `name`, with `before` done (untimed) before each one.
fn step_after(
    c: &mut Criterion,
    name: &str,
    v: &Vehicle,
    m: &Measured,
    command: &Command,
    mut before: impl FnMut(),
) {
    let mut p = Repeated::new(v);
    c.bench_function(name, |b| {
        b.iter_batched(
            &mut before,
            |()| p.step(m, command),
            BatchSize::PerIteration,
        )
    });
}

/// `cat` on the bench's CPU: one byte there and back is a switch to another process and back.
struct OtherProcess {
    child: std::process::Child,
    byte: [u8; 1],
}

impl OtherProcess {
    /// Pins this thread to the CPU it is on (the child inherits it) and starts `cat`; `None`
    /// where either cannot be done (the variant is then left out).
    fn on_this_cpu() -> Option<OtherProcess> {
        let me = nix::unistd::Pid::from_raw(0);
        let cpu = (0..nix::sched::CpuSet::count()).find(|&c| {
            nix::sched::sched_getaffinity(me).is_ok_and(|s| s.is_set(c).unwrap_or(false))
        })?;
        let mut one = nix::sched::CpuSet::new();
        one.set(cpu).ok()?;
        nix::sched::sched_setaffinity(me, &one).ok()?;
        let child = std::process::Command::new("cat")
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .ok()?;
        Some(OtherProcess { child, byte: [0] })
    }

    fn round_trip(&mut self) {
        use std::io::{Read as _, Write as _};
        let (Some(to), Some(from)) = (self.child.stdin.as_mut(), self.child.stdout.as_mut()) else {
            return;
        };
        if to.write_all(&self.byte).is_ok() {
            let _ = from.read_exact(&mut self.byte);
        }
    }
}

impl Drop for OtherProcess {
    fn drop(&mut self) {
        drop(self.child.stdin.take()); // cat sees the end of its input and exits
        let _ = self.child.wait();
    }
}

criterion_group!(benches, planner);
criterion_main!(benches);
