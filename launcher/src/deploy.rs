//! `hexapod deploy`: the files that put the graph on a robot as a system service.
//!
//! * `hexapod.service`, a systemd unit for `hexapod run`:
//!   * `RemoveIPC=no`, or systemd deletes the iceoryx2 shared memory of a user that logs out;
//!   * a fixed `User`, never `DynamicUser` (which implies `RemoveIPC=yes`);
//!   * `CPUAffinity` from the graph file's `[scheduling]`;
//!   * `LimitMEMLOCK` and `LimitRTPRIO` with `CAP_SYS_NICE` and `CAP_IPC_LOCK`, for real-time
//!     mode;
//!   * `Restart=on-failure`, and the recordings under its state directory.
//! * `iceoryx2.toml`, iceoryx2's configuration ([`hexapod_runtime::iceoryx2_config`]).
//! * `99-hexapod-serial.rules`, a udev rule that names the USB serial adapter
//!   `/dev/hexapod-link` and sets its latency timer to 1 ms (the FTDI default of 16 ms costs a
//!   whole tick at 100 Hz).

use std::path::{Path, PathBuf};

use crate::graph_config::GraphConfig;

/// What to deploy.
#[derive(Clone, Debug)]
pub struct Deployment {
    /// The graph file, absolute.
    pub config: PathBuf,
    /// Where the `hexapod` binary and its services are installed.
    pub bin_dir: PathBuf,
    /// The user the service runs as.
    pub user: String,
    /// The USB serial adapter's vendor and product IDs (hex, as `lsusb` prints them).
    pub usb_id: (String, String),
    /// Its serial number, to tell two adapters of one kind apart.
    pub usb_serial: Option<String>,
}

/// The name udev gives the adapter.
pub const LINK_DEVICE: &str = "/dev/hexapod-link";

/// The state directory (under /var/lib) that holds the recordings.
pub const STATE_DIR: &str = "hexapod";

/// Why a value cannot go into a unit or a udev rule.
#[derive(Debug, thiserror::Error)]
pub enum DeployError {
    /// A value with a character that would end its line or its quoting, or start another.
    #[error(
        "{what} {value:?}: a value written into a root-run file may not hold a newline, a quote, a backslash, '$', '%' or a control character"
    )]
    Unsafe {
        /// Which value.
        what: &'static str,
        /// The value.
        value: String,
    },
    /// A path that is not absolute.
    #[error("{what} {value:?} must be an absolute path")]
    NotAbsolute {
        /// Which value.
        what: &'static str,
        /// The value.
        value: String,
    },
}

/// `value` as it may go into a unit or a rule: no character that could end its line or its
/// quoting (newline, quotes, backslash), expand (`$`, `%`: systemd's specifiers) or hide
/// (control characters).
pub fn checked<'a>(what: &'static str, value: &'a str) -> Result<&'a str, DeployError> {
    let bad = |c: char| c.is_control() || matches!(c, '"' | '\'' | '\\' | '$' | '%' | '`');
    if value.is_empty() || value.chars().any(bad) {
        return Err(DeployError::Unsafe {
            what,
            value: value.to_owned(),
        });
    }
    Ok(value)
}

/// A path for `ExecStart`: checked, absolute, and in double quotes (systemd's quoting, so a
/// space stays inside the one argument).
fn exec_path(what: &'static str, p: &Path) -> Result<String, DeployError> {
    let text = p.to_string_lossy();
    let text = checked(what, &text)?;
    if !p.is_absolute() {
        return Err(DeployError::NotAbsolute {
            what,
            value: text.to_owned(),
        });
    }
    Ok(format!("\"{text}\""))
}

/// Every value of `d` checked as [`checked`] and [`exec_path`] require.
pub fn check(d: &Deployment) -> Result<(), DeployError> {
    exec_path("--bin-dir", &d.bin_dir)?;
    exec_path("--config", &d.config)?;
    checked("--user", &d.user)?;
    checked("--usb-id", &d.usb_id.0)?;
    checked("--usb-id", &d.usb_id.1)?;
    if let Some(s) = &d.usb_serial {
        checked("--usb-serial", s)?;
    }
    Ok(())
}

