//! A run's work folder, and proof of whose it is. The launcher removes only what it can prove
//! is its own and dead:
//!
//! * Every run's folder is in one folder of the user's own, `$TMPDIR/hexapod-runs-<uid>/`
//!   (mode 0700, owned by the user, never a symlink; refused otherwise), so no other user can
//!   plant or take one.
//! * A run's folder is created new (`mkdir`, never reused) and holds `run.lock`, created with
//!   `O_EXCL | O_NOFOLLOW` and held with `flock` for the run's life. The kernel releases the
//!   lock when the launcher dies however it dies, and a lock cannot be faked by a process id
//!   that was reused or written by someone else.
//! * A folder whose lock can be taken is a dead run's: its iceoryx2 prefix is its name, and
//!   only that prefix's segments ([`hexapod_runtime::graph::remove_prefix_leftovers`] matches
//!   the prefix exactly, never one that merely begins with it) and the folder go. A folder
//!   without a lock was not made by a run, and is left alone.

use std::fs::File;
use std::os::unix::fs::{DirBuilderExt as _, MetadataExt as _, OpenOptionsExt as _};
use std::path::{Path, PathBuf};

use hexapod_runtime::graph::{Wakeup, clean_stale_prefix, remove_prefix_leftovers};
use nix::fcntl::{Flock, FlockArg};

/// The lock file in a run's folder.
pub const LOCK_FILE: &str = "run.lock";

/// Why a work folder cannot be had.
#[derive(Debug, thiserror::Error)]
pub enum WorkDirError {
    /// The runs folder is not the user's own private folder.
    #[error(
        "{path}: {why}; the launcher keeps its runs' folders there and will not use one that another user could write (remove it, or set TMPDIR)"
    )]
    Unsafe {
        /// The folder.
        path: String,
        /// What is wrong with it.
        why: String,
    },
    /// The prefix is not a plain name.
    #[error(
        "--prefix {0:?}: a run's prefix is a plain name of 1 to 64 letters, digits, '_', '-' or '.' (it names its folder and its shared memory)"
    )]
    BadPrefix(String),
    /// A live run has the prefix.
    #[error("--prefix {0:?} is in use by a live run (its folder's lock is held)")]
    InUse(String),
    /// Something that is not a run's folder has the name.
    #[error(
        "{0} exists and is not a run's work folder (it has no {LOCK_FILE}): it is left alone; choose another --prefix"
    )]
    Foreign(String),
    /// The file system refused.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> WorkDirError + '_ {
    move |source| WorkDirError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The user's folder of run folders, made if need be, and checked: a directory (not a
/// symlink), owned by this user, that no one else may write or read.
pub fn runs_dir() -> Result<PathBuf, WorkDirError> {
    let uid = nix::unistd::geteuid().as_raw();
    let dir = std::env::temp_dir().join(format!("hexapod-runs-{uid}"));
    match std::fs::DirBuilder::new().mode(0o700).create(&dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(io(&dir)(e)),
    }
    let meta = std::fs::symlink_metadata(&dir).map_err(io(&dir))?;
    let unsafe_because = |why: &str| WorkDirError::Unsafe {
        path: dir.display().to_string(),
        why: why.to_owned(),
    };
    if !meta.file_type().is_dir() {
        return Err(unsafe_because("not a directory (a symlink, or a file)"));
    }
    if meta.uid() != uid {
        return Err(unsafe_because(&format!(
            "owned by uid {}, not by this user ({uid})",
            meta.uid()
        )));
    }
    if meta.mode() & 0o077 != 0 {
        return Err(unsafe_because(&format!(
            "mode {:o}: others may use it",
            meta.mode() & 0o777
        )));
    }
    Ok(dir)
}

/// Whether `prefix` is a plain name (a folder's and an iceoryx2 prefix's).
fn valid_prefix(prefix: &str) -> bool {
    (1..=64).contains(&prefix.len())
        && prefix != "."
        && prefix != ".."
        && prefix
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
}

/// A run's work folder, locked for the run. Dropped (once every node of the run has ended), it
/// takes its prefix's shared memory along ([`remove_prefix_leftovers`]: iceoryx2 keeps a
/// management segment after the last node is gone), then the folder.
#[derive(Debug)]
pub struct WorkDir {
    path: PathBuf,
    prefix: String,
    _lock: Flock<File>,
}

/// What a look at an existing folder of the runs folder found.
enum Found {
    /// A run holds its lock.
    Live,
    /// A run's, whose launcher is gone: the lock was taken (and is held until it is cleaned).
    Dead(Flock<File>),
    /// Not a run's folder.
    Foreign,
}

fn look(dir: &Path) -> Found {
    let lock = dir.join(LOCK_FILE);
    let Ok(meta) = std::fs::symlink_metadata(dir) else {
        return Found::Foreign;
    };
    if !meta.file_type().is_dir() {
        return Found::Foreign;
    }
    let Ok(file) = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(nix::fcntl::OFlag::O_NOFOLLOW.bits())
        .open(&lock)
    else {
        return Found::Foreign;
    };
    match Flock::lock(file, FlockArg::LockExclusiveNonblock) {
        Ok(held) => Found::Dead(held),
        Err(_) => Found::Live,
    }
}

/// Cleans a dead run's folder `dir` (its lock `held`): the shared memory of its prefix (the
/// folder's name; the one of its wake-ups whose cleanup succeeds was its own), then the folder.
fn clean_dead(dir: &Path, held: Flock<File>) -> bool {
    let Some(prefix) = dir.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    if !Wakeup::ALL
        .into_iter()
        .any(|w| clean_stale_prefix(prefix, w).is_ok())
    {
        return false;
    }
    let removed = std::fs::remove_dir_all(dir).is_ok();
    drop(held);
    removed
}

