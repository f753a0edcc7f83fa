//! Reading a configuration file: a regular file of bounded size, or an error that says why.
//! A device (`/dev/zero`), a pipe or a directory given as a config would hang a loader or
//! grow without end; each is refused at once, before a byte is read.

use std::io::Read as _;
use std::path::Path;

/// The largest configuration file read, bytes (the largest shipped is a few kilobytes).
pub const MAX_CONFIG_BYTES: u64 = 16 << 20;

/// The text of the configuration file at `path`.
pub fn read_text(path: &Path) -> std::io::Result<String> {
    // Looked at before it is opened: opening a pipe would wait for a writer.
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a directory, a device or a pipe): configuration is read from files only",
        ));
    }
    if meta.len() > MAX_CONFIG_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "{} bytes: a configuration file is at most {MAX_CONFIG_BYTES} bytes",
                meta.len()
            ),
        ));
    }
    let file = std::fs::File::open(path)?;
    let mut text = String::new();
    file.take(MAX_CONFIG_BYTES + 1).read_to_string(&mut text)?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_pipes_and_directories_are_refused_at_once() {
        for p in ["/dev/zero", "/dev/null", "/"] {
            let e = read_text(Path::new(p)).unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{p}: {e}");
        }
        let dir = std::env::temp_dir().join(format!("hexapod-config-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_default();
        let fifo = dir.join("fifo");
        let _ = std::fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            // Opening a FIFO for reading would wait for a writer: it is refused before.
            let e = read_text(&fifo).unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
        let file = dir.join("ok.toml");
        std::fs::write(&file, "a = 1").unwrap_or_default();
        assert_eq!(read_text(&file).unwrap_or_default(), "a = 1");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
