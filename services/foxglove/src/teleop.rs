//! Teleop from Foxglove: a Teleop panel publishes `geometry_msgs/Twist` on `/cmd_vel` (the
//! server advertises the client-publish capability), in JSON or CDR. Each message becomes a
//! [`Teleop`] sample for the input service, which takes it as the stick while they keep coming.
//! Anything else on `/cmd_vel`, or a Twist with a value that is not a finite number, is refused
//! with a reason (counted by the service), never taken.

use std::sync::Mutex;
use std::sync::mpsc::Sender;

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
}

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

/// The server's listener: each `/cmd_vel` message, parsed, to the service's loop.
pub struct TeleopListener {
    tx: Mutex<Sender<Result<Teleop, TeleopError>>>,
}

impl TeleopListener {
    /// A listener that sends what comes to `tx`.
    pub fn new(tx: Sender<Result<Teleop, TeleopError>>) -> TeleopListener {
        TeleopListener { tx: Mutex::new(tx) }
    }
}

impl ServerListener for TeleopListener {
    fn on_message_data(&self, _client: Client, channel: &ClientChannel, payload: &[u8]) {
        if channel.topic != CMD_VEL {
            return;
        }
        if let Ok(tx) = self.tx.lock() {
            // The loop gone: the service is stopping.
            let _ = tx.send(twist(&channel.encoding, payload));
        }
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
}
