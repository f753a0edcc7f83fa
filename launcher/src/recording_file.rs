//! Where a run's recording goes, so that no run ever clobbers another's:
//!
//! * the default name carries the UTC date and time and the launcher's process id;
//! * an explicit path that exists is refused unless the run may overwrite it, and a path that
//!   is one of the run's inputs (its scenario, vehicle, operator or graph file) always is;
//! * the run writes `.<name>.partial` in the same folder, and renames it into place only when
//!   the recording is complete, so a failed start leaves the previous file at that path as it
//!   was, and a killed run leaves a partial file for `hexapod recover`;
//! * an advisory lock on `<path>.lock` is held for the whole run: a second run on the same
//!   path is refused at once, with the process id of the one that holds it;
//! * `latest.mcap` in the recording's folder links to the newest recording.

use std::fs::File;
use std::io::Write as _;
use std::os::unix::fs::OpenOptionsExt as _;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use hexapod_recording::series::part_path;
pub use hexapod_recording::series::partial_of;

/// The link to the newest recording, beside it.
pub const LATEST: &str = "latest.mcap";

/// Why a recording path cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RecordingPathError {
    /// The path exists and the run may not overwrite it.
    #[error("{0} exists (give --overwrite to replace it, or another --record path)")]
    Exists(String),
    /// The path is a directory, a device or a pipe.
    #[error("--record {0} is not a file (a directory, a device or a pipe): give a file's path")]
    NotAFile(String),
    /// The path is one of the run's own inputs.
    #[error("--record {0} is one of the run's inputs; it would be overwritten")]
    IsInput(String),
    /// A killed run's partial recording is there, and would be lost.
    #[error(
        "{partial} is a killed run's partial recording at this path: salvage it with `hexapod recover {partial} -o OUT` (or give --overwrite to discard it)"
    )]
    PartialExists {
        /// The partial file.
        partial: String,
    },
    /// A file of the run's is a symbolic link (planted, or left): never followed.
    #[error("{0} is a symbolic link: refused (a recording's files are never written through one)")]
    Symlink(String),
    /// Another run is recording to it.
    #[error("{path} is being recorded by another run (launcher process {owner})")]
    Busy {
        /// The path.
        path: String,
        /// The process id in its lock file.
        owner: String,
    },
    /// The file system refused.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

/// The default recording of a run of `scenario` (`mode`: lockstep or realtime) started at
/// `now`: `recordings/runs/<scenario>-<mode>-<YYYYmmdd-HHMMSS>-<pid>.mcap`.
pub fn default_path(scenario: &str, mode: &str, now: SystemTime) -> PathBuf {
    PathBuf::from(format!(
        "recordings/runs/{scenario}-{mode}-{}-{}.mcap",
        utc_stamp(now),
        std::process::id()
    ))
}

/// `YYYYmmdd-HHMMSS` in UTC.
pub fn utc_stamp(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rest) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

/// The proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// The files beside `path` that would read as later parts of a recording there: its
/// `NAME.partNNN.mcap` and their partial files.
fn later_parts(path: &Path) -> Vec<PathBuf> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
        return Vec::new();
    };
    let is_part = |name: &str| {
        let name = name
            .strip_prefix('.')
            .and_then(|n| n.strip_suffix(".partial"))
            .unwrap_or(name);
        name.strip_prefix(stem)
            .and_then(|r| r.strip_prefix(".part"))
            .and_then(|r| r.strip_suffix(".mcap"))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    };
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_str().is_some_and(is_part))
        .map(|e| e.path())
        .collect();
    found.sort();
    found
}

/// A recording being written: the partial file, the lock, and where it goes at the end.
#[derive(Debug)]
pub struct RecordingFile {
    path: PathBuf,
    /// The part being written (0 until a split; `hexapod_recording::series`).
    part: u32,
    partial: PathBuf,
    lock_path: PathBuf,
    _lock: nix::fcntl::Flock<File>,
    committed: bool,
    /// The run started: a partial file is worth keeping for `hexapod recover`.
    started: bool,
    /// The parts this run finished and still keeps, oldest first: each path with the file's
    /// identity (device, inode) when it was put there, so that a rotation deletes only a file
    /// this run made.
    finished: std::collections::VecDeque<(PathBuf, (u64, u64))>,
    /// Parts deleted by a rotation.
    rotated: u32,
}

/// A part of the series deleted to keep it within its budget.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rotated {
    /// The part.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
}

fn identity(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt as _;
    std::fs::symlink_metadata(path)
        .ok()
        .filter(|m| m.file_type().is_file())
        .map(|m| (m.dev(), m.ino()))
}

