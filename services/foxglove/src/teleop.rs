//! Teleop from Foxglove: a Teleop panel publishes `geometry_msgs/Twist` on `/cmd_vel` (the
//! server advertises the client-publish capability), in JSON or CDR. Each message becomes a
//! [`Teleop`] sample for the input service, which takes it as the stick while they keep coming.
//! Anything else on `/cmd_vel` (another schema, another encoding), or a Twist with a value
//! that is not a finite number, is refused with a reason (counted), never taken.
//!
//! A flood is no load on the graph: the listener keeps only the newest Twist ([`TeleopSlot`]),
//! and the service publishes at most one per pass; the rest are dropped and counted, never
//! recorded one by one.

use std::sync::Mutex;

use foxglove::websocket::{Client, ClientChannel, ServerListener};
use hexapod_ipc_types::{Teleop, Vec3};

/// The topic a Teleop panel publishes on.
pub const CMD_VEL: &str = "/cmd_vel";

/// Why a message was not taken.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TeleopError {
    /// Neither JSON nor CDR.
    #[error("/cmd_vel in {0:?}: only json and cdr Twists are taken")]
    Encoding(String),
    /// Not a Twist.
    #[error("/cmd_vel is not a geometry_msgs/Twist: {0}")]
    Malformed(String),
    /// A NaN or infinite value.
    #[error("/cmd_vel has a value that is not a finite number")]
    NotFinite,
    /// The channel's schema is not a Twist's.
    #[error(
        "/cmd_vel advertised as {0:?}: only geometry_msgs/msg/Twist (or geometry_msgs/Twist) is taken"
    )]
    Schema(String),
}

/// The schema names of a Twist a client may advertise (ROS 2's and ROS 1's spelling).
pub const TWIST_SCHEMAS: [&str; 2] = ["geometry_msgs/msg/Twist", "geometry_msgs/Twist"];

/// A Twist: linear and angular velocity.
fn from_parts(linear: [f64; 3], angular: [f64; 3]) -> Result<Teleop, TeleopError> {
    if !linear.iter().chain(&angular).all(|v| v.is_finite()) {
        return Err(TeleopError::NotFinite);
    }
    let v = |a: [f64; 3]| Vec3 {
        x: a[0],
        y: a[1],
        z: a[2],
    };
    Ok(Teleop {
        linear_m_s: v(linear),
        angular_rad_s: v(angular),
        ..Teleop::default()
    })
}

/// A Twist message in `encoding` (`json`: `{"linear": {"x": ..}, "angular": {..}}`, missing
/// components are 0; `cdr`: six float64 after the encapsulation header).
pub fn twist(encoding: &str, payload: &[u8]) -> Result<Teleop, TeleopError> {
    match encoding {
        "json" => {
            let v: serde_json::Value = serde_json::from_slice(payload)
                .map_err(|e| TeleopError::Malformed(e.to_string()))?;
            let part = |name: &str| -> Result<[f64; 3], TeleopError> {
                let o = &v[name];
                if !(o.is_object() || o.is_null()) {
                    return Err(TeleopError::Malformed(format!("{name} is not an object")));
                }
                let mut out = [0.0; 3];
                for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                    match &o[axis] {
                        serde_json::Value::Null => {}
                        serde_json::Value::Number(n) => {
                            out[k] = n.as_f64().ok_or(TeleopError::NotFinite)?
                        }
                        other => {
                            return Err(TeleopError::Malformed(format!(
                                "{name}.{axis} is {other}"
                            )));
                        }
                    }
                }
                Ok(out)
            };
            if !v.is_object() {
                return Err(TeleopError::Malformed("not an object".into()));
            }
            from_parts(part("linear")?, part("angular")?)
        }
        "cdr" => {
            if payload.len() != 4 + 48 || payload[..2] != [0, 1] {
                return Err(TeleopError::Malformed(format!(
                    "{} bytes of little-endian CDR, not 52",
                    payload.len()
                )));
            }
            let f = |k: usize| {
                let mut b = [0u8; 8];
                b.copy_from_slice(&payload[4 + 8 * k..12 + 8 * k]);
                f64::from_le_bytes(b)
            };
            from_parts([f(0), f(1), f(2)], [f(3), f(4), f(5)])
        }
        other => Err(TeleopError::Encoding(other.to_owned())),
    }
}

