//! `hexapod snapshot [--prefix P]`: asks a running flight recorder (`[recording] mode =
//! "snapshot"`) for a snapshot of its last seconds, from another terminal. The run is found by
//! its work folder (live: its lock is held) and sent SIGUSR1; it writes the snapshot a second
//! later and names it in its summary and its events.

use anyhow::bail;
use clap::Args;
use hexapod_launcher::snapshot::FLIGHT_RECORDER_MARK;
use hexapod_launcher::work_dir::live_runs;

#[derive(Args)]
pub struct SnapshotArgs {
    /// The run's iceoryx2 prefix (default: the only live run).
    #[arg(long)]
    prefix: Option<String>,
}

pub fn execute(a: SnapshotArgs) -> anyhow::Result<()> {
    let runs = live_runs();
    let run = match &a.prefix {
        Some(p) => match runs.iter().find(|r| &r.prefix == p) {
            Some(r) => r,
            None => bail!("no live run has --prefix {p} (live: {})", names(&runs)),
        },
        None => match runs.as_slice() {
            [] => bail!("no run is live: start one with `hexapod run --snapshot`"),
            [r] => r,
            _ => bail!(
                "{} runs are live; name one with --prefix: {}",
                runs.len(),
                names(&runs)
            ),
        },
    };
    if !run.folder.join(FLIGHT_RECORDER_MARK).exists() {
        bail!(
            "the run {} records continuously: everything is on disk already (a snapshot is a flight recorder's: `hexapod run --snapshot`)",
            run.prefix
        );
    }
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(run.pid),
        nix::sys::signal::Signal::SIGUSR1,
    )?;
    println!(
        "asked the run {} (pid {}) for a snapshot: it writes it a second of the run from now",
        run.prefix, run.pid
    );
    Ok(())
}

fn names(runs: &[hexapod_launcher::work_dir::LiveRun]) -> String {
    if runs.is_empty() {
        return "none".to_owned();
    }
    runs.iter()
        .map(|r| r.prefix.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}
