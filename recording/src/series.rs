//! A recording split into parts (`[recording] split_mb`): `run.mcap`, then `run.part001.mcap`,
//! `run.part002.mcap`, ... each a complete MCAP file with the run's metadata and attachments, so
//! every part opens on its own, and every tool given the first reads the series as one
//! recording.

use std::path::{Path, PathBuf};

/// The path of part `part` of the recording at `base` (part 0 is `base` itself).
pub fn part_path(base: &Path, part: u32) -> PathBuf {
    if part == 0 {
        return base.to_path_buf();
    }
    let stem = base
        .file_stem()
        .map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned());
    base.with_file_name(format!("{stem}.part{part:03}.mcap"))
}

/// Where a run recording to `path` writes until the end (`.NAME.partial` beside it): what a
/// killed run leaves for `hexapod recover`.
pub fn partial_of(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "recording".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.partial"))
}

/// The files of the recording at `base`: itself, then each later part that exists, in order;
/// and last, when the run that wrote them was killed while writing the next part, that
/// part's partial file ([`partial_tail`]), which ends where the run did.
pub fn series(base: &Path) -> Vec<PathBuf> {
    let mut parts = vec![base.to_path_buf()];
    for n in 1.. {
        let p = part_path(base, n);
        if !p.exists() {
            break;
        }
        parts.push(p);
    }
    parts.extend(partial_tail(base));
    parts
}

/// The partial file of the part after the last complete one of the series at `base`, if a
/// killed run left one (a series is complete without it).
pub fn partial_tail(base: &Path) -> Option<PathBuf> {
    if !base.exists() {
        return None;
    }
    let next = (1..).map(|n| part_path(base, n)).find(|p| !p.exists())?;
    Some(partial_of(&next)).filter(|p| p.exists())
}

/// Whether `part` of a series is a killed run's partial file (read up to its cut).
pub fn is_partial(part: &Path) -> bool {
    part.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('.') && n.ends_with(".partial"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_are_named_after_the_first_and_found_in_order() {
        let d = std::env::temp_dir().join(format!("hexapod-series-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap_or_default();
        let base = d.join("run.mcap");
        assert_eq!(part_path(&base, 0), base);
        assert_eq!(part_path(&base, 12), d.join("run.part012.mcap"));
        assert_eq!(series(&base), vec![base.clone()]);
        for n in [1, 2, 4] {
            std::fs::write(part_path(&base, n), b"").unwrap_or_default();
        }
        // Part 3 is missing: the series ends at 2.
        assert_eq!(
            series(&base),
            [base.clone(), part_path(&base, 1), part_path(&base, 2)]
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
