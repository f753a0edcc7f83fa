//! What the serial line to the vehicle speaks: the OSU Hexapod's data link, or a Dynamixel
//! servo bus in one of its two protocols (the graph file's `[link] protocol`).

/// The line's protocol.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LineProtocol {
    /// The OSU Hexapod's data link: drive frames out, feedback frames back.
    #[default]
    Osu,
    /// A Dynamixel bus, Protocol 1.0.
    Dynamixel1,
    /// A Dynamixel bus, Protocol 2.0.
    Dynamixel2,
}

impl LineProtocol {
    /// Its name in a configuration (`osu`, `dynamixel1`, `dynamixel2`).
    pub const fn name(self) -> &'static str {
        match self {
            LineProtocol::Osu => "osu",
            LineProtocol::Dynamixel1 => "dynamixel1",
            LineProtocol::Dynamixel2 => "dynamixel2",
        }
    }

    /// The servo bus's protocol, on a servo bus.
    pub const fn bus(self) -> Option<hexapod_dynamixel::Protocol> {
        match self {
            LineProtocol::Osu => None,
            LineProtocol::Dynamixel1 => Some(hexapod_dynamixel::Protocol::V1),
            LineProtocol::Dynamixel2 => Some(hexapod_dynamixel::Protocol::V2),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_protocol_reads_as_its_name() {
        #[derive(serde::Deserialize)]
        struct S {
            protocol: LineProtocol,
        }
        for p in [
            LineProtocol::Osu,
            LineProtocol::Dynamixel1,
            LineProtocol::Dynamixel2,
        ] {
            let s: S = toml::from_str(&format!("protocol = {:?}", p.name())).unwrap();
            assert_eq!(s.protocol, p);
        }
        assert!(toml::from_str::<S>("protocol = \"rs485\"").is_err());
    }
}
