//! The wire format of the serial link: the OSU data link's 18 drive words (8 data bits) and 72
//! feedback words (10 data bits) (seed L476-483), carried in frames.
//!
//! ```text
//! A5 5A | type u8 | seq u32 LE | tick u64 LE | payload | crc16 u16 LE
//! type 0x01 drives:   18 bytes, leg-major, joint-minor
//! type 0x02 feedback: 72 ten-bit words packed little-endian into 90 bytes (link order of
//!                     hexapod_vehicle::data_link::FeedbackWords::to_words)
//! ```
//!
//! The CRC covers everything after the sync bytes. [`Decoder`] takes bytes as they arrive, hands
//! out whole valid frames, and resynchronizes after garbage, a truncated frame or a corrupted
//! one: it never needs more than the bytes of one frame to find the next (a CRC failure skips
//! only the sync byte it started at). Every dropped byte and frame is counted.

use super::crc16::crc16;
use super::{DRIVE_WORDS, Drives, FEEDBACK_WORDS, FeedbackWords};

/// The two sync bytes that start every frame.
pub const SYNC: [u8; 2] = [0xA5, 0x5A];
/// Frame type byte of a drive frame.
pub const TYPE_DRIVES: u8 = 0x01;
/// Frame type byte of a feedback frame.
pub const TYPE_FEEDBACK: u8 = 0x02;
/// Bytes before the payload: sync, type, seq, tick.
pub const HEADER_LEN: usize = 2 + 1 + 4 + 8;
/// Bytes of the CRC.
pub const CRC_LEN: usize = 2;
/// Payload bytes of a drive frame.
pub const DRIVES_PAYLOAD: usize = DRIVE_WORDS;
/// Payload bytes of a feedback frame (72 words x 10 bits).
pub const FEEDBACK_PAYLOAD: usize = FEEDBACK_WORDS * 10 / 8;
/// A whole drive frame.
pub const DRIVES_FRAME_LEN: usize = HEADER_LEN + DRIVES_PAYLOAD + CRC_LEN;
/// A whole feedback frame.
pub const FEEDBACK_FRAME_LEN: usize = HEADER_LEN + FEEDBACK_PAYLOAD + CRC_LEN;

/// What a frame carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Payload {
    /// Computer to vehicle: the 18 drive codes.
    Drives(Drives),
    /// Vehicle to computer: the 72 feedback words.
    Feedback(FeedbackWords),
}

/// A decoded frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Frame {
    /// Sender's frame counter.
    pub seq: u32,
    /// The control tick the frame belongs to.
    pub tick: u64,
    /// The words.
    pub payload: Payload,
}

impl Frame {
    /// The frame's bytes on the wire.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(FEEDBACK_FRAME_LEN);
        out.extend_from_slice(&SYNC);
        let (kind, body): (u8, Vec<u8>) = match &self.payload {
            Payload::Drives(d) => (TYPE_DRIVES, d.0.iter().flatten().copied().collect()),
            Payload::Feedback(f) => (TYPE_FEEDBACK, pack10(&f.to_words())),
        };
        out.push(kind);
        out.extend_from_slice(&self.seq.to_le_bytes());
        out.extend_from_slice(&self.tick.to_le_bytes());
        out.extend_from_slice(&body);
        let crc = crc16(&out[2..]);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }
}

/// 72 ten-bit words into 90 bytes, little-endian bit order. Bits above the tenth are dropped.
fn pack10(words: &[u16; FEEDBACK_WORDS]) -> Vec<u8> {
    let mut out = vec![0u8; FEEDBACK_PAYLOAD];
    for (i, &w) in words.iter().enumerate() {
        let w = u32::from(w & 0x3FF);
        let bit = i * 10;
        let (byte, shift) = (bit / 8, bit % 8);
        let v = w << shift;
        out[byte] |= v as u8;
        out[byte + 1] |= (v >> 8) as u8;
        if shift > 6 {
            out[byte + 2] |= (v >> 16) as u8;
        }
    }
    out
}

