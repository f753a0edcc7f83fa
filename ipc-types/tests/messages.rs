//! Message definitions and CDR: exact bytes, round trips of every topic type, schema text, and
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing
//! clear errors on bad bytes.

use hexapod_ipc_types::cdr::CdrError;
use hexapod_ipc_types::*;

fn stamp(k: u64) -> Stamp {
    Stamp {
        tick: 1000 + k,
        seq: 7 + k,
        t_pub_ns: 123_456_789_000 + k,
        source: 2,
        flags: 0x8000_0001,
    }
}

#[test]
fn a_stamp_is_plain_little_endian_cdr() {
    let bytes = stamp(0).to_cdr();
    let mut want = vec![0x00, 0x01, 0x00, 0x00];
    want.extend(1000u64.to_le_bytes());
    want.extend(7u64.to_le_bytes());
    want.extend(123_456_789_000u64.to_le_bytes());
    want.extend(2u32.to_le_bytes());
    want.extend(0x8000_0001u32.to_le_bytes());
    assert_eq!(bytes, want);
}

#[test]
fn fields_are_aligned_to_their_size() {
    // Key: a 32-byte stamp, then a u32 (no padding needed); Command: stamp, four u8, then
    // f64s aligned to 8 (4 bytes of padding after the u8s).
    let key = Key {
        stamp: stamp(1),
        code: 'N' as u32,
    }
    .to_cdr();
    assert_eq!(key.len(), 4 + 32 + 4);
    let cmd = Command {
        stamp: stamp(2),
        mode: b'D',
        sub_mode: 0,
        leg: 3,
        deadman: 1,
        axes: [0.5, -1.0, 0.25],
        step_height_m: 0.0635,
        stick: [0.5, -1.0, 0.25],
        assignment: 2,
        driver: 3,
        heading_set_rad: 0.5,
    };
    let bytes = cmd.to_cdr();
    // ... assignment and driver, then the heading aligned to 8.
    assert_eq!(bytes.len(), 4 + 32 + 4 + 4 + 24 + 8 + 24 + 2 + 6 + 8);
    assert_eq!(&bytes[bytes.len() - 16..bytes.len() - 14], &[2, 3]);
    assert_eq!(&bytes[bytes.len() - 8..], &0.5f64.to_le_bytes());
    assert_eq!(&bytes[4 + 32..4 + 36], &[b'D', 0, 3, 1]);
    assert_eq!(&bytes[4 + 36..4 + 40], &[0, 0, 0, 0]);
    assert_eq!(Command::from_cdr(&bytes).unwrap(), cmd);
}

fn filled<T: RosMessage + PartialEq + core::fmt::Debug>(m: T) {
    let bytes = m.to_cdr();
    assert_eq!(T::from_cdr(&bytes).unwrap(), m, "{}", T::NAME);
    // Truncation anywhere is an error, never a panic.
    for cut in [0, 3, 4, bytes.len() / 2, bytes.len() - 1] {
        assert!(
            T::from_cdr(&bytes[..cut]).is_err(),
            "{} cut at {cut}",
            T::NAME
        );
    }
}

