//! The ROS standard messages of the 3D view and the log, as ros2msg schemas and CDR, the types
//! Foxglove draws from a ROS 2 recording and `rosbags` reads: `sensor_msgs/msg/JointState` and
//! `std_msgs/msg/String` (the URDF layer's `/joint_states`, `/robot_description`),
//! `tf2_msgs/msg/TFMessage` (`/tf`), `visualization_msgs/msg/MarkerArray` (`/scene`, `/terrain`:
//! [`crate::markers`]) and `rcl_interfaces/msg/Log` (`/log`). Unlike the graph's own messages these
//! have strings and sequences, written here in plain CDR: a `uint32` length (bytes with the
//! terminating NUL, or elements) before the data. The definitions are ROS 2 Humble's (the same in
//! Jazzy), so a reader's own type store decodes them as the schemas in the file do.

use hexapod_ipc_types::cdr::CdrWriter;

/// The `====` line and `MSG:` header that introduce a dependency in a ros2msg schema.
fn dependency(name: &str, definition: &str) -> String {
    format!("{}\nMSG: {name}\n{definition}", "=".repeat(80))
}

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";

/// The ros2msg schema of `sensor_msgs/msg/JointState`, with its dependencies.
pub fn joint_state_schema() -> String {
    let mut s = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n".to_owned();
    s += &dependency("std_msgs/Header", HEADER);
    s += &dependency("builtin_interfaces/Time", TIME);
    s
}

/// Its schema name.
pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";

/// The ros2msg schema of `std_msgs/msg/String`.
pub const STRING_SCHEMA: &str = "string data\n";

/// Its schema name.
pub const STRING: &str = "std_msgs/msg/String";

/// `tf2_msgs/msg/TFMessage`.
pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";

/// Its ros2msg schema, with its dependencies.
pub fn tf_message_schema() -> String {
    let mut s = "geometry_msgs/TransformStamped[] transforms\n".to_owned();
    s += &dependency(
        "geometry_msgs/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
    );
    s += &dependency("std_msgs/Header", HEADER);
    s += &dependency("builtin_interfaces/Time", TIME);
    s += &dependency(
        "geometry_msgs/Transform",
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
    );
    s += &dependency("geometry_msgs/Vector3", VECTOR3);
    s += &dependency("geometry_msgs/Quaternion", QUATERNION);
    s
}

/// `visualization_msgs/msg/MarkerArray`.
pub const MARKER_ARRAY: &str = "visualization_msgs/msg/MarkerArray";

/// Its ros2msg schema, with its dependencies.
pub fn marker_array_schema() -> String {
    let marker = "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\n\
int32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\n\
int32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\n\
int32 DELETEALL=3\nstd_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n\
geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n\
builtin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\n\
std_msgs/ColorRGBA[] colors\nstring texture_resource\nsensor_msgs/CompressedImage texture\n\
visualization_msgs/UVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\n\
visualization_msgs/MeshFile mesh_file\nbool mesh_use_embedded_materials\n";
    let mut s = "visualization_msgs/Marker[] markers\n".to_owned();
    for (name, def) in [
        ("visualization_msgs/Marker", marker),
        ("std_msgs/Header", HEADER),
        ("builtin_interfaces/Time", TIME),
        (
            "geometry_msgs/Pose",
            "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        ),
        ("geometry_msgs/Point", VECTOR3),
        ("geometry_msgs/Quaternion", QUATERNION),
        ("geometry_msgs/Vector3", VECTOR3),
        (
            "std_msgs/ColorRGBA",
            "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
        ),
        ("builtin_interfaces/Duration", TIME),
        (
            "sensor_msgs/CompressedImage",
            "std_msgs/Header header\nstring format\nuint8[] data\n",
        ),
        ("visualization_msgs/UVCoordinate", "float32 u\nfloat32 v\n"),
        (
            "visualization_msgs/MeshFile",
            "string filename\nuint8[] data\n",
        ),
    ] {
        s += &dependency(name, def);
    }
    s
}

/// `rcl_interfaces/msg/Log`, what Foxglove's Log panel and ROS 2's `/rosout` carry.
pub const LOG: &str = "rcl_interfaces/msg/Log";

/// Its ros2msg schema.
pub fn log_schema() -> String {
    let mut s = "byte DEBUG=10\nbyte INFO=20\nbyte WARN=30\nbyte ERROR=40\nbyte FATAL=50\n\
builtin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\n\
string function\nuint32 line\n"
        .to_owned();
    s += &dependency("builtin_interfaces/Time", TIME);
    s
}

/// Writes the fields of ROS 2 messages into CDR.
pub struct Ros2Writer(CdrWriter);

impl Default for Ros2Writer {
    fn default() -> Ros2Writer {
        Ros2Writer(CdrWriter::new())
    }
}

impl Ros2Writer {
    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.0.put(4, &v.to_le_bytes());
    }
    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.0.put(4, &v.to_le_bytes());
    }
    /// A `float32`.
    pub fn f32(&mut self, v: f32) {
        self.0.put(4, &v.to_le_bytes());
    }
    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.0.put(8, &v.to_le_bytes());
    }
    /// A `bool`, `uint8` or `byte`.
    pub fn u8(&mut self, v: u8) {
        self.0.put(1, &[v]);
    }
    /// A `string`.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.0.put(1, s.as_bytes());
        self.0.put(1, &[0]);
    }
    /// A `float64[]`.
    pub fn f64s(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        for &x in v {
            self.f64(x);
        }
    }
    /// A `builtin_interfaces/Time` of ns since the epoch (or the recording's clock).
    pub fn time(&mut self, ns: u64) {
        self.i32((ns / 1_000_000_000) as i32);
        self.u32((ns % 1_000_000_000) as u32);
    }
    /// A `std_msgs/Header`.
    pub fn header(&mut self, stamp_ns: u64, frame_id: &str) {
        self.time(stamp_ns);
        self.string(frame_id);
    }
    /// The message.
    pub fn finish(self) -> Vec<u8> {
        self.0.finish()
    }
}

