//! Shared helpers of the launcher's tests.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The workspace's root (where `configs/` and `recordings/` are).
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// How long a `hexapod` command of a test may take before the test fails as hung (the slowest
/// takes about a minute on the debug build).
pub const HUNG_AFTER: Duration = Duration::from_secs(600);

/// `hexapod ARGS` run to its end in the workspace (failing the test if it hangs).
pub fn hexapod(args: &[&str]) -> Output {
    output_within(
        Command::new(env!("CARGO_BIN_EXE_hexapod"))
            .current_dir(workspace())
            .args(args),
        HUNG_AFTER,
    )
}

/// `cmd` run to its end with its output captured (as [`Command::output`]), but a command that
/// has not ended after `limit`, or whose output stays open after it ended, is killed and fails
/// the test, saying so: a hang fails the suite at once instead of at CI's time limit.
pub fn output_within(cmd: &mut Command, limit: Duration) -> Output {
    fn drain(mut pipe: impl std::io::Read + Send + 'static) -> mpsc::Receiver<Vec<u8>> {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = pipe.read_to_end(&mut bytes);
            let _ = tx.send(bytes);
        });
        rx
    }
    let deadline = Instant::now() + limit;
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = drain(child.stdout.take().unwrap());
    let stderr = drain(child.stderr.take().unwrap());
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            let said = stderr
                .recv_timeout(Duration::from_secs(1))
                .unwrap_or_default();
            panic!(
                "{cmd:?} did not end within {limit:?}; it printed:\n{}",
                String::from_utf8_lossy(&said)
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let held = |what| {
        panic!(
            "{cmd:?} ended ({status}) but its {what} stayed open (a process it started lives on)"
        )
    };
    let left = deadline
        .saturating_duration_since(Instant::now())
        .max(Duration::from_secs(5));
    let stdout = stdout.recv_timeout(left).unwrap_or_else(|_| held("stdout"));
    let stderr = stderr.recv_timeout(left).unwrap_or_else(|_| held("stderr"));
    Output {
        status,
        stdout,
        stderr,
    }
}

/// A private Python environment with the official MCAP readers (`mcap`, `mcap-ros2-support`,
/// pinned), created on first use under the target directory.
pub fn python() -> PathBuf {
    python_env("pyenv-mcap", &["mcap==1.6.0", "mcap-ros2-support==0.6.0"])
}

/// A private Python environment `name` under the target directory with `packages` (pinned),
/// created on first use. Tests running at once (threads of one binary, or binaries) wait on an
/// exclusive lock for the one that creates it; an environment left half made by a killed run is
/// made again.
pub fn python_env(name: &str, packages: &[&str]) -> PathBuf {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let env = root.join(name);
    let py = env.join("bin/python");
    let ready = env.join(".ready");
    let lock = std::fs::File::create(root.join(format!("{name}.lock"))).unwrap();
    lock.lock().unwrap();
    if !ready.exists() {
        if env.exists() {
            std::fs::remove_dir_all(&env).unwrap();
        }
        let ok = Command::new("python3")
            .args(["-m", "venv"])
            .arg(&env)
            .status()
            .unwrap()
            .success();
        assert!(
            ok,
            "python3 -m venv failed (Debian: apt-get install python3-venv)"
        );
        let ok = Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .args(packages)
            .status()
            .unwrap()
            .success();
        assert!(ok, "pip install of {packages:?} failed");
        std::fs::write(&ready, "").unwrap();
    }
    py
}

/// The pid of a run's `name` process, found by the run's iceoryx2 prefix in its environment.
pub fn find_service(name: &str, prefix: &str) -> Option<i32> {
    let needle = format!("HEXAPOD_IOX_PREFIX={prefix}");
    std::fs::read_dir("/proc")
        .ok()?
        .filter_map(Result::ok)
        .find_map(|e| {
            let pid: i32 = e.file_name().to_str()?.parse().ok()?;
            let comm = std::fs::read_to_string(e.path().join("comm")).ok()?;
            let env = std::fs::read(e.path().join("environ")).ok()?;
            let has = env.split(|&b| b == 0).any(|kv| kv == needle.as_bytes());
            (comm.trim() == name && has).then_some(pid)
        })
}

/// Waits up to 20 s for a run's `name` process to exist (the graph has started it).
pub fn wait_for_service(name: &str, prefix: &str) -> bool {
    let until = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while find_service(name, prefix).is_none() {
        if std::time::Instant::now() > until {
            return false;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    true
}

/// Fails the test unless the command succeeded, with what it printed (stdout, then stderr).
pub fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "{}: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Every message of `topic` in a recording, decoded, read with the official `mcap` reader.
pub fn decoded<T: hexapod_ipc_types::RosMessage>(bytes: &[u8], topic: &str) -> Vec<T> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| hexapod_ipc_types::topics::graph_name(&m.channel.topic) == topic)
        // Evolved: a golden recording predates the fields appended since.
        .map(|m| T::from_cdr_evolved(&m.data).unwrap())
        .collect()
}

/// Stops a service started by a test outside a run (SIGTERM, then SIGKILL after 5 s) and
/// cleans what it left in shared memory under its iceoryx2 `prefix`.
pub fn stop_and_clean(child: &mut std::process::Child, prefix: &str) -> std::process::ExitStatus {
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM);
    let until = std::time::Instant::now() + std::time::Duration::from_secs(5);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if std::time::Instant::now() > until {
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    hexapod_runtime::graph::clean_stale_prefix(prefix, hexapod_runtime::graph::Wakeup::default())
        .unwrap();
    status
}

/// A new, empty folder for one test's files under the target directory.
pub fn fresh_dir(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `hexapod run --lockstep` of the short walk for `ticks` in the workspace, to add flags to.
pub fn lockstep_walk(ticks: u64) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hexapod"));
    c.current_dir(workspace())
        .args([
            "run",
            "--lockstep",
            "--scenario",
            "configs/scenarios/walk-short.toml",
        ])
        .args(["--ticks", &ticks.to_string()]);
    c
}

/// `scripts/check_rosbags.py` (rosbags from PyPI) on the files of one recording: its JSON.
pub fn rosbags(files: &[PathBuf]) -> serde_json::Value {
    let py = python_env("pyenv-rosbags", &["rosbags==0.11.9"]);
    let out = Command::new(py)
        .arg(workspace().join("scripts/check_rosbags.py"))
        .args(files)
        .output()
        .unwrap();
    assert_success(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}