#[test]
fn every_topic_type_round_trips() {
    let v = |k: f64| Vec3 {
        x: k,
        y: -2.0 * k,
        z: 0.5 + k,
    };
    let j = |k: f64| Joint3 {
        q0: k,
        q1: 1.0 - k,
        q2: -k,
    };
    let mut words = [0u16; 72];
    words
        .iter_mut()
        .enumerate()
        .for_each(|(i, w)| *w = (i as u16 * 37) & 0x3FF);
    filled(Feedback {
        stamp: stamp(3),
        joint_position: core::array::from_fn(|i| j(i as f64 * 0.1)),
        joint_rate: core::array::from_fn(|i| j(-(i as f64))),
        foot_force_body_n: core::array::from_fn(|i| v(100.0 + i as f64)),
        pitch_rad: 0.01,
        roll_rad: -0.02,
        status_flags: 5,
        words,
        link_dropped_frames: 2,
        link_skipped_bytes: 300,
    });
    filled(Plan {
        stamp: stamp(4),
        command_seq: 41,
        feedback_seq: 40,
        mode: b'D',
        normalized: 1,
        special_section: 0,
        has_stability: 1,
        warnings: 0x100,
        feet: core::array::from_fn(|i| FootPlan {
            desired_pos_body_m: v(i as f64),
            desired_rate_body_m_s: v(0.01 * i as f64),
            phase: (i % 2) as u8,
            transfer: (i % 4) as u8,
            contact: 1,
        }),
        body_linear_m_s: v(0.02),
        body_angular_rad_s: v(0.0),
        command_velocity: v(0.03),
        static_margin_m: 0.26,
        esm_m: 0.07,
        special_count: 1,
        interchange_count: 12,
        odometry: v(3.0),
        has_osp: 1,
        osp_ab_m: [0.1, 0.0, 0.05, 0.0],
        boundary_count: 3,
        boundary_legs: [0, 3, 4, 0, 0, 0],
        energy_level_m: [0.07, 0.09, 0.12, 0.0, 0.0, 0.0],
        critical_feet: 0b11001,
        selected_leg: 2,
        governor_cut: 0.25,
        step_height_m: 0.0508,
        lost_foot_count: 2,
        refused_leg: 4,
        refusal: 5,
        refusal_margin_m: 0.061,
        t_in_ns: 123_456_789,
    });
    filled(Joints {
        stamp: stamp(5),
        plan_seq: 41,
        feedback_seq: 40,
        joint_rate: core::array::from_fn(|i| j(i as f64)),
        drives: core::array::from_fn(|i| 120 + i as u8),
        rate_limited: 0b10,
        at_joint_limit: 0,
        singular: 0,
        enabled: 1,
        t_in_ns: 123_456_999,
        goal_position: core::array::from_fn(|i| j(0.1 * i as f64)),
        goal_rate: core::array::from_fn(|i| j(1.0 + i as f64)),
    });
    filled(Truth {
        stamp: stamp(6),
        position_world_m: v(1.0),
        yaw_rad: 0.3,
        pitch_rad: 0.0,
        roll_rad: 0.01,
        feet_world_m: core::array::from_fn(|i| v(i as f64)),
        contact: [1, 0, 0, 1, 1, 0],
        force_n: [445.0, 0.0, 0.0, 445.0, 445.0, 0.0],
        slipped: [0; 6],
        tipped_over: 0,
        collision: 0b10,
    });
    let mut text = [0u8; 64];
    text[..7].copy_from_slice(b"restart");
    filled(Event {
        stamp: stamp(7),
        kind: 3,
        service: 2,
        value: -9,
        text,
    });
    filled(Status {
        stamp: stamp(8),
        service: 4,
        state: 1,
        restarts: 0,
        deadline_misses: 2,
        dropped: 0,
        bus_round_trip_ns: 412_000,
        bus_timeouts: 3,
        bus_bad_checksums: 1,
        bus_servo_errors: 2,
    });
    filled(Key {
        stamp: stamp(9),
        code: 'D' as u32,
    });
}

#[test]
fn schemas_are_ros2msg_with_their_dependencies() {
    let s = Plan::schema();
    assert!(
        s.starts_with("hexapod_msgs/Stamp stamp\nuint64 command_seq\n"),
        "{s}"
    );
    assert!(s.contains("hexapod_msgs/FootPlan[6] feet\n"));
    assert!(s.contains("float64[4] osp_ab_m\n"));
    let sep = format!("{}\nMSG: ", "=".repeat(80));
    for dep in [
        "hexapod_msgs/Stamp",
        "hexapod_msgs/Vec3",
        "hexapod_msgs/FootPlan",
    ] {
        assert_eq!(
            s.matches(&format!("{sep}{dep}\n")).count(),
            1,
            "{dep} once in\n{s}"
        );
    }
    assert!(s.contains("MSG: hexapod_msgs/Stamp\nuint64 tick\nuint64 seq\nuint64 t_pub_ns\nuint32 source\nuint32 flags\n"));
    assert!(!s.contains("MSG: hexapod_msgs/Plan"));
    assert!(Feedback::schema().contains("uint16[72] words\n"));
    assert_eq!(
        Stamp::schema(),
        "uint64 tick\nuint64 seq\nuint64 t_pub_ns\nuint32 source\nuint32 flags\n"
    );
    // Every topic names its schema.
    assert_eq!(topics::ALL.len(), 11);
    assert!(topics::ALL.iter().all(
        |t| t.schema_name.starts_with("hexapod_msgs/") && (t.schema)().contains("Stamp stamp")
    ));
    assert_eq!(topics::PLAN.service_name(), "hexapod/plan");
    assert_eq!(topics::PLAN.schema(), "hexapod_msgs/Plan");
}

#[test]
fn bad_bytes_are_errors() {
    assert!(matches!(
        Key::from_cdr(&[0x01, 0x00, 0x00, 0x00]),
        Err(CdrError::Encapsulation(_))
    ));
    assert!(matches!(
        Key::from_cdr(&[]),
        Err(CdrError::Truncated { .. })
    ));
    let mut long = Key {
        stamp: stamp(0),
        code: 1,
    }
    .to_cdr();
    long.extend([0u8; 16]);
    assert!(matches!(Key::from_cdr(&long), Err(CdrError::Trailing(16))));
}

#[test]
fn messages_are_fixed_size_and_copy() {
    // Zero-copy payloads have no heap: their size is a constant.
    assert_eq!(core::mem::size_of::<Stamp>(), 32);
    assert!(core::mem::size_of::<Feedback>() < 4096);
    let a = Truth::default();
    let b = a;
    assert_eq!(a, b);
}

