//! The bundled servo map loads, covers every joint of its vehicle inside the servos' tick
//! limits, and round-trips angles; a broken map is refused with every key that is wrong.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::Path;

use hexapod_dynamixel::{Model, Protocol, ServoMap, ServoMapError};
use hexapod_vehicle::{LegKinematics, Vehicle};

fn phantomx() -> (ServoMap, Vehicle) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let vehicle = Vehicle::load(root.join("configs/vehicles/phantomx.toml")).unwrap();
    let names = vehicle.legs()[0].limits().names;
    let map = ServoMap::load(&root.join("configs/robots/phantomx/servos.toml"), names).unwrap();
    (map, vehicle)
}

#[test]
fn the_phantomx_map_covers_its_vehicle() {
    let (map, vehicle) = phantomx();
    assert_eq!(map.protocol, Protocol::V1);
    assert_eq!(
        Vehicle::load(&map.vehicle).unwrap().config().vehicle.name,
        "PhantomX"
    );
    let limits = vehicle.legs()[0].limits();
    assert_eq!(
        map.check_limits(limits.min, limits.max, limits.names),
        Vec::<String>::new()
    );
    let mut ids = map.ids().to_vec();
    ids.sort_unstable();
    assert_eq!(ids, (1..=18).collect::<Vec<u8>>());
    for leg in &map.servo {
        for s in leg {
            assert_eq!(s.model, Model::Ax12a);
            // A tick's angle comes back to the tick.
            for tick in [s.min_tick, (s.min_tick + s.max_tick) / 2, s.max_tick] {
                assert_eq!(s.tick(s.angle_rad(tick)), tick);
            }
        }
    }
    // The front-left coxa's zero is 45 deg from its servo's middle: its mounting.
    let lf = map.servo[0][0];
    assert!((lf.angle_rad(512) + std::f64::consts::FRAC_PI_4).abs() < 0.005);
}

#[test]
fn narrow_tick_limits_are_named_against_the_vehicle() {
    let (mut map, vehicle) = phantomx();
    map.servo[2][1].max_tick = 600;
    let limits = vehicle.legs()[0].limits();
    let problems = map.check_limits(limits.min, limits.max, limits.names);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(
        problems[0].starts_with("leg 3 femur (ID 8): the vehicle's max 1.3963 rad"),
        "{problems:?}"
    );
}

#[test]
fn a_broken_map_names_every_key() {
    let text = r#"
robot = "test"
vehicle = "v.toml"
model = "AX-12A"
goal_lead_s = -0.05
[[joint]]
leg = 7
joint = "elbow"
id = 1
sign = 2
zero_offset_ticks = 0
min_tick = 1100
max_tick = 900
[[joint]]
leg = 1
joint = "femur"
id = 1
sign = 1
zero_offset_ticks = 0
min_tick = 0
max_tick = 1023
model = "XL430-W250"
"#;
    let names = ["hip yaw", "femur", "knee"];
    let err = ServoMap::from_toml_str(text, "test.toml", Path::new("."), names).unwrap_err();
    let ServoMapError::Invalid { problems, .. } = &err else {
        panic!("{err}");
    };
    for key in [
        "goal_lead_s = -0.05: must be 0-0.5 s",
        "joint[0].leg = 7",
        "joint[0].joint = \"elbow\"",
        "joint[0].sign = 2",
        "joint[0].min_tick = 1100: an AX-12A has ticks 0-1023",
        "joint[0].min_tick = 1100: must be below max_tick (900)",
        "joint[1].id = 1: joint[0] has that ID",
        "joint[1].model = \"XL430-W250\": one bus speaks one protocol",
    ] {
        assert!(problems.iter().any(|p| p.starts_with(key)), "{key}: {err}");
    }
    // Unknown keys and missing joints.
    let err = ServoMap::from_toml_str(
        "robot = \"t\"\nvehicle = \"v\"\nmodel = \"AX-12A\"\ncolour = 1\njoint = []\n",
        "t.toml",
        Path::new("."),
        names,
    )
    .unwrap_err();
    assert!(err.to_string().contains("colour"), "{err}");
    let err = ServoMap::from_toml_str(
        "robot = \"t\"\nvehicle = \"v\"\nmodel = \"AX-12A\"\njoint = []\n",
        "t.toml",
        Path::new("."),
        names,
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("leg 1 hip yaw has no servo"),
        "{err}"
    );
}
