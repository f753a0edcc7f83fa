//! The MCAP recording read back by readers we did not write: the official Python `mcap` package
//! with `mcap-ros2-support`, installed from PyPI into a private virtual environment. Every
//! message of every topic must decode to exactly the values the Rust side wrote.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use common::python;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command as Process;

use hexapod_ipc_types::topics;
use hexapod_ipc_types::*;
use hexapod_recording::recorder::Recorder;

fn stamp(k: u64, source: Source) -> Stamp {
    Stamp {
        tick: k,
        seq: 10 + k,
        t_pub_ns: 1_700_000_000_000_000_000 + k * 10_000_000,
        source: source as u32,
        flags: (k % 3) as u32,
    }
}

fn f(k: u64, i: usize) -> f64 {
    (k as f64) * 0.001 - (i as f64) * 1.25 + 0.1
}

fn v(k: u64, i: usize) -> Vec3 {
    Vec3 {
        x: f(k, i),
        y: -f(k, i + 1),
        z: f(k, i + 2) * 3.0,
    }
}

fn j(k: u64, i: usize) -> Joint3 {
    Joint3 {
        q0: f(k, i) / 7.0,
        q1: f(k, i + 3),
        q2: -f(k, i + 5),
    }
}

#[test]
fn the_official_readers_decode_every_message_to_the_values_written() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("recording-test");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("all-topics.mcap");
    let mut rec = Recorder::create(&path).unwrap();
    rec.add_topic(topics::COMMAND).unwrap();
    rec.add_topic(topics::FEEDBACK).unwrap();
    rec.add_topic(topics::PLAN).unwrap();
    rec.add_topic(topics::JOINTS).unwrap();
    rec.add_topic(topics::KEY).unwrap();
    rec.add_topic(topics::EVENT).unwrap();
    rec.add_topic(topics::STATUS).unwrap();
    rec.add_topic(topics::TRUTH).unwrap();
    let mut meta = BTreeMap::new();
    meta.insert("version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
    rec.metadata("software", meta).unwrap();
    let vehicle =
        std::fs::read(hexapod_vehicle::bundled_vehicles_dir().join("osu-hexapod.toml")).unwrap();
    rec.attach("vehicle.toml", "application/toml", &vehicle, 1)
        .unwrap();

    let mut expected = String::new();
    let mut push = |rec: &mut Recorder<_>, topic: &str, json: String, s: &Stamp, log: u64| {
        expected.push_str(&format!(
            "{{\"topic\":\"/{topic}\",\"log_time\":{log},\"publish_time\":{},\"sequence\":{},\"msg\":{json}}}\n",
            s.t_pub_ns,
            s.seq as u32
        ));
        let _ = rec;
    };
    // 300 ticks over 3 s of log time: chunks are flushed on the way.
    for k in 0..300u64 {
        let log = 1_700_000_000_000_000_000 + k * 10_000_000 + 5_000;
        let c = Command {
            stamp: stamp(k, Source::Input),
            mode: b"HNIDO"[(k % 5) as usize],
            sub_mode: 0,
            leg: (k % 7) as u8,
            deadman: (k % 2) as u8,
            axes: [f(k, 0), -f(k, 1), f(k, 2) / 3.0],
            step_height_m: f(k, 3).abs() / 10.0,
            stick: [f(k, 4), f(k, 5), -f(k, 6)],
            assignment: (1 + k % 3) as u8,
            driver: (k % 4) as u8,
            heading_set_rad: f(k, 7),
        };
        rec.write(topics::COMMAND, &c, log).unwrap();
        push(&mut rec, "command", c.to_json(), &c.stamp, log);
        let mut words = [0u16; 72];
        words
            .iter_mut()
            .enumerate()
            .for_each(|(i, w)| *w = ((k as u16).wrapping_mul(31) + i as u16) & 0x3FF);
        let fb = Feedback {
            stamp: stamp(k, Source::Link),
            joint_position: core::array::from_fn(|i| j(k, i)),
            joint_rate: core::array::from_fn(|i| j(k + 1, i)),
            foot_force_body_n: core::array::from_fn(|i| v(k, i)),
            pitch_rad: f(k, 9) / 100.0,
            roll_rad: -f(k, 8) / 100.0,
            status_flags: (k % 8) as u32,
            words,
            link_dropped_frames: k / 50,
            link_skipped_bytes: k * 3,
        };
        rec.write(topics::FEEDBACK, &fb, log + 1).unwrap();
        push(&mut rec, "feedback", fb.to_json(), &fb.stamp, log + 1);
        let plan = Plan {
            stamp: stamp(k, Source::Planner),
            command_seq: 10 + k,
            feedback_seq: 10 + k,
            mode: b'D',
            normalized: 1,
            special_section: (k % 11 == 0) as u8,
            has_stability: 1,
            warnings: (k % 5) as u32,
            feet: core::array::from_fn(|i| FootPlan {
                desired_pos_body_m: v(k, i),
                desired_rate_body_m_s: v(k + 2, i),
                phase: (i % 2) as u8,
                transfer: ((k as usize + i) % 4) as u8,
                contact: ((k as usize + i) % 2) as u8,
            }),
            body_linear_m_s: v(k, 1),
            body_angular_rad_s: v(k, 2),
            command_velocity: v(k, 3),
            static_margin_m: f(k, 4),
            esm_m: f(k, 5),
            special_count: k / 11,
            interchange_count: k / 7,
            odometry: v(k, 6),
            has_osp: 0,
            osp_ab_m: [f(k, 1), f(k, 2), f(k, 3), f(k, 4)],
            boundary_count: (k % 7) as u8,
            boundary_legs: core::array::from_fn(|i| ((k as usize + i) % 6) as u8),
            energy_level_m: core::array::from_fn(|i| f(k, i + 7)),
            critical_feet: (k % 64) as u8,
            selected_leg: (k % 7) as u8,
            governor_cut: k as f64 / 100.0,
            step_height_m: f(k, 6).abs() / 10.0,
            lost_foot_count: k / 13,
            refused_leg: (k % 7) as u8,
            refusal: (k % 7) as u8,
            refusal_margin_m: f(k, 8) / 10.0,
            t_in_ns: 1_000 + k,
        };
        rec.write(topics::PLAN, &plan, log + 2).unwrap();
        push(&mut rec, "plan", plan.to_json(), &plan.stamp, log + 2);
        let joints = Joints {
            stamp: stamp(k, Source::Servo),
            plan_seq: 10 + k,
            feedback_seq: 10 + k,
            joint_rate: core::array::from_fn(|i| j(k + 3, i)),
            drives: core::array::from_fn(|i| (100 + i + k as usize % 50) as u8),
            rate_limited: (k % 64) as u8,
            at_joint_limit: 0,
            singular: 0,
            enabled: 1,
            t_in_ns: 2_000 + k,
            goal_position: core::array::from_fn(|i| j(k + 5, i)),
            goal_rate: core::array::from_fn(|i| j(k + 7, i)),
        };
        rec.write(topics::JOINTS, &joints, log + 3).unwrap();
        push(&mut rec, "joints", joints.to_json(), &joints.stamp, log + 3);
        let truth = Truth {
            stamp: stamp(k, Source::Sim),
            position_world_m: v(k, 0),
            yaw_rad: f(k, 1),
            pitch_rad: f(k, 2) / 50.0,
            roll_rad: f(k, 3) / 50.0,
            feet_world_m: core::array::from_fn(|i| v(k + 4, i)),
            contact: core::array::from_fn(|i| ((k as usize + i) % 2) as u8),
            force_n: core::array::from_fn(|i| 400.0 + f(k, i)),
            slipped: [0; 6],
            tipped_over: 0,
            collision: (k % 4) as u8,
        };
        rec.write(topics::TRUTH, &truth, log + 4).unwrap();
        push(&mut rec, "truth", truth.to_json(), &truth.stamp, log + 4);
        if k % 50 == 0 {
            let key = Key {
                stamp: stamp(k, Source::Display),
                code: 'N' as u32 + k as u32 % 3,
            };
            rec.write(topics::KEY, &key, log + 5).unwrap();
            push(&mut rec, "key", key.to_json(), &key.stamp, log + 5);
            let mut text = [0u8; 64];
            text[..5].copy_from_slice(b"tick ");
            let ev = Event {
                stamp: stamp(k, Source::Launcher),
                kind: 1,
                service: 2,
                value: -(k as i64),
                text,
            };
            rec.write(topics::EVENT, &ev, log + 6).unwrap();
            push(&mut rec, "event", ev.to_json(), &ev.stamp, log + 6);
            let st = Status {
                stamp: stamp(k, Source::Planner),
                service: 2,
                state: 1,
                restarts: 0,
                deadline_misses: k / 100,
                dropped: 0,
                bus_round_trip_ns: 900 + k,
                bus_timeouts: k / 50,
                bus_bad_checksums: k / 70,
                bus_servo_errors: k / 90,
            };
            rec.write(topics::STATUS, &st, log + 7).unwrap();
            push(&mut rec, "status", st.to_json(), &st.stamp, log + 7);
        }
    }
    let count = rec.message_count();
    rec.finish().unwrap();
    let expected_path = dir.join("expected.jsonl");
    std::fs::write(&expected_path, expected).unwrap();

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/check_mcap.py");
    let out = Process::new(python())
        .arg(script)
        .arg(&path)
        .arg(&expected_path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    common::assert_success(&out);
    assert!(
        stdout.starts_with(&format!("OK {count} messages, 8 channels")),
        "{stdout}"
    );
    assert!(
        stdout.contains("software") && stdout.contains("vehicle.toml"),
        "{stdout}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
