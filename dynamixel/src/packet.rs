//! Packets of both protocols: how one is written, and what a decoded one says.
//!
//! Protocol 1.0: `FF FF ID LEN BODY.. CHECKSUM`, where LEN counts the body and the checksum,
//! and the checksum is the inverted low byte of the sum of ID, LEN and the body.
//! Protocol 2.0: `FF FF FD 00 ID LEN_L LEN_H BODY.. CRC_L CRC_H`, where LEN counts the body,
//! stuffed, and the CRC; wherever `FF FF FD` occurs in the body, an `FD` is inserted after it
//! so that the body never contains a header (the e-manual's "byte stuffing"), and the CRC-16
//! covers the stuffed packet.
//!
//! The body of an instruction packet is the instruction and its parameters. The body of a
//! status packet is, in 1.0, the error byte and the parameters, and in 2.0 the instruction
//! `0x55`, the error byte and the parameters.

use crate::crc16::crc16;

/// Which protocol a bus speaks (in a configuration, `dynamixel1` or `dynamixel2`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Protocol {
    /// Protocol 1.0 (AX and the older MX firmware).
    #[serde(rename = "dynamixel1")]
    V1,
    /// Protocol 2.0 (the X series).
    #[serde(rename = "dynamixel2")]
    V2,
}

/// The ID every servo executes and none answers (except sync read and bulk read in 2.0).
pub const BROADCAST_ID: u8 = 0xFE;

/// The highest ID a servo can have.
pub const MAX_SERVO_ID: u8 = 0xFC;

/// The instruction codes (the same numbers in both protocols, where both have one).
pub mod instruction {
    /// Asks for a status packet; executes nothing.
    pub const PING: u8 = 0x01;
    /// Reads `length` bytes at `address`.
    pub const READ: u8 = 0x02;
    /// Writes bytes at `address`.
    pub const WRITE: u8 = 0x03;
    /// Writes, to take effect at the next ACTION.
    pub const REG_WRITE: u8 = 0x04;
    /// Executes the registered write.
    pub const ACTION: u8 = 0x05;
    /// Resets the control table to the factory values.
    pub const FACTORY_RESET: u8 = 0x06;
    /// Restarts the servo (2.0).
    pub const REBOOT: u8 = 0x08;
    /// The instruction field of a status packet (2.0).
    pub const STATUS: u8 = 0x55;
    /// Reads the same field of several servos; each answers in turn (2.0).
    pub const SYNC_READ: u8 = 0x82;
    /// Writes the same field of several servos in one packet; none answers.
    pub const SYNC_WRITE: u8 = 0x83;
}

/// The longest 2.0 packet accepted, bytes (the ROBOTIS SDK's receive limit).
pub const MAX_V2_PACKET: usize = 1024;

/// The longest 1.0 packet: its length field is one byte.
pub const MAX_V1_PACKET: usize = 4 + 255;

impl Protocol {
    /// The longest packet of this protocol, bytes.
    pub fn max_packet(self) -> usize {
        match self {
            Protocol::V1 => MAX_V1_PACKET,
            Protocol::V2 => MAX_V2_PACKET,
        }
    }

    /// Writes an instruction packet into `out` (cleared first; its capacity is reused).
    pub fn write_instruction(self, id: u8, instruction: u8, params: &[u8], out: &mut Vec<u8>) {
        self.write_packet(id, &[instruction], params, out);
    }

    /// Writes a status packet into `out` (cleared first).
    pub fn write_status(self, id: u8, error: u8, params: &[u8], out: &mut Vec<u8>) {
        match self {
            Protocol::V1 => self.write_packet(id, &[error], params, out),
            Protocol::V2 => self.write_packet(id, &[instruction::STATUS, error], params, out),
        }
    }

    /// Writes a packet whose body is `head` then `params`.
    fn write_packet(self, id: u8, head: &[u8], params: &[u8], out: &mut Vec<u8>) {
        out.clear();
        match self {
            Protocol::V1 => {
                out.extend_from_slice(&[0xFF, 0xFF, id, 0]);
                out.extend_from_slice(head);
                out.extend_from_slice(params);
                // The body and the checksum; a 1.0 packet longer than that is not sent.
                out[3] = (out.len() - 4 + 1) as u8;
                let sum = out[2..].iter().fold(0u8, |s, &b| s.wrapping_add(b));
                out.push(!sum);
            }
            Protocol::V2 => {
                out.extend_from_slice(&[0xFF, 0xFF, 0xFD, 0x00, id, 0, 0]);
                let body = head.iter().chain(params);
                let mut previous = [0u8; 2];
                for &b in body {
                    out.push(b);
                    if previous == [0xFF, 0xFF] && b == 0xFD {
                        out.push(0xFD);
                    }
                    previous = [previous[1], b];
                }
                let length = (out.len() - 7 + 2) as u16;
                out[5..7].copy_from_slice(&length.to_le_bytes());
                let crc = crc16(out);
                out.extend_from_slice(&crc.to_le_bytes());
            }
        }
    }
}

/// A packet as decoded: who sent it or is meant, and its body (unstuffed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Packet<'a> {
    /// The protocol it came in.
    pub protocol: Protocol,
    /// The servo ID (or [`BROADCAST_ID`]).
    pub id: u8,
    /// Instruction, or (status) error byte, then the parameters; 2.0 status bodies start with
    /// `0x55`.
    pub body: &'a [u8],
}

/// An instruction packet, read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Instruction<'a> {
    /// The servo it is for.
    pub id: u8,
    /// The instruction code ([`instruction`]).
    pub code: u8,
    /// Its parameters.
    pub params: &'a [u8],
}

/// A status packet, read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Status<'a> {
    /// The servo that answered.
    pub id: u8,
    /// Its error byte (see [`crate::error`]).
    pub error: u8,
    /// The data it returned.
    pub params: &'a [u8],
}

impl<'a> Packet<'a> {
    /// The packet as an instruction (a servo's reading of the line). `None` for a 2.0 status
    /// packet.
    pub fn instruction(&self) -> Option<Instruction<'a>> {
        let (&code, params) = self.body.split_first()?;
        (self.protocol == Protocol::V1 || code != instruction::STATUS).then_some(Instruction {
            id: self.id,
            code,
            params,
        })
    }

    /// The packet as a status packet (the controller's reading of the line). `None` for a 2.0
    /// instruction packet.
    pub fn status(&self) -> Option<Status<'a>> {
        let body = match self.protocol {
            Protocol::V1 => self.body,
            Protocol::V2 => match self.body.split_first() {
                Some((&instruction::STATUS, rest)) => rest,
                _ => return None,
            },
        };
        let (&error, params) = body.split_first()?;
        Some(Status {
            id: self.id,
            error,
            params,
        })
    }
}