#[test]
fn json_has_every_field_in_shortest_round_trip_form() {
    let k = Key {
        stamp: stamp(1),
        code: 68,
    };
    assert_eq!(
        k.to_json(),
        r#"{"stamp":{"tick":1001,"seq":8,"t_pub_ns":123456789001,"source":2,"flags":2147483649},"code":68}"#
    );
    let v = Vec3 {
        x: 0.1,
        y: -2.5e-7,
        z: 3.0,
    };
    assert_eq!(v.to_json(), r#"{"x":0.1,"y":-0.00000025,"z":3}"#);
}

/// A recording made before a field was appended to a message reads with that field zero; one of
/// today's version reads strictly; a schema that is not a prefix is not taken for an older one.
#[test]
fn an_older_version_of_a_message_reads_with_its_missing_fields_zero() {
    let today = Plan::schema();
    // The Plan before `governor_cut` (and the later fields) was appended: its own definition
    // without the last lines.
    let own = Plan::own_definition();
    let old_own = own
        .strip_suffix(concat!(
            "float64 governor_cut\nfloat64 step_height_m\nuint64 lost_foot_count\n",
            "uint8 refused_leg\nuint8 refusal\nfloat64 refusal_margin_m\nuint64 t_in_ns\n"
        ))
        .unwrap();
    let old_schema = today.replacen(&own, old_own, 1);
    assert!(Plan::is_older_definition(&old_schema));
    assert!(!Plan::is_older_definition(&today), "today's is not older");
    assert!(!Plan::is_older_definition("uint8 something_else\n"));
    // Its bytes: today's encoding without the last seven fields (three of 8 bytes, two of 1
    // padded to 8, and two of 8).
    let plan = Plan {
        governor_cut: 0.5,
        step_height_m: 0.06,
        lost_foot_count: 2,
        refused_leg: 2,
        refusal: 1,
        refusal_margin_m: 0.05,
        t_in_ns: 7,
        mode: b'D',
        selected_leg: 3,
        ..Plan::default()
    };
    let bytes = plan.to_cdr();
    // The old message ended at `selected_leg` (non-zero here): no padding, no last fields.
    let mut end = bytes.len() - 48;
    while bytes[end - 1] == 0 {
        end -= 1;
    }
    let old_bytes = &bytes[..end];
    assert!(
        Plan::from_cdr(old_bytes).is_err(),
        "strictly, it is truncated"
    );
    let read = Plan::from_cdr_evolved(old_bytes).unwrap();
    assert_eq!(
        (read.governor_cut, read.step_height_m, read.lost_foot_count),
        (0.0, 0.0, 0)
    );
    assert_eq!((read.mode, read.selected_leg), (b'D', 3));
    // One version back: with `governor_cut`, without the step height and the lost feet.
    let read = Plan::from_cdr_evolved(&bytes[..bytes.len() - 40]).unwrap();
    assert_eq!(
        (read.governor_cut, read.step_height_m, read.lost_foot_count),
        (0.5, 0.0, 0)
    );
    // The version before the refusal: the lost feet read, the refusal zero (none).
    let read = Plan::from_cdr_evolved(&bytes[..bytes.len() - 24]).unwrap();
    assert_eq!(read.lost_foot_count, 2);
    assert_eq!(
        (read.refused_leg, read.refusal, read.refusal_margin_m),
        (0, 0, 0.0)
    );
    // The version before the planner's step time: the refusal read, the time zero.
    let read = Plan::from_cdr_evolved(&bytes[..bytes.len() - 8]).unwrap();
    assert_eq!((read.refusal_margin_m, read.t_in_ns), (0.05, 0));
    assert_eq!(Plan::from_cdr_evolved(&bytes).unwrap(), plan);
}

#[test]
fn recorded_channels_have_ros2_names_and_older_names_still_read() {
    use hexapod_ipc_types::ros::ros2_type_name;
    use hexapod_ipc_types::topics::{self, graph_name};
    assert_eq!(topics::PLAN.channel(), "/plan");
    assert_eq!(ros2_type_name(Plan::NAME), "hexapod_msgs/msg/Plan");
    assert_eq!(
        ros2_type_name("hexapod_msgs/msg/Plan"),
        "hexapod_msgs/msg/Plan"
    );
    for t in topics::ALL {
        assert_eq!(t.channel, format!("/{}", t.name));
        assert_eq!(graph_name(t.channel), t.name);
        assert_eq!(
            graph_name(t.name),
            t.name,
            "a recording before the ROS 2 names"
        );
    }
    assert_eq!(graph_name("/scene"), "/scene");
    assert_eq!(graph_name("/nonsense"), "/nonsense");
}