/// What came on `/cmd_vel` since the service last looked.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Taken {
    /// The newest Twist, if it was a good one.
    pub twist: Option<Teleop>,
    /// Twists that came and were not refused (the newest among them, when good).
    pub received: u64,
    /// Messages refused, and the last reason.
    pub refused: u64,
    /// Why the last refused one was.
    pub last_refusal: Option<TeleopError>,
}

/// The newest `/cmd_vel` message, kept for the service's loop: however fast they come, the
/// loop parses and takes at most one a pass, and what came between is only counted (a flood
/// costs a copy of each message, nothing more).
#[derive(Debug, Default)]
pub struct TeleopSlot {
    slot: Mutex<Pending>,
}

/// What the listener keeps between two looks of the loop.
#[derive(Debug, Default)]
struct Pending {
    /// The newest message: its encoding and payload.
    newest: Option<(String, Vec<u8>)>,
    /// Messages that came, the newest among them.
    came: u64,
    /// Messages refused before parsing (another schema), and the last reason.
    refused: u64,
    last_refusal: Option<TeleopError>,
}

impl TeleopSlot {
    /// What came since the last call: the newest message parsed (a bad one is refused).
    pub fn take(&self) -> Taken {
        let p = self
            .slot
            .lock()
            .map(|mut s| std::mem::take(&mut *s))
            .unwrap_or_default();
        let mut taken = Taken {
            twist: None,
            received: p.came,
            refused: p.refused,
            last_refusal: p.last_refusal,
        };
        if let Some((encoding, payload)) = p.newest {
            match twist(&encoding, &payload) {
                Ok(t) => taken.twist = Some(t),
                Err(e) => {
                    taken.received -= 1;
                    taken.refused += 1;
                    taken.last_refusal = Some(e);
                }
            }
        }
        taken
    }

    /// A message on `channel`: kept as the newest if it is advertised as a Twist, else counted
    /// as refused.
    pub fn put(&self, channel: &ClientChannel, payload: &[u8]) {
        if channel.topic != CMD_VEL {
            return;
        }
        if let Ok(mut s) = self.slot.lock() {
            if TWIST_SCHEMAS.contains(&channel.schema_name.as_str()) {
                match &mut s.newest {
                    Some((encoding, bytes)) => {
                        encoding.clone_from(&channel.encoding);
                        bytes.clear();
                        bytes.extend_from_slice(payload);
                    }
                    None => s.newest = Some((channel.encoding.clone(), payload.to_vec())),
                }
                s.came += 1;
            } else {
                s.refused += 1;
                s.last_refusal = Some(TeleopError::Schema(channel.schema_name.clone()));
            }
        }
    }
}

/// Where the server may be reached from, by the host it binds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reach {
    /// A loopback address (or `localhost`): this machine only.
    ThisMachine,
    /// Any other address: the network.
    Network,
}

impl Reach {
    /// The reach of a server bound to `host`.
    pub fn of_host(host: &str) -> Reach {
        let bare = host.trim_start_matches('[').trim_end_matches(']');
        let loopback = bare.eq_ignore_ascii_case("localhost")
            || bare
                .parse::<std::net::IpAddr>()
                .is_ok_and(|ip| ip.is_loopback());
        if loopback {
            Reach::ThisMachine
        } else {
            Reach::Network
        }
    }
}

/// The service's teleop counts, logged (and so recorded) once a second while teleop comes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TeleopCounts {
    /// Twists published.
    pub published: u64,
    /// Good Twists that came, published or not.
    pub received: u64,
    /// Messages refused (bad schema, encoding or values; or teleop off).
    pub refused: u64,
    /// Something changed since the last Status.
    pub changed: bool,
}

