//! Shared helpers of the launcher's tests.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// A private Python environment with the official MCAP readers (`mcap`, `mcap-ros2-support`,
/// pinned), created on first use under the target directory.
pub fn python() -> PathBuf {
    let env = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pyenv-mcap");
    let py = env.join("bin/python");
    let ready = env.join(".ready");
    if !ready.exists() {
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
                "mcap==1.6.0",
                "mcap-ros2-support==0.6.0",
            ])
            .status()
            .unwrap()
            .success();
        assert!(ok, "pip install of mcap and mcap-ros2-support failed");
        std::fs::write(&ready, "").unwrap();
    }
    py
}
