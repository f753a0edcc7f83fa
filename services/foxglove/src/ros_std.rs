//! `sensor_msgs/msg/JointState` and `std_msgs/msg/String` as ros2msg schemas and CDR: what
//! Foxglove's URDF layer reads (`/joint_states`, `/robot_description`). Unlike the graph's own
//! messages these have strings and sequences, written here in plain CDR: a `uint32` length
//! (bytes with the terminating NUL, or elements) before the data.

use hexapod_ipc_types::cdr::CdrWriter;

/// The ros2msg schema of `sensor_msgs/msg/JointState`, with its dependencies.
pub const JOINT_STATE_SCHEMA: &str = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n================================================================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

/// Its schema name.
pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";

/// The ros2msg schema of `std_msgs/msg/String`.
pub const STRING_SCHEMA: &str = "string data\n";

/// Its schema name.
pub const STRING: &str = "std_msgs/msg/String";

fn put_u32(w: &mut CdrWriter, v: u32) {
    w.put(4, &v.to_le_bytes());
}

fn put_string(w: &mut CdrWriter, s: &str) {
    put_u32(w, s.len() as u32 + 1);
    w.put(1, s.as_bytes());
    w.put(1, &[0]);
}

fn put_f64s(w: &mut CdrWriter, v: &[f64]) {
    put_u32(w, v.len() as u32);
    for x in v {
        w.put(8, &x.to_le_bytes());
    }
}

/// A JointState message: stamp (ns since the epoch), names, positions and velocities (no
/// efforts).
pub fn joint_state(stamp_ns: u64, names: &[String], position: &[f64], velocity: &[f64]) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.put(4, &((stamp_ns / 1_000_000_000) as i32).to_le_bytes());
    put_u32(&mut w, (stamp_ns % 1_000_000_000) as u32);
    put_string(&mut w, "");
    put_u32(&mut w, names.len() as u32);
    for n in names {
        put_string(&mut w, n);
    }
    put_f64s(&mut w, position);
    put_f64s(&mut w, velocity);
    put_f64s(&mut w, &[]);
    w.finish()
}

/// A String message.
pub fn string(data: &str) -> Vec<u8> {
    let mut w = CdrWriter::new();
    put_string(&mut w, data);
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_and_sequences_are_plain_cdr() {
        let s = string("ab");
        assert_eq!(s, [0, 1, 0, 0, 3, 0, 0, 0, b'a', b'b', 0]);
        let j = joint_state(1_500_000_000, &["q".to_owned()], &[1.0], &[0.0]);
        // sec 1, nanosec 5e8, frame "" (length 1, a NUL), one name "q", then aligned doubles.
        assert_eq!(&j[4..12], &[1, 0, 0, 0, 0x00, 0x65, 0xcd, 0x1d]);
        assert_eq!(&j[12..17], &[1, 0, 0, 0, 0]);
        assert_eq!(&j[20..30], &[1, 0, 0, 0, 2, 0, 0, 0, b'q', 0]);
        assert_eq!(&j[32..36], &[1, 0, 0, 0], "one position");
        assert_eq!(
            &j[36..44],
            &1.0f64.to_le_bytes(),
            "aligned to 8 from the header's end"
        );
    }
}
