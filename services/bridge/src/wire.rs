//! What crosses the network: our own message types, versioned and checked on arrival. A sample
//! is a four-byte header (`HXB` and the wire version) and the message's CDR, the encoding the
//! recordings use. On arrival the header, the length (the message must end where the bytes
//! do), every number's finiteness and the message's own ranges are checked; a sample that fails
//! any of them is dropped and counted, never acted on.

use hexapod_ipc_types::cdr::CdrError;
use hexapod_ipc_types::{
    Command, Event, Feedback, Link, Plan, Remote, RosMessage, Status, key_codes,
};

/// The header of every sample: `HXB` and the wire version.
pub const HEADER: [u8; 4] = *b"HXB\x01";

/// Why bytes that arrived are not a sample to act on.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum WireError {
    /// Not our header, or another version of it.
    #[error("not a hexapod bridge sample of wire version 1: header {0:02x?}")]
    Header([u8; 4]),
    /// Shorter than the header.
    #[error("{0} bytes: shorter than the header")]
    Short(usize),
    /// The message's bytes are not the message.
    #[error("malformed message: {0}")]
    Cdr(#[from] CdrError),
    /// A number that is NaN or infinite.
    #[error("a number is not finite")]
    NotFinite,
    /// A value outside the message's range.
    #[error("out of range: {0}")]
    Range(&'static str),
}

/// A message that may cross: its own range check on top of the finiteness of every number.
pub trait Crossing: RosMessage {
    /// Whether its values are within their ranges (what the receiver may act on).
    fn check(&self) -> Result<(), WireError> {
        Ok(())
    }
}

impl Crossing for Plan {}
impl Crossing for Feedback {}
impl Crossing for Command {}
impl Crossing for Status {}
impl Crossing for Event {}

impl Crossing for Link {
    fn check(&self) -> Result<(), WireError> {
        if self.connected > 1 || !(1..=2).contains(&self.side) {
            return Err(WireError::Range("link state"));
        }
        Ok(())
    }
}

impl Crossing for Remote {
    fn check(&self) -> Result<(), WireError> {
        if self.stick.iter().any(|a| a.abs() > 1.0) {
            return Err(WireError::Range("stick outside [-1, 1]"));
        }
        if self.deadman > 1 || self.pad_connected > 1 {
            return Err(WireError::Range("deadman or pad flag not 0 or 1"));
        }
        if self.key_count > 8 || u64::from(self.key_count) > self.newest_key {
            return Err(WireError::Range("key count"));
        }
        let n = usize::from(self.key_count);
        if self.keys[..n].iter().any(|&k| !key_codes::is_key(k)) {
            return Err(WireError::Range("a key that is no key of the console"));
        }
        Ok(())
    }
}

/// The bytes of `message` on the wire.
pub fn encode<M: Crossing>(message: &M) -> Vec<u8> {
    let mut out = HEADER.to_vec();
    out.extend(message.to_cdr());
    out
}

/// The message in `bytes`, checked.
pub fn decode<M: Crossing>(bytes: &[u8]) -> Result<M, WireError> {
    let Some((header, body)) = bytes.split_first_chunk::<4>() else {
        return Err(WireError::Short(bytes.len()));
    };
    if *header != HEADER {
        return Err(WireError::Header(*header));
    }
    let m = M::from_cdr(body)?;
    if !m.finite() {
        return Err(WireError::NotFinite);
    }
    m.check()?;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn remote() -> Remote {
        Remote {
            station_seq: 3,
            stick: [0.0, 1.0, -0.5],
            deadman: 1,
            key_count: 2,
            keys: [u32::from('d'), u32::from('h'), 0, 0, 0, 0, 0, 0],
            newest_key: 2,
            ..Remote::default()
        }
    }

    #[test]
    fn a_sample_crosses_unchanged() {
        let r = remote();
        assert_eq!(decode::<Remote>(&encode(&r)), Ok(r));
        let p = Plan {
            esm_m: 0.12,
            ..Plan::default()
        };
        assert_eq!(decode::<Plan>(&encode(&p)), Ok(p));
    }

    #[test]
    fn a_malformed_sample_is_refused_and_says_why() {
        let bytes = encode(&remote());
        assert_eq!(decode::<Remote>(&bytes[..2]), Err(WireError::Short(2)));
        let mut other = bytes.clone();
        other[3] = 2;
        assert!(matches!(
            decode::<Remote>(&other),
            Err(WireError::Header(_))
        ));
        assert!(matches!(
            decode::<Remote>(&bytes[..bytes.len() - 9]),
            Err(WireError::Cdr(CdrError::Truncated { .. }))
        ));
        let mut long = bytes.clone();
        long.extend([0u8; 16]);
        assert!(matches!(
            decode::<Remote>(&long),
            Err(WireError::Cdr(CdrError::Trailing(_)))
        ));
        // Another message's bytes are not a Remote.
        assert!(decode::<Remote>(&encode(&Plan::default())).is_err());
    }

    #[test]
    fn a_non_finite_or_out_of_range_value_is_refused() {
        let mut r = remote();
        r.stick[1] = f64::NAN;
        assert_eq!(decode::<Remote>(&encode(&r)), Err(WireError::NotFinite));
        let mut r = remote();
        r.stick[2] = 1.5;
        assert!(matches!(
            decode::<Remote>(&encode(&r)),
            Err(WireError::Range(_))
        ));
        let mut r = remote();
        r.deadman = 7;
        assert!(decode::<Remote>(&encode(&r)).is_err());
        let mut r = remote();
        r.key_count = 9;
        assert!(decode::<Remote>(&encode(&r)).is_err());
        let mut r = remote();
        r.keys[0] = 0xD800; // a surrogate: no character
        assert!(decode::<Remote>(&encode(&r)).is_err());
        let p = Plan {
            esm_m: f64::INFINITY,
            ..Plan::default()
        };
        assert_eq!(decode::<Plan>(&encode(&p)), Err(WireError::NotFinite));
    }
}