fn unpack10(bytes: &[u8]) -> [u16; FEEDBACK_WORDS] {
    core::array::from_fn(|i| {
        let bit = i * 10;
        let (byte, shift) = (bit / 8, bit % 8);
        let mut v = u32::from(bytes[byte]) | (u32::from(bytes[byte + 1]) << 8);
        if byte + 2 < bytes.len() {
            v |= u32::from(bytes[byte + 2]) << 16;
        }
        ((v >> shift) & 0x3FF) as u16
    })
}

/// What the decoder has seen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DecodeStats {
    /// Valid frames handed out.
    pub frames: u64,
    /// Frames dropped for a CRC mismatch.
    pub crc_errors: u64,
    /// Candidate frames dropped for an unknown type byte.
    pub bad_type: u64,
    /// Bytes skipped while looking for a frame start.
    pub skipped_bytes: u64,
}

impl DecodeStats {
    /// Frames (or frame candidates) dropped for any reason.
    pub fn dropped_frames(&self) -> u64 {
        self.crc_errors + self.bad_type
    }
}

/// Largest buffer the decoder keeps while waiting for the rest of a frame.
const MAX_BUFFER: usize = 64 * FEEDBACK_FRAME_LEN;

/// A streaming frame decoder.
#[derive(Clone, Debug, Default)]
pub struct Decoder {
    buf: Vec<u8>,
    stats: DecodeStats,
}

impl Decoder {
    /// An empty decoder.
    pub fn new() -> Decoder {
        Decoder::default()
    }

    /// What it has seen so far.
    pub fn stats(&self) -> DecodeStats {
        self.stats
    }

    /// Takes bytes that arrived from the line.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
        if self.buf.len() > MAX_BUFFER {
            // A flood without a valid frame: keep the tail, count the rest as skipped.
            let drop = self.buf.len() - FEEDBACK_FRAME_LEN;
            self.buf.drain(..drop);
            self.stats.skipped_bytes += drop as u64;
        }
    }

    /// The next whole valid frame, if the bytes so far contain one.
    pub fn next_frame(&mut self) -> Option<Frame> {
        loop {
            // Find the sync bytes.
            let start = self.buf.windows(2).position(|w| w == SYNC);
            match start {
                None => {
                    // Keep a trailing 0xA5: it may be the first half of a sync.
                    let keep = usize::from(self.buf.last() == Some(&SYNC[0]));
                    let skip = self.buf.len() - keep;
                    self.stats.skipped_bytes += skip as u64;
                    self.buf.drain(..skip);
                    return None;
                }
                Some(s) if s > 0 => {
                    self.stats.skipped_bytes += s as u64;
                    self.buf.drain(..s);
                }
                Some(_) => {}
            }
            if self.buf.len() < 3 {
                return None;
            }
            let len = match self.buf[2] {
                TYPE_DRIVES => DRIVES_FRAME_LEN,
                TYPE_FEEDBACK => FEEDBACK_FRAME_LEN,
                _ => {
                    self.stats.bad_type += 1;
                    self.stats.skipped_bytes += 1;
                    self.buf.drain(..1);
                    continue;
                }
            };
            if self.buf.len() < len {
                return None;
            }
            let frame = &self.buf[..len];
            let want = u16::from_le_bytes([frame[len - 2], frame[len - 1]]);
            if crc16(&frame[2..len - 2]) != want {
                self.stats.crc_errors += 1;
                self.stats.skipped_bytes += 1;
                self.buf.drain(..1);
                continue;
            }
            let seq = u32::from_le_bytes([frame[3], frame[4], frame[5], frame[6]]);
            let mut tick = [0u8; 8];
            tick.copy_from_slice(&frame[7..15]);
            let body = &frame[HEADER_LEN..len - CRC_LEN];
            let payload = match frame[2] {
                TYPE_DRIVES => Payload::Drives(Drives(core::array::from_fn(|leg| {
                    core::array::from_fn(|j| body[3 * leg + j])
                }))),
                _ => Payload::Feedback(FeedbackWords::from_words(&unpack10(body))),
            };
            self.buf.drain(..len);
            self.stats.frames += 1;
            return Some(Frame {
                seq,
                tick: u64::from_le_bytes(tick),
                payload,
            });
        }
    }
}