/// A JointState message: stamp (ns since the epoch), names, positions and velocities (no
/// efforts).
pub fn joint_state(stamp_ns: u64, names: &[String], position: &[f64], velocity: &[f64]) -> Vec<u8> {
    let mut w = Ros2Writer::default();
    w.header(stamp_ns, "");
    w.u32(names.len() as u32);
    for n in names {
        w.string(n);
    }
    w.f64s(position);
    w.f64s(velocity);
    w.f64s(&[]);
    w.finish()
}

/// A String message.
pub fn string(data: &str) -> Vec<u8> {
    let mut w = Ros2Writer::default();
    w.string(data);
    w.finish()
}

/// A TFMessage of Foxglove's frame transforms (the scene's frames, [`crate::transforms`]).
pub fn tf_message(t: &foxglove::messages::FrameTransforms) -> Vec<u8> {
    let mut w = Ros2Writer::default();
    w.u32(t.transforms.len() as u32);
    for f in &t.transforms {
        let stamp = f.timestamp.map_or(0, |s| s.total_nanos());
        w.header(stamp, &f.parent_frame_id);
        w.string(&f.child_frame_id);
        let p = f.translation.unwrap_or_default();
        for x in [p.x, p.y, p.z] {
            w.f64(x);
        }
        let q = f.rotation.unwrap_or(foxglove::messages::Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        });
        for x in [q.x, q.y, q.z, q.w] {
            w.f64(x);
        }
    }
    w.finish()
}

/// A Log message: level in `rcl_interfaces` numbers (10 debug, 20 info, 30 warn, 40 error,
/// 50 fatal).
pub fn log(stamp_ns: u64, level: u8, name: &str, msg: &str, file: &str, line: u32) -> Vec<u8> {
    let mut w = Ros2Writer::default();
    w.time(stamp_ns);
    w.u8(level);
    w.string(name);
    w.string(msg);
    w.string(file);
    w.string("");
    w.u32(line);
    w.finish()
}

/// A log line read back from a recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogRecord {
    /// Its level in `rcl_interfaces` numbers (10 debug ... 50 fatal).
    pub level: u8,
    /// The service.
    pub name: String,
    /// The text.
    pub msg: String,
}

/// Reads a little-endian CDR string or number sequence by hand: the graph's reader has fixed
/// layouts only.
struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl Cursor<'_> {
    fn align(&mut self, n: usize) {
        let body = self.pos - hexapod_ipc_types::cdr::HEADER.len();
        self.pos += (n - body % n) % n;
    }
    fn take(&mut self, n: usize) -> Option<&[u8]> {
        let out = self.buf.get(self.pos..self.pos.checked_add(n)?)?;
        self.pos += n;
        Some(out)
    }
    fn u32(&mut self) -> Option<u32> {
        self.align(4);
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn string(&mut self) -> Option<String> {
        let n = self.u32()? as usize;
        let bytes = self.take(n)?;
        Some(String::from_utf8_lossy(bytes.strip_suffix(&[0]).unwrap_or(bytes)).into_owned())
    }
}

/// A `/log` message of either encoding a recording may hold: `rcl_interfaces/msg/Log` in CDR
/// (today's), or `foxglove.Log` in protobuf (recordings before the ROS 2 log), its levels
/// (1 debug ... 5 fatal) read as ROS 2's. `None`: neither.
pub fn read_log(data: &[u8]) -> Option<LogRecord> {
    if data.starts_with(&hexapod_ipc_types::cdr::HEADER) {
        let mut c = Cursor { buf: data, pos: 4 };
        c.u32()?;
        c.u32()?;
        let level = *c.take(1)?.first()?;
        let name = c.string()?;
        let msg = c.string()?;
        return Some(LogRecord { level, name, msg });
    }
    let l = <foxglove::messages::Log as foxglove::Decode>::decode(data).ok()?;
    Some(LogRecord {
        level: u8::try_from(l.level.clamp(0, 25) * 10).unwrap_or(0),
        name: l.name,
        msg: l.message,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_line_reads_back_from_either_encoding() {
        let cdr = log(7, 30, "planner", "slow", "f.rs", 3);
        let want = LogRecord {
            level: 30,
            name: "planner".into(),
            msg: "slow".into(),
        };
        assert_eq!(read_log(&cdr), Some(want.clone()));
        let mut old = Vec::new();
        foxglove::Encode::encode(
            &foxglove::messages::Log {
                level: 3,
                name: "planner".into(),
                message: "slow".into(),
                ..Default::default()
            },
            &mut old,
        )
        .unwrap_or_default();
        assert_eq!(read_log(&old), Some(want));
        assert_eq!(read_log(&cdr[..12]), None, "truncated");
    }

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
