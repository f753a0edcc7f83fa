//! ROS 2 message definitions (`ros2msg`) and CDR for the message types, generated from the Rust
//! types by [`ros_message!`](crate::ros_message): one list of fields gives the `#[repr(C)]`
//! zero-copy struct, its `.msg` text and its encoder and decoder, so they cannot disagree.
//! Field names in the definition are the Rust field names (so every message has `stamp.tick`).

use crate::cdr::{CdrError, CdrReader, CdrWriter};

/// A type that can be a field of a ROS 2 message.
pub trait RosField: Sized + Copy {
    /// The all-zero value (`Default` is not implemented for arrays longer than 32).
    fn zero() -> Self;
    /// Its type in a `.msg` file (`float64`, `hexapod_msgs/Vec3`, `uint8[18]`).
    fn ros_type() -> String;
    /// Appends it as CDR.
    fn write(&self, w: &mut CdrWriter);
    /// Reads it from CDR.
    fn read(r: &mut CdrReader) -> Result<Self, CdrError>;
    /// Adds the definitions of the message types it uses, once each, in first-use order.
    fn dependencies(_out: &mut Vec<(&'static str, String)>) {}
    /// Appends it as JSON (numbers in shortest round-trip form), for tests and tools that
    /// compare decoded recordings with the values that were sent.
    fn json(&self, out: &mut String);
    /// Whether every number in it is finite (no NaN, no infinity): what a sample that crossed a
    /// network must be before anything acts on it.
    fn finite(&self) -> bool;
}

macro_rules! primitive {
    ($($t:ty => $name:literal),* $(,)?) => {$(
        impl RosField for $t {
            fn zero() -> Self { 0 as $t }
            fn json(&self, out: &mut String) { out.push_str(&self.to_string()) }
            #[allow(clippy::cast_lossless, clippy::unnecessary_cast)]
            fn finite(&self) -> bool { (*self as f64).is_finite() }
            fn ros_type() -> String { $name.to_owned() }
            fn write(&self, w: &mut CdrWriter) { w.put(core::mem::size_of::<$t>(), &self.to_le_bytes()) }
            fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
                Ok(<$t>::from_le_bytes(r.take::<{ core::mem::size_of::<$t>() }>(core::mem::size_of::<$t>())?))
            }
        }
    )*};
}

primitive!(u8 => "uint8", u16 => "uint16", u32 => "uint32", u64 => "uint64", i32 => "int32", i64 => "int64", f32 => "float32", f64 => "float64");

impl<T: RosField, const N: usize> RosField for [T; N] {
    fn zero() -> Self {
        [T::zero(); N]
    }
    fn ros_type() -> String {
        format!("{}[{N}]", T::ros_type())
    }
    fn write(&self, w: &mut CdrWriter) {
        self.iter().for_each(|x| x.write(w));
    }
    fn read(r: &mut CdrReader) -> Result<Self, CdrError> {
        let mut out = [T::zero(); N];
        for x in out.iter_mut() {
            *x = T::read(r)?;
        }
        Ok(out)
    }
    fn dependencies(out: &mut Vec<(&'static str, String)>) {
        T::dependencies(out)
    }
    fn finite(&self) -> bool {
        self.iter().all(RosField::finite)
    }
    fn json(&self, out: &mut String) {
        out.push('[');
        for (i, x) in self.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            x.json(out);
        }
        out.push(']');
    }
}

/// The ROS 2 name of a message type (`hexapod_msgs/msg/Plan`) from its `package/Type` (which
/// the schema texts use for fields and `MSG:` lines, as rosbag2 writes them).
pub fn ros2_type_name(name: &str) -> String {
    match name.split_once('/') {
        Some((package, ty)) if !ty.contains('/') => format!("{package}/msg/{ty}"),
        _ => name.to_owned(),
    }
}

/// A whole message: a schema name and a definition for MCAP's `ros2msg` schema encoding.
pub trait RosMessage: RosField {
    /// `package/Type`.
    const NAME: &'static str;

    /// Its own `.msg` text (one `type name` line per field).
    fn own_definition() -> String;

    /// The schema text: its own definition, then each message type it uses, each introduced by
    /// the `====` separator and `MSG: package/Type` line of the ROS 2 MCAP profile.
    fn schema() -> String {
        let mut deps = Vec::new();
        Self::dependencies(&mut deps);
        let mut s = Self::own_definition();
        for (name, def) in deps.iter().filter(|(n, _)| *n != Self::NAME) {
            s.push_str(&format!("{}\nMSG: {name}\n{def}", "=".repeat(80)));
        }
        s
    }

