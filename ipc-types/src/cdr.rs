//! Plain CDR (little-endian, the ROS 2 default) as MCAP's `cdr` message encoding: a 4-byte
//! encapsulation header `00 01 00 00`, then each primitive aligned to its own size, counted from
//! the end of the header; fixed arrays are their elements in order.

/// The little-endian CDR encapsulation header.
pub const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why bytes are not a message.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// The bytes end before the message does.
    #[error("CDR data truncated: needed {needed} bytes at offset {offset}, have {have}")]
    Truncated {
        /// Offset of the read.
        offset: usize,
        /// Bytes it needed.
        needed: usize,
        /// Bytes there were in all.
        have: usize,
    },
    /// The encapsulation header is not little-endian plain CDR.
    #[error("unsupported CDR encapsulation {0:02x?}")]
    Encapsulation([u8; 4]),
    /// Bytes were left over after the message.
    #[error("{0} bytes left over after the message")]
    Trailing(usize),
}

/// Writes CDR.
#[derive(Clone, Debug, Default)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl CdrWriter {
    /// A writer with the encapsulation header written.
    pub fn new() -> CdrWriter {
        let mut buf = Vec::with_capacity(1024);
        buf.extend_from_slice(&HEADER);
        CdrWriter { buf }
    }

    fn align(&mut self, n: usize) {
        while !(self.buf.len() - HEADER.len()).is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    /// Writes `bytes` after aligning to `align`.
    pub fn put(&mut self, align: usize, bytes: &[u8]) {
        self.align(align);
        self.buf.extend_from_slice(bytes);
    }

    /// The encoded message.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads CDR.
#[derive(Clone, Debug)]
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// A reader over a whole encoded message (header included).
    pub fn new(buf: &'a [u8]) -> Result<CdrReader<'a>, CdrError> {
        if buf.len() < HEADER.len() {
            return Err(CdrError::Truncated {
                offset: 0,
                needed: 4,
                have: buf.len(),
            });
        }
        let header = [buf[0], buf[1], buf[2], buf[3]];
        if header != HEADER {
            return Err(CdrError::Encapsulation(header));
        }
        Ok(CdrReader {
            buf,
            pos: HEADER.len(),
        })
    }

    /// The next `N` bytes after aligning to `align`.
    pub fn take<const N: usize>(&mut self, align: usize) -> Result<[u8; N], CdrError> {
        while !(self.pos - HEADER.len()).is_multiple_of(align) {
            self.pos += 1;
        }
        let end = self.pos + N;
        let slice = self.buf.get(self.pos..end).ok_or(CdrError::Truncated {
            offset: self.pos,
            needed: N,
            have: self.buf.len(),
        })?;
        let mut out = [0u8; N];
        out.copy_from_slice(slice);
        self.pos = end;
        Ok(out)
    }

    /// Whether every byte has been read.
    pub fn at_end(&self) -> bool {
        self.pos >= self.buf.len()
    }

    /// Fails when bytes other than final alignment padding are left.
    pub fn finish(self) -> Result<(), CdrError> {
        let left = self.buf.len().saturating_sub(self.pos);
        if left >= 8 {
            Err(CdrError::Trailing(left))
        } else {
            Ok(())
        }
    }
}