/// Removes what runs whose launcher died left behind (their folders and shared memory), only
/// those whose lock proves it. Returns the folders removed.
pub fn sweep_dead_runs() -> usize {
    let Ok(dir) = runs_dir() else {
        return 0;
    };
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return 0;
    };
    entries
        .flatten()
        .filter(|e| match look(&e.path()) {
            Found::Dead(held) => clean_dead(&e.path(), held),
            Found::Live | Found::Foreign => false,
        })
        .count()
}

/// A live run, as its work folder shows it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LiveRun {
    /// Its prefix (its folder's name).
    pub prefix: String,
    /// Its launcher's process id, as its lock file says.
    pub pid: i32,
    /// Its folder.
    pub folder: PathBuf,
}

/// The runs live now (their folder's lock is held), by prefix.
pub fn live_runs() -> Vec<LiveRun> {
    let Ok(dir) = runs_dir() else {
        return Vec::new();
    };
    let mut runs: Vec<LiveRun> = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| matches!(look(&e.path()), Found::Live))
        .filter_map(|e| {
            let text = std::fs::read_to_string(e.path().join(LOCK_FILE)).ok()?;
            let (pid, prefix) = text.trim().split_once(' ')?;
            Some(LiveRun {
                prefix: prefix.to_owned(),
                pid: pid.parse().ok()?,
                folder: e.path(),
            })
        })
        .collect();
    runs.sort_by(|a, b| a.prefix.cmp(&b.prefix));
    runs
}

impl WorkDir {
    /// The work folder of the run with `prefix`: new, or a dead run's of the same prefix
    /// cleaned first. A live run's, or a folder that is not a run's, is refused.
    pub fn create(prefix: &str) -> Result<WorkDir, WorkDirError> {
        let path = WorkDir::path_for(prefix)?;
        if std::fs::symlink_metadata(&path).is_ok() {
            match look(&path) {
                Found::Live => return Err(WorkDirError::InUse(prefix.to_owned())),
                Found::Foreign => return Err(WorkDirError::Foreign(path.display().to_string())),
                Found::Dead(held) => {
                    if !clean_dead(&path, held) {
                        return Err(WorkDirError::InUse(prefix.to_owned()));
                    }
                }
            }
        }
        std::fs::DirBuilder::new()
            .mode(0o700)
            .create(&path)
            .map_err(io(&path))?;
        // Locked before it has its name: a sweep never sees a lock that is not yet held.
        let new_lock = path.join(format!("{LOCK_FILE}.new"));
        let lock_path = path.join(LOCK_FILE);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .custom_flags(nix::fcntl::OFlag::O_NOFOLLOW.bits())
            .open(&new_lock)
            .map_err(io(&new_lock))?;
        let lock = Flock::lock(file, FlockArg::LockExclusiveNonblock)
            .map_err(|(_, e)| io(&new_lock)(std::io::Error::from_raw_os_error(e as i32)))?;
        std::fs::rename(&new_lock, &lock_path).map_err(io(&lock_path))?;
        {
            use std::io::Write as _;
            let _ = writeln!(&*lock, "{} {prefix}", std::process::id());
        }
        Ok(WorkDir {
            path,
            prefix: prefix.to_owned(),
            _lock: lock,
        })
    }

    /// Where the work folder of the run with `prefix` is (a plain name: [`valid_prefix`]).
    pub fn path_for(prefix: &str) -> Result<PathBuf, WorkDirError> {
        if !valid_prefix(prefix) {
            return Err(WorkDirError::BadPrefix(prefix.to_owned()));
        }
        Ok(runs_dir()?.join(prefix))
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for WorkDir {
    fn drop(&mut self) {
        let _ = remove_prefix_leftovers(&self.prefix);
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prefix_is_a_plain_name() {
        assert!(valid_prefix("hexapod_1_2_"));
        assert!(valid_prefix("hxdws123_"));
        for bad in ["", ".", "..", "a/b", "../x", "a b", "x\n", &"x".repeat(65)] {
            assert!(!valid_prefix(bad), "{bad:?}");
        }
    }

    #[test]
    fn a_live_run_is_refused_a_foreign_folder_is_left_alone_and_a_dead_run_is_cleaned() {
        let prefix = format!("hexapod_wdtest_{}_", std::process::id());
        let live = WorkDir::create(&prefix).expect("a new folder");
        assert!(live.path().join(LOCK_FILE).exists());
        assert!(matches!(
            WorkDir::create(&prefix),
            Err(WorkDirError::InUse(_))
        ));
        // Dropped: gone.
        let path = live.path().to_path_buf();
        drop(live);
        assert!(!path.exists());

        // A folder without a lock is not a run's: never removed, never swept.
        std::fs::create_dir(&path).expect("planted");
        std::fs::write(path.join("precious"), b"x").expect("planted");
        assert!(matches!(
            WorkDir::create(&prefix),
            Err(WorkDirError::Foreign(_))
        ));
        sweep_dead_runs();
        assert!(path.join("precious").exists(), "a foreign folder is kept");
        std::fs::remove_dir_all(&path).expect("cleaned");

        // A dead run's folder (its lock free): cleaned and made anew.
        std::fs::create_dir(&path).expect("dead run");
        std::fs::write(path.join(LOCK_FILE), b"99999 x").expect("dead run");
        let again = WorkDir::create(&prefix).expect("the dead run's folder is taken over");
        drop(again);
    }
}