    /// The message as CDR bytes (header included).
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.write(&mut w);
        w.finish()
    }

    /// The message as a JSON object.
    fn to_json(&self) -> String {
        let mut s = String::new();
        self.json(&mut s);
        s
    }

    /// A message from CDR bytes.
    fn from_cdr(bytes: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        let m = Self::read(&mut r)?;
        r.finish()?;
        Ok(m)
    }

    /// The message from CDR written by an older version of its type, whose definition is a
    /// prefix of today's ([`RosMessage::is_older_definition`]): the fields it lacks at the end
    /// are zero.
    fn from_cdr_evolved(bytes: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        let m = Self::read_evolved(&mut r)?;
        r.finish()?;
        Ok(m)
    }

    /// Reads the top-level fields while there are bytes, and zeroes the rest.
    fn read_evolved(r: &mut CdrReader) -> Result<Self, CdrError>;

    /// Whether `recorded` (a schema text, as a recording holds it) is an older version of this
    /// type: its own definition is a proper prefix of today's, line by line, so the new fields
    /// were appended. Equal definitions are not older.
    fn is_older_definition(recorded: &str) -> bool {
        let own = match recorded.find("\n===") {
            Some(i) => &recorded[..=i],
            None => recorded,
        };
        let today = Self::own_definition();
        own.len() < today.len() && today.starts_with(own) && own.ends_with('\n')
    }
}

/// Declares a message type: the struct (`#[repr(C)]`, `Copy`, zero-copy with a stable type
/// name), its ros2msg definition and its CDR. Fields may be primitives, fixed arrays of
/// primitives or messages, and other messages.
#[macro_export]
macro_rules! ros_message {
    ($(#[$meta:meta])* $name:ident = $ros:literal { $($(#[$fmeta:meta])* $field:ident : $ty:ty),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, $crate::ZeroCopySend)]
        #[type_name($ros)]
        #[repr(C)]
        pub struct $name {
            $($(#[$fmeta])* pub $field: $ty,)*
        }

        impl Default for $name {
            fn default() -> Self { <Self as $crate::ros::RosField>::zero() }
        }

        impl $crate::ros::RosField for $name {
            fn zero() -> Self { $name { $($field: <$ty as $crate::ros::RosField>::zero(),)* } }
            fn ros_type() -> String { $ros.to_owned() }
            fn write(&self, w: &mut $crate::cdr::CdrWriter) {
                $(<$ty as $crate::ros::RosField>::write(&self.$field, w);)*
            }
            fn read(r: &mut $crate::cdr::CdrReader) -> Result<Self, $crate::cdr::CdrError> {
                Ok($name { $($field: <$ty as $crate::ros::RosField>::read(r)?,)* })
            }
            fn finite(&self) -> bool {
                true $(&& <$ty as $crate::ros::RosField>::finite(&self.$field))*
            }
            fn json(&self, out: &mut String) {
                out.push('{');
                let mut first = true;
                $(
                    if !first { out.push(','); }
                    first = false;
                    out.push_str(concat!("\"", stringify!($field), "\":"));
                    <$ty as $crate::ros::RosField>::json(&self.$field, out);
                )*
                let _ = first;
                out.push('}');
            }
            fn dependencies(out: &mut Vec<(&'static str, String)>) {
                $(<$ty as $crate::ros::RosField>::dependencies(out);)*
                if !out.iter().any(|(n, _)| *n == $ros) {
                    out.push(($ros, <$name as $crate::ros::RosMessage>::own_definition()));
                }
            }
        }

        impl $crate::ros::RosMessage for $name {
            const NAME: &'static str = $ros;
            fn read_evolved(r: &mut $crate::cdr::CdrReader) -> Result<Self, $crate::cdr::CdrError> {
                Ok($name { $($field: if r.at_end() {
                    <$ty as $crate::ros::RosField>::zero()
                } else {
                    <$ty as $crate::ros::RosField>::read(r)?
                },)* })
            }
            fn own_definition() -> String {
                let mut s = String::new();
                $(s.push_str(&format!("{} {}\n", <$ty as $crate::ros::RosField>::ros_type(), stringify!($field)));)*
                s
            }
        }
    };
}