impl RecordingFile {
    /// Claims `path` for this run: refuses an existing file without `overwrite`, a path among
    /// `inputs`, and a path another run holds.
    pub fn claim(
        path: &Path,
        overwrite: bool,
        inputs: &[&Path],
    ) -> Result<RecordingFile, RecordingPathError> {
        let shown = path.display().to_string();
        let io = |source| RecordingPathError::Io {
            path: shown.clone(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let same = |a: &Path| {
            a.canonicalize()
                .ok()
                .is_some_and(|a| path.canonicalize().is_ok_and(|p| p == a))
        };
        if inputs.iter().any(|i| same(i)) {
            return Err(RecordingPathError::IsInput(shown));
        }
        if std::fs::symlink_metadata(path)
            .is_ok_and(|m| !m.file_type().is_file() && !m.file_type().is_symlink())
        {
            return Err(RecordingPathError::NotAFile(shown));
        }
        let name = path
            .file_name()
            .map_or_else(|| "recording".into(), |n| n.to_string_lossy().into_owned());
        let lock_path = path.with_file_name(format!("{name}.lock"));
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .mode(0o644)
            .custom_flags(nix::fcntl::OFlag::O_NOFOLLOW.bits())
            .open(&lock_path)
            .map_err(|e| {
                if e.raw_os_error() == Some(nix::libc::ELOOP) {
                    RecordingPathError::Symlink(lock_path.display().to_string())
                } else {
                    io(e)
                }
            })?;
        let lock = match nix::fcntl::Flock::lock(file, nix::fcntl::FlockArg::LockExclusiveNonblock)
        {
            Ok(lock) => lock,
            Err(_) => {
                let owner = std::fs::read_to_string(&lock_path).unwrap_or_default();
                return Err(RecordingPathError::Busy {
                    path: shown,
                    owner: owner.trim().to_owned(),
                });
            }
        };
        let partial = partial_of(path);
        let exists = |p: &Path| std::fs::symlink_metadata(p).is_ok();
        let refused = if overwrite {
            None
        } else if exists(path) {
            Some(RecordingPathError::Exists(shown.clone()))
        } else if exists(&partial) {
            Some(RecordingPathError::PartialExists {
                partial: partial.display().to_string(),
            })
        } else {
            // A part of another recording at this path would read as this one's.
            later_parts(path)
                .into_iter()
                .next()
                .map(|part| RecordingPathError::Exists(part.display().to_string()))
        };
        if let Some(e) = refused {
            drop(lock);
            let _ = std::fs::remove_file(&lock_path);
            return Err(e);
        }
        lock.set_len(0).map_err(io)?;
        write!(&*lock, "{}", std::process::id()).map_err(io)?;
        // --overwrite: the recording this one replaces goes whole, its later parts and a
        // partial file included (removed, never written through: a symlink is unlinked).
        let _ = std::fs::remove_file(&partial);
        for stale in later_parts(path) {
            let _ = std::fs::remove_file(stale);
        }
        Ok(RecordingFile {
            partial: partial_of(path),
            part: 0,
            path: path.to_path_buf(),
            lock_path,
            _lock: lock,
            committed: false,
            started: false,
            finished: std::collections::VecDeque::new(),
            rotated: 0,
        })
    }

    /// The graph has started: from now on a run that fails keeps its partial file.
    pub fn started(&mut self) {
        self.started = true;
    }

    /// Where the recorder writes until the end.
    pub fn partial(&self) -> &Path {
        &self.partial
    }

    /// Where the recording goes.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Files of the recording so far (the part being written included).
    pub fn parts(&self) -> u32 {
        self.part + 1
    }

    /// Of them, the ones deleted by [`RecordingFile::rotate`].
    pub fn rotated(&self) -> u32 {
        self.rotated
    }

    /// The part being written is complete (`[recording] split_mb`): into place, and the next
    /// part's partial file is where the recorder writes on. Returns the finished part.
    pub fn next_part(&mut self) -> Result<PathBuf, RecordingPathError> {
        let done = part_path(&self.path, self.part);
        std::fs::rename(&self.partial, &done).map_err(|source| RecordingPathError::Io {
            path: done.display().to_string(),
            source,
        })?;
        if let Some(id) = identity(&done) {
            self.finished.push_back((done.clone(), id));
        }
        self.part += 1;
        self.partial = partial_of(&part_path(&self.path, self.part));
        Ok(done)
    }

    /// `[recording] max_total_mb`: deletes the oldest finished parts until the series (the
    /// part being written included) is within `budget_bytes`; the part being written always
    /// stays. A part whose file is no longer the one this run wrote (replaced, or gone) is
    /// never deleted, only forgotten. Returns what was deleted.
    pub fn rotate(&mut self, budget_bytes: u64) -> Vec<Rotated> {
        let size = |p: &Path| std::fs::metadata(p).map_or(0, |m| m.len());
        let mut total: u64 =
            size(&self.partial) + self.finished.iter().map(|(p, _)| size(p)).sum::<u64>();
        let mut rotated = Vec::new();
        while total > budget_bytes {
            let Some((path, id)) = self.finished.pop_front() else {
                break;
            };
            let bytes = size(&path);
            total = total.saturating_sub(bytes);
            if identity(&path) == Some(id) && std::fs::remove_file(&path).is_ok() {
                self.rotated += 1;
                rotated.push(Rotated { path, bytes });
            }
        }
        rotated
    }

    /// The oldest part of the recording still kept (the first path unless rotated away).
    pub fn oldest_kept(&self) -> PathBuf {
        match self.finished.front() {
            Some((p, _)) => p.clone(),
            None if self.part == 0 || self.path.exists() => self.path.clone(),
            None => part_path(&self.path, self.part),
        }
    }

    /// The recording is complete: into place, and `latest.mcap` beside it links to it.
    pub fn commit(mut self) -> Result<PathBuf, RecordingPathError> {
        let io = |source| RecordingPathError::Io {
            path: self.path.display().to_string(),
            source,
        };
        std::fs::rename(&self.partial, part_path(&self.path, self.part)).map_err(io)?;
        self.committed = true;
        // The series begins at its oldest kept part (the first, unless rotated away).
        let first = self.oldest_kept();
        if let (Some(name), Some(dir)) = (first.file_name(), self.path.parent()) {
            let latest = dir.join(LATEST);
            // The link goes only where no real file is: a recording named latest.mcap stays.
            let free =
                std::fs::symlink_metadata(&latest).map_or(true, |m| m.file_type().is_symlink());
            if latest != first && free {
                let tmp = dir.join(format!(".{LATEST}.{}", std::process::id()));
                let _ = std::fs::remove_file(&tmp);
                std::os::unix::fs::symlink(name, &tmp)
                    .and_then(|()| std::fs::rename(&tmp, &latest))
                    .map_err(io)?;
            }
        }
        Ok(first)
    }
}

impl Drop for RecordingFile {
    /// Without a commit (the run failed): the partial file goes if the graph never started
    /// (nothing to salvage), else it stays for `hexapod recover`; the lock goes in any case.
    fn drop(&mut self) {
        if !self.committed && !self.started {
            let _ = std::fs::remove_file(&self.partial);
        }
        let _ = std::fs::remove_file(&self.lock_path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hexapod-recfile-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap_or_default();
        d
    }

    #[test]
    fn the_stamp_is_the_utc_date_and_time() {
        let t = UNIX_EPOCH + std::time::Duration::from_secs(1_797_339_296);
        assert_eq!(utc_stamp(t), "20261215-125456");
        assert_eq!(utc_stamp(UNIX_EPOCH), "19700101-000000");
        let p = default_path("demo", "realtime", t);
        assert!(p.starts_with("recordings/runs"));
        assert!(
            p.to_string_lossy()
                .contains("demo-realtime-20261215-125456-")
        );
    }

    #[test]
    fn a_claimed_path_is_refused_to_a_second_run_and_an_existing_one_without_overwrite() {
        let d = dir("claim");
        let path = d.join("run.mcap");
        let first = RecordingFile::claim(&path, false, &[]).expect("free");
        let second = RecordingFile::claim(&path, true, &[]).unwrap_err();
        assert!(
            second.to_string().contains(&std::process::id().to_string()),
            "{second}"
        );
        std::fs::write(first.partial(), b"x").unwrap_or_default();
        let done = first.commit().expect("renamed");
        assert_eq!(done, path);
        assert!(path.exists());
        assert_eq!(
            std::fs::read_link(d.join(LATEST)).ok(),
            Some(PathBuf::from("run.mcap"))
        );
        // Now it exists: refused without --overwrite, taken with it.
        let again = RecordingFile::claim(&path, false, &[]).unwrap_err();
        assert!(matches!(again, RecordingPathError::Exists(_)), "{again}");
        assert!(RecordingFile::claim(&path, true, &[]).is_ok());
        // An input is never a recording.
        let input = d.join("scenario.toml");
        std::fs::write(&input, "x").unwrap_or_default();
        let e = RecordingFile::claim(&input, true, &[&input]).unwrap_err();
        assert!(matches!(e, RecordingPathError::IsInput(_)), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_failed_start_leaves_the_previous_recording_as_it_was() {
        let d = dir("failed");
        let path = d.join("run.mcap");
        std::fs::write(&path, b"previous").unwrap_or_default();
        {
            let claim = RecordingFile::claim(&path, true, &[]).expect("free");
            assert!(claim.partial().starts_with(&d));
            // The run fails before its recording is complete: no commit.
        }
        assert_eq!(std::fs::read(&path).unwrap_or_default(), b"previous");
        assert!(!d.join("run.mcap.lock").exists());
        let _ = std::fs::remove_dir_all(&d);
    }
}
