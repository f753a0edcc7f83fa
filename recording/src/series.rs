//! A recording split into parts (`[recording] split_mb`, `split_s`): `run.mcap`, then
//! `run.part001.mcap`, `run.part002.mcap`, ... each a complete MCAP file with the run's metadata
//! and attachments, so every part opens on its own, and every tool given the first reads the
//! series as one recording. Under a disk budget (`max_total_mb`) the oldest parts are deleted
//! as the run goes: the series is then what is left, from its oldest kept part, found whether a
//! tool is given the first name (`run.mcap`, gone) or any kept part.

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

/// The first part's path and the part number of `path`: `run.part003.mcap` is part 3 of
/// `run.mcap`; any other path is part 0 of itself.
pub fn base_of(path: &Path) -> (PathBuf, u32) {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let part = name
        .strip_suffix(".mcap")
        .and_then(|n| n.rsplit_once(".part"));
    match part {
        Some((stem, n)) if n.len() == 3 && n.bytes().all(|b| b.is_ascii_digit()) => (
            path.with_file_name(format!("{stem}.mcap")),
            n.parse().unwrap_or(0),
        ),
        _ => (path.to_path_buf(), 0),
    }
}

/// The oldest part of the series at `base` that exists: 0 when `base` does, else the lowest
/// numbered part beside it (the older ones were rotated away).
fn oldest_part(base: &Path) -> Option<u32> {
    if base.exists() {
        return Some(0);
    }
    let dir = base
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .filter_map(|e| {
            let (b, n) = base_of(&dir.join(e.file_name()));
            (n > 0 && b.file_name() == base.file_name()).then_some(n)
        })
        .min()
}

/// The files of the recording at `path` (its first part, or any part): from its oldest kept
/// part, each later part that exists, in order; and last, when the run that wrote them was
/// killed while writing the next part, that part's partial file ([`partial_tail`]), which ends
/// where the run did. A path that is no recording is returned alone (its reader says why).
pub fn series(path: &Path) -> Vec<PathBuf> {
    let (base, given) = base_of(path);
    let Some(first) = oldest_part(&base).map(|n| if given > 0 { given } else { n }) else {
        return vec![path.to_path_buf()];
    };
    let mut parts = Vec::new();
    for n in first.. {
        let p = part_path(&base, n);
        if !p.exists() {
            break;
        }
        parts.push(p);
    }
    if parts.is_empty() {
        return vec![path.to_path_buf()];
    }
    parts.extend(partial_tail(&base));
    parts
}

/// The partial file of the part after the last complete one of the series at `base`, if a
/// killed run left one (a series is complete without it).
pub fn partial_tail(base: &Path) -> Option<PathBuf> {
    let first = oldest_part(base)?;
    let next = (first + 1..)
        .map(|n| part_path(base, n))
        .find(|p| !p.exists())?;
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
        assert_eq!(series(&base), vec![base.clone()], "none yet: itself");
        for n in [0, 1, 2, 4] {
            std::fs::write(part_path(&base, n), b"").unwrap_or_default();
        }
        // Part 3 is missing: the series ends at 2.
        assert_eq!(
            series(&base),
            [base.clone(), part_path(&base, 1), part_path(&base, 2)]
        );
        // Given a later part, the series from there.
        assert_eq!(
            series(&part_path(&base, 1)),
            [part_path(&base, 1), part_path(&base, 2)]
        );
        // The first parts rotated away: the series is what is kept, by either name.
        std::fs::remove_file(&base).unwrap_or_default();
        std::fs::remove_file(part_path(&base, 1)).unwrap_or_default();
        assert_eq!(series(&base), [part_path(&base, 2)]);
        assert_eq!(base_of(&part_path(&base, 2)), (base.clone(), 2));
        assert_eq!(series(&d.join("none.mcap")), [d.join("none.mcap")]);
        let _ = std::fs::remove_dir_all(&d);
    }
}
