//! The serial line as the shells use it: a read that waits at most the port's timeout, and the
//! pseudo-terminal's path handed over in one piece.

use std::io::{ErrorKind, Read};
use std::path::Path;

/// Reads what the line has: `Ok(None)` when the port's timeout passed (or a signal came) with
/// nothing, `Ok(Some(0))` when the far end hung up.
pub fn read_some(port: &mut impl Read, buf: &mut [u8]) -> std::io::Result<Option<usize>> {
    match port.read(buf) {
        Ok(n) => Ok(Some(n)),
        Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::Interrupted) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Writes a frame, or drops it when the line cannot take it within the port's timeout (the
/// far end stopped reading; a serial line loses it the same way). Returns whether it went.
pub fn write_or_drop(port: &mut impl std::io::Write, frame: &[u8]) -> std::io::Result<bool> {
    match port.write_all(frame) {
        Ok(()) => Ok(true),
        Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => Ok(false),
        Err(e) => Err(e),
    }
}

/// A serial port's receiving end, for the link.
pub struct PortIn(pub serialport::TTYPort);

impl hexapod_link::task::SerialIn for PortIn {
    fn receive(&mut self, buf: &mut [u8]) -> std::io::Result<Option<usize>> {
        read_some(&mut self.0, buf)
    }
}

/// A serial port's sending end, for the link.
pub struct PortOut(pub serialport::TTYPort);

impl hexapod_link::task::SerialOut for PortOut {
    fn send(&mut self, frame: &[u8]) -> std::io::Result<bool> {
        write_or_drop(&mut self.0, frame)
    }
}

/// A pseudo-terminal's master end as the simulated vehicle's line.
pub struct PtyLine(pub serialport::TTYPort);

impl hexapod_sim::task::Line for PtyLine {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<bool> {
        write_or_drop(&mut self.0, bytes)
    }

    fn receive(&mut self, buf: &mut [u8], timeout: std::time::Duration) -> std::io::Result<usize> {
        use serialport::SerialPort as _;
        self.0.set_timeout(timeout)?;
        Ok(read_some(&mut self.0, buf)?.unwrap_or(0))
    }
}

/// Writes `contents` to `path` so that a reader sees all of it or nothing (a temporary file
/// beside it, renamed).
pub fn write_whole(path: &Path, contents: &str) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, contents)?;
    std::fs::rename(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Timeout;

    impl Read for Timeout {
        fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
            Err(ErrorKind::TimedOut.into())
        }
    }

    impl std::io::Write for Timeout {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(ErrorKind::TimedOut.into())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_full_line_drops_the_frame() {
        assert!(!write_or_drop(&mut Timeout, b"frame").unwrap());
        let mut sink = Vec::new();
        assert!(write_or_drop(&mut sink, b"frame").unwrap());
        assert_eq!(sink, b"frame");
    }

    #[test]
    fn a_timeout_is_no_bytes_and_end_of_file_is_a_hang_up() {
        let mut buf = [0u8; 4];
        assert_eq!(read_some(&mut Timeout, &mut buf).unwrap(), None);
        assert_eq!(read_some(&mut &b""[..], &mut buf).unwrap(), Some(0));
        assert_eq!(read_some(&mut &b"ab"[..], &mut buf).unwrap(), Some(2));
        let dir = std::env::temp_dir().join(format!("hexapod-nodes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("pty");
        write_whole(&path, "/dev/pts/7").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "/dev/pts/7");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