/// The systemd unit.
pub fn unit(d: &Deployment, graph: &GraphConfig) -> Result<String, DeployError> {
    check(d)?;
    let s = &graph.scheduling;
    let mut cpus: Vec<usize> = s
        .control_cpus
        .iter()
        .chain(&s.other_cpus)
        .copied()
        .collect();
    cpus.sort_unstable();
    cpus.dedup();
    let affinity = if cpus.is_empty() {
        "# CPUAffinity: the graph file places no CPUs; the kernel chooses\n".to_owned()
    } else {
        format!(
            "CPUAffinity={}\n",
            cpus.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(" ")
        )
    };
    Ok(format!(
        "# hexapod deploy: the control stack as a system service.\n\
         [Unit]\n\
         Description=Hexapod control stack (hexapod run)\n\
         After=network.target\n\
         \n\
         [Service]\n\
         Type=simple\n\
         User={user}\n\
         Group={user}\n\
         SupplementaryGroups=dialout\n\
         # iceoryx2's shared memory must outlive a login session; DynamicUser would imply RemoveIPC=yes.\n\
         RemoveIPC=no\n\
         DynamicUser=no\n\
         StateDirectory={state}\n\
         WorkingDirectory=/var/lib/{state}\n\
         # A private /tmp (the runs' work folders, iceoryx2's files) and a runtime folder only\n\
         # this user can write.\n\
         PrivateTmp=yes\n\
         RuntimeDirectory={state}\n\
         RuntimeDirectoryMode=0700\n\
         Environment=TMPDIR=/run/{state}\n\
         ExecStart={exe} run --config {config} --headless\n\
         {affinity}\
         LimitMEMLOCK=infinity\n\
         LimitRTPRIO=90\n\
         AmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK\n\
         CapabilityBoundingSet=CAP_SYS_NICE CAP_IPC_LOCK\n\
         Restart=on-failure\n\
         RestartSec=2\n\
         # SIGINT ends a run in order: the recording is finished and indexed.\n\
         KillSignal=SIGINT\n\
         TimeoutStopSec=20\n\
         \n\
         [Install]\n\
         WantedBy=multi-user.target\n",
        exe = exec_path("--bin-dir", &d.bin_dir.join("hexapod"))?,
        user = d.user,
        state = STATE_DIR,
        config = exec_path("--config", &d.config)?,
    ))
}

/// The udev rule.
pub fn udev_rule(d: &Deployment) -> Result<String, DeployError> {
    check(d)?;
    let (vendor, product) = &d.usb_id;
    let serial = d
        .usb_serial
        .as_ref()
        .map(|s| format!(", ATTRS{{serial}}==\"{s}\""))
        .unwrap_or_default();
    let name = LINK_DEVICE.trim_start_matches("/dev/");
    Ok(format!(
        "# hexapod deploy: the vehicle's USB serial adapter as {LINK_DEVICE}, with a 1 ms latency timer.\n\
         SUBSYSTEM==\"tty\", ATTRS{{idVendor}}==\"{vendor}\", ATTRS{{idProduct}}==\"{product}\"{serial}, SYMLINK+=\"{name}\", GROUP=\"dialout\", MODE=\"0660\"\n\
         ACTION==\"add\", SUBSYSTEM==\"usb-serial\", DRIVERS==\"ftdi_sio\", ATTR{{latency_timer}}=\"1\"\n"
    ))
}

/// The steps, as the kit's INSTALL.txt.
pub fn install_steps(d: &Deployment) -> String {
    format!(
        "Installing the hexapod service (written by hexapod deploy)\n\
         \n\
         1. sudo useradd --system --groups dialout {user}     (once)\n\
         2. sudo install -m 644 hexapod.service /etc/systemd/system/\n\
         3. sudo install -D -m 644 iceoryx2.toml /etc/iceoryx2/iceoryx2.toml\n\
         4. sudo install -m 644 99-hexapod-serial.rules /etc/udev/rules.d/ && sudo udevadm control --reload && sudo udevadm trigger\n\
         5. In {config}: [link] device = \"{link}\"\n\
         6. hexapod doctor --config {config}                   (fix what it names)\n\
         7. sudo systemctl daemon-reload && sudo systemctl enable --now hexapod\n\
         8. journalctl -u hexapod -f; recordings land in /var/lib/{state}/recordings/runs/\n",
        user = d.user,
        config = d.config.display(),
        link = LINK_DEVICE,
        state = STATE_DIR,
    )
}

/// Writes the kit into `out`; returns the files written.
pub fn write_kit(d: &Deployment, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let graph = GraphConfig::load(&d.config)?;
    std::fs::create_dir_all(out)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", out.display()))?;
    let iceoryx2 =
        hexapod_runtime::iceoryx2_config::deployment_config_toml().map_err(anyhow::Error::msg)?;
    let files = [
        ("hexapod.service", unit(d, &graph)?),
        ("iceoryx2.toml", iceoryx2),
        ("99-hexapod-serial.rules", udev_rule(d)?),
        ("INSTALL.txt", install_steps(d)),
    ];
    let mut written = Vec::new();
    for (name, text) in files {
        let path = out.join(name);
        write_new(&path, text.as_bytes())
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

/// Writes `bytes` to `path`, mode 0644, never through a symbolic link: a symlink planted at
/// the path is refused (`O_NOFOLLOW`), and a file there is replaced by a new one (written
/// beside it, then renamed), never written into.
fn write_new(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(std::io::Error::other(
            "a symbolic link is there: refused (remove it, or choose another -o)",
        ));
    }
    let name = path
        .file_name()
        .map_or_else(|| "kit".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.{}.new", std::process::id()));
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o644)
        .custom_flags(nix::fcntl::OFlag::O_NOFOLLOW.bits())
        .open(&tmp)?;
    f.write_all(bytes)?;
    f.sync_all()?;
    std::fs::rename(&tmp, path)
}