impl TeleopCounts {
    /// What a pass took; with teleop off, every Twist is refused.
    pub fn add(&mut self, taken: &Taken, teleop_on: bool) {
        if teleop_on {
            self.received += taken.received;
        } else {
            self.refused += taken.received;
        }
        self.refused += taken.refused;
        self.changed |= taken.received + taken.refused > 0;
    }

    /// Samples that came and were not published.
    pub fn dropped(&self) -> u64 {
        self.received.saturating_sub(self.published) + self.refused
    }
}

/// The server's listener: each `/cmd_vel` message into the slot the service's loop takes from.
pub struct TeleopListener {
    slot: std::sync::Arc<TeleopSlot>,
}

impl TeleopListener {
    /// A listener that keeps what comes in `slot`.
    pub fn new(slot: std::sync::Arc<TeleopSlot>) -> TeleopListener {
        TeleopListener { slot }
    }
}

impl ServerListener for TeleopListener {
    fn on_message_data(&self, _client: Client, channel: &ClientChannel, payload: &[u8]) {
        self.slot.put(channel, payload);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_twist_is_read_from_json_and_cdr_and_bad_ones_are_refused() {
        let t = twist(
            "json",
            br#"{"linear":{"x":0.02,"y":-0.01},"angular":{"z":0.05}}"#,
        )
        .unwrap();
        assert_eq!(
            (t.linear_m_s.x, t.linear_m_s.y, t.angular_rad_s.z),
            (0.02, -0.01, 0.05)
        );
        let mut cdr = vec![0, 1, 0, 0];
        for v in [0.1f64, 0.0, 0.0, 0.0, 0.0, -0.2] {
            cdr.extend(v.to_le_bytes());
        }
        let t = twist("cdr", &cdr).unwrap();
        assert_eq!((t.linear_m_s.x, t.angular_rad_s.z), (0.1, -0.2));
        assert!(matches!(
            twist("json", b"[1,2]"),
            Err(TeleopError::Malformed(_))
        ));
        assert!(matches!(
            twist("json", b"{\"linear\":{\"x\":\"fast\"}}"),
            Err(TeleopError::Malformed(_))
        ));
        assert!(matches!(
            twist("cdr", &cdr[..20]),
            Err(TeleopError::Malformed(_))
        ));
        assert!(matches!(
            twist("protobuf", b""),
            Err(TeleopError::Encoding(_))
        ));
        let mut nan = cdr.clone();
        nan[4..12].copy_from_slice(&f64::NAN.to_le_bytes());
        assert_eq!(twist("cdr", &nan), Err(TeleopError::NotFinite));
        assert!(twist("json", b"{not json").is_err());
    }

    fn channel(schema: &str, encoding: &str) -> ClientChannel {
        ClientChannel {
            id: foxglove::websocket::ClientChannelId::new(1),
            topic: CMD_VEL.into(),
            encoding: encoding.into(),
            schema_name: schema.into(),
            schema_encoding: None,
            schema: None,
        }
    }

    #[test]
    fn a_flood_keeps_only_the_newest_twist_and_a_wrong_schema_is_refused() {
        let slot = TeleopSlot::default();
        let twist = channel("geometry_msgs/Twist", "json");
        for k in 0..1000 {
            let msg = format!(r#"{{"linear":{{"x":{}}}}}"#, f64::from(k) / 1000.0);
            slot.put(&twist, msg.as_bytes());
        }
        let taken = slot.take();
        assert_eq!(taken.received, 1000);
        assert_eq!(taken.twist.map(|t| t.linear_m_s.x), Some(0.999));
        assert_eq!(slot.take(), Taken::default(), "taken once");
        slot.put(
            &channel("std_msgs/String", "json"),
            br#"{"linear":{"x":1.0}}"#,
        );
        let taken = slot.take();
        assert_eq!((taken.twist, taken.refused), (None, 1));
        assert!(matches!(taken.last_refusal, Some(TeleopError::Schema(_))));
        // Another topic is not teleop at all.
        let mut other = twist.clone();
        other.topic = "/other".into();
        slot.put(&other, br#"{"linear":{"x":1.0}}"#);
        assert_eq!(slot.take(), Taken::default());
    }
}
