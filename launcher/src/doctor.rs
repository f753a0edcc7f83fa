//! `hexapod doctor`: the things on a fresh board that ruin a control loop's latency, each checked
//! and explained with its fix. Most checks read files of `/sys` and `/proc`, under a root that a
//! test can replace with a fake tree. Three are live: the real-time permission (a thread tries
//! SCHED_FIFO with the system call), the free space of `/dev/shm` (statvfs), and a stall probe, a busy
//! loop pinned to the control CPU that times the gaps between its clock reads. A gap is time the
//! machine took from the loop: the hypervisor, an interrupt, a kernel thread.

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Serialize;

/// What a check found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Nothing wrong.
    Ok,
    /// It works, but costs latency or determinism.
    Warning,
    /// The graph will fail or miss deadlines.
    Problem,
    /// It could not be told here (the file does not exist: a VM, another kind of device).
    Unknown,
}

/// One check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// What was checked.
    pub name: &'static str,
    /// The verdict.
    pub verdict: Verdict,
    /// What was found, in words.
    pub found: String,
    /// What to do about it (none when it is fine).
    pub fix: Option<String>,
}

/// Every check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// In order.
    pub checks: Vec<Check>,
    /// Nothing wrong: every check is ok or could not be told.
    pub healthy: bool,
}

/// What to check.
#[derive(Clone, Debug)]
pub struct Options {
    /// Where `/sys` and `/proc` are (`/`; a test gives a fake tree).
    pub root: PathBuf,
    /// The control path's CPU (the stall probe runs there; isolation is checked for it).
    pub control_cpu: Option<usize>,
    /// A serial device whose latency timer to check.
    pub device: Option<PathBuf>,
    /// How long the stall probe runs (zero: not at all).
    pub probe: Duration,
    /// The live checks (SCHED_FIFO, /dev/shm, the probe); off, they report Unknown.
    pub live: bool,
    /// What the graph needs in /dev/shm, bytes.
    pub shm_needed_bytes: u64,
}

/// The locked memory the control services need: each locks its whole address space (code,
/// heap, the iceoryx2 segments it maps). 256 MiB holds the four of them (link, planner, servo,
/// simulator) with room; `unlimited` is what the deploy kit's unit sets.
pub const MEMLOCK_NEEDED_BYTES: u64 = 256 << 20;

/// A gap of the stall probe above this is a stall: a tenth of a 1 kHz tick.
pub const STALL_US: u64 = 100;

fn read(root: &Path, path: &str) -> Option<String> {
    std::fs::read_to_string(root.join(path.trim_start_matches('/')))
        .ok()
        .map(|s| s.trim().to_owned())
}

fn check(name: &'static str, verdict: Verdict, found: String, fix: Option<&str>) -> Check {
    Check {
        name,
        verdict,
        found,
        fix: fix.map(str::to_owned),
    }
}

/// The CPU frequency governor of every CPU.
pub fn governor(root: &Path) -> Check {
    let dir = root.join("sys/devices/system/cpu");
    let mut found: Vec<(String, String)> = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let n = name.strip_prefix("cpu")?;
            n.parse::<usize>().ok()?;
            let g = std::fs::read_to_string(e.path().join("cpufreq/scaling_governor")).ok()?;
            Some((name, g.trim().to_owned()))
        })
        .collect();
    found.sort();
    let name = "CPU frequency governor";
    if found.is_empty() {
        return check(
            name,
            Verdict::Unknown,
            "no cpufreq (a VM, or a CPU at a fixed frequency)".into(),
            None,
        );
    }
    let slow: Vec<String> = found
        .iter()
        .filter(|(_, g)| g != "performance")
        .map(|(c, g)| format!("{c} {g}"))
        .collect();
    if slow.is_empty() {
        check(name, Verdict::Ok, "performance on every CPU".into(), None)
    } else {
        check(
            name,
            Verdict::Warning,
            slow.join(", "),
            Some(
                "cpupower frequency-set -g performance (a CPU that slows down between ticks wakes late)",
            ),
        )
    }
}

/// Whether the control CPU is isolated from the scheduler and the timer tick.
pub fn isolation(root: &Path, control_cpu: Option<usize>) -> Check {
    let name = "isolated CPUs";
    let cmdline = read(root, "/proc/cmdline").unwrap_or_default();
    let Some(isolated) = read(root, "/sys/devices/system/cpu/isolated") else {
        return check(
            name,
            Verdict::Unknown,
            "no /sys/devices/system/cpu/isolated".into(),
            None,
        );
    };
    let nohz = read(root, "/sys/devices/system/cpu/nohz_full").unwrap_or_default();
    let listed = |list: &str, cpu: usize| parse_cpu_list(list).contains(&cpu);
    let found = format!(
        "isolated [{isolated}], nohz_full [{}], cmdline {}",
        nohz.trim_matches(|c| c == '(' || c == ')'),
        if cmdline.contains("isolcpus=") {
            "has isolcpus"
        } else {
            "has no isolcpus"
        }
    );
    let cpu = control_cpu.unwrap_or(0);
    if listed(&isolated, cpu) && listed(&nohz, cpu) {
        check(name, Verdict::Ok, found, None)
    } else {
        Check {
            name,
            verdict: Verdict::Warning,
            found,
            fix: Some(format!(
                "add isolcpus={cpu} nohz_full={cpu} rcu_nocbs={cpu} to the kernel command line, and put the control path there ([scheduling] control_cpus = [{cpu}])"
            )),
        }
    }
}

/// A CPU list as the kernel writes it (`0-2,5`).
pub fn parse_cpu_list(list: &str) -> Vec<usize> {
    list.split(',')
        .filter_map(|part| {
            let part = part.trim();
            match part.split_once('-') {
                Some((a, b)) => Some((a.parse().ok()?..=b.parse().ok()?).collect::<Vec<_>>()),
                None => part.parse().ok().map(|c| vec![c]),
            }
        })
        .flatten()
        .collect()
}

/// The kernel's preemption model.
pub fn preemption(root: &Path) -> Check {
    let name = "kernel preemption";
    let version = read(root, "/proc/version").unwrap_or_default();
    let rt = read(root, "/sys/kernel/realtime").is_some_and(|v| v == "1")
        || version.contains("PREEMPT_RT");
    if rt {
        return check(name, Verdict::Ok, "PREEMPT_RT".into(), None);
    }
    let model = if version.contains("PREEMPT_DYNAMIC") {
        "PREEMPT_DYNAMIC"
    } else if version.contains("PREEMPT") {
        "PREEMPT"
    } else if version.is_empty() {
        return check(name, Verdict::Unknown, "no /proc/version".into(), None);
    } else {
        "no preemption (server)"
    };
    check(
        name,
        Verdict::Warning,
        format!("{model}, not a real-time kernel"),
        Some(
            "install a PREEMPT_RT kernel (Debian: linux-image-rt-amd64 or linux-image-rt-arm64; Raspberry Pi OS: the -rt kernel)",
        ),
    )
}

/// The clock source (a slow one makes every clock read a system call).
pub fn clock_source(root: &Path) -> Check {
    let name = "clock source";
    match read(
        root,
        "/sys/devices/system/clocksource/clocksource0/current_clocksource",
    ) {
        None => check(name, Verdict::Unknown, "not readable".into(), None),
        Some(c) if ["tsc", "arch_sys_counter", "kvm-clock"].contains(&c.as_str()) => {
            check(name, Verdict::Ok, c, None)
        }
        Some(c) => check(
            name,
            Verdict::Warning,
            c,
            Some(
                "boot with clocksource=tsc (x86) if the TSC is stable; hpet and acpi_pm cost a microsecond per read",
            ),
        ),
    }
}

/// The locked-memory limit of this process (`/proc/self/limits`).
pub fn memlock(root: &Path) -> Check {
    let name = "memlock limit";
    let limits = read(root, "/proc/self/limits").unwrap_or_default();
    let Some(line) = limits.lines().find(|l| l.starts_with("Max locked memory")) else {
        return check(name, Verdict::Unknown, "no /proc/self/limits".into(), None);
    };
    let soft = line
        .trim_start_matches("Max locked memory")
        .split_whitespace()
        .next()
        .unwrap_or("");
    let enough =
        soft == "unlimited" || soft.parse::<u64>().is_ok_and(|b| b >= MEMLOCK_NEEDED_BYTES);
    let found = if soft == "unlimited" {
        "unlimited".to_owned()
    } else {
        format!("{soft} bytes")
    };
    if enough {
        check(name, Verdict::Ok, found, None)
    } else {
        Check {
            name,
            verdict: Verdict::Problem,
            found,
            fix: Some(format!(
                "real-time mode locks the control services' memory: LimitMEMLOCK=infinity in the unit (hexapod deploy), or at least {} MiB in /etc/security/limits.d",
                MEMLOCK_NEEDED_BYTES >> 20
            )),
        }
    }
}

/// Whether this user may run a SCHED_FIFO thread: tried with the system call itself, on a
/// thread of its own that ends at once (never a `chrt` found on `PATH`, which as root would run
/// whatever is first there).
pub fn realtime_permission(live: bool) -> Check {
    let name = "real-time permission";
    if !live {
        return check(name, Verdict::Unknown, "not tried".into(), None);
    }
    let tried = std::thread::scope(|s| {
        s.spawn(|| hexapod_runtime::realtime::set_fifo(10))
            .join()
            .ok()
    });
    match tried {
        Some(Ok(())) => check(name, Verdict::Ok, "SCHED_FIFO 10 allowed".into(), None),
        Some(Err(e)) => check(
            name,
            Verdict::Problem,
            format!("SCHED_FIFO refused ({e})"),
            Some(
                "give the service CAP_SYS_NICE (AmbientCapabilities=CAP_SYS_NICE in the unit) or an rtprio limit (LimitRTPRIO=90)",
            ),
        ),
        None => check(
            name,
            Verdict::Unknown,
            "the probe thread failed".into(),
            None,
        ),
    }
}

/// Free space in /dev/shm against what the graph maps there.
pub fn shm_space(root: &Path, needed_bytes: u64, live: bool) -> Check {
    let name = "/dev/shm space";
    if !live {
        return check(name, Verdict::Unknown, "not measured".into(), None);
    }
    match nix::sys::statvfs::statvfs(&root.join("dev/shm")) {
        Err(e) => check(
            name,
            Verdict::Problem,
            format!("cannot stat /dev/shm: {e}"),
            Some("mount a tmpfs on /dev/shm"),
        ),
        Ok(s) => {
            let free = s.blocks_available() * s.fragment_size();
            let found = format!("{} MiB free, {} MiB needed", free >> 20, needed_bytes >> 20);
            if free >= needed_bytes {
                check(name, Verdict::Ok, found, None)
            } else {
                check(
                    name,
                    Verdict::Problem,
                    found,
                    Some("enlarge it: mount -o remount,size=512M /dev/shm (or in /etc/fstab)"),
                )
            }
        }
    }
}

/// A USB serial adapter's latency timer (the FTDI default of 16 ms costs a whole tick).
pub fn latency_timer(root: &Path, device: &Path) -> Check {
    let name = "serial latency timer";
    let real = std::fs::canonicalize(device).unwrap_or_else(|_| device.to_owned());
    let tty = real
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let path = format!("/sys/bus/usb-serial/devices/{tty}/latency_timer");
    match read(root, &path).map(|v| v.parse::<u32>()) {
        None => check(
            name,
            Verdict::Unknown,
            format!(
                "{}: not a USB serial adapter with a latency timer",
                device.display()
            ),
            None,
        ),
        Some(Ok(ms)) if ms <= 1 => check(name, Verdict::Ok, format!("{tty}: {ms} ms"), None),
        Some(Ok(ms)) => check(
            name,
            Verdict::Problem,
            format!("{tty}: {ms} ms: a reply waits up to that long in the adapter"),
            Some(
                "set it to 1 ms with the udev rule of hexapod deploy, or: echo 1 > /sys/bus/usb-serial/devices/TTY/latency_timer",
            ),
        ),
        Some(Err(_)) => check(
            name,
            Verdict::Unknown,
            format!("{path}: not a number"),
            None,
        ),
    }
}

/// What the stall probe saw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Stalls {
    /// Clock reads.
    pub reads: u64,
    /// Gaps over [`STALL_US`].
    pub over_100_us: u64,
    /// Gaps over 1 ms.
    pub over_1_ms: u64,
    /// The longest gap, us.
    pub max_us: u64,
}

/// Busy-reads the monotonic clock for `length`, pinned to `cpu` if given: every gap between two
/// reads longer than [`STALL_US`] is time the machine took away.
pub fn stall_probe(cpu: Option<usize>, length: Duration) -> Stalls {
    let _pinned = cpu.and_then(|c| hexapod_runtime::graph::pin_thread(&c.to_string()).ok());
    let now = hexapod_runtime::monotonic_ns;
    let (start, mut last) = (now(), now());
    let end = start + length.as_nanos() as u64;
    let mut s = Stalls::default();
    while last < end {
        let t = now();
        let gap_us = t.saturating_sub(last) / 1000;
        s.reads += 1;
        s.max_us = s.max_us.max(gap_us);
        s.over_100_us += u64::from(gap_us > STALL_US);
        s.over_1_ms += u64::from(gap_us > 1000);
        last = t;
    }
    s
}

/// The stall probe as a check.
pub fn stalls(cpu: Option<usize>, length: Duration, live: bool) -> Check {
    let name = "machine stalls";
    if !live || length.is_zero() {
        return check(name, Verdict::Unknown, "not probed".into(), None);
    }
    let s = stall_probe(cpu, length);
    let found = format!(
        "{:.1} s on CPU {}: longest gap {} us, {} over 100 us, {} over 1 ms",
        length.as_secs_f64(),
        cpu.map_or_else(|| "any".to_owned(), |c| c.to_string()),
        s.max_us,
        s.over_100_us,
        s.over_1_ms
    );
    let verdict = if s.over_1_ms > 0 {
        Verdict::Problem
    } else if s.over_100_us > 0 {
        Verdict::Warning
    } else {
        Verdict::Ok
    };
    Check {
        name,
        verdict,
        found,
        fix: (verdict != Verdict::Ok).then(|| {
            "the machine itself takes the CPU away (a hypervisor's steal, interrupts, kernel threads): isolate the control CPU, move interrupts off it (irqbalance --banirq, /proc/irq/*/smp_affinity), and on a VM ask for dedicated cores".to_owned()
        }),
    }
}

/// Every check.
pub fn run(o: &Options) -> Report {
    let mut checks = vec![
        governor(&o.root),
        isolation(&o.root, o.control_cpu),
        preemption(&o.root),
        clock_source(&o.root),
        realtime_permission(o.live),
        memlock(&o.root),
        shm_space(&o.root, o.shm_needed_bytes, o.live),
    ];
    if let Some(d) = &o.device {
        checks.push(latency_timer(&o.root, d));
    }
    checks.push(stalls(o.control_cpu, o.probe, o.live));
    let healthy = checks
        .iter()
        .all(|c| matches!(c.verdict, Verdict::Ok | Verdict::Unknown));
    Report { checks, healthy }
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for c in &self.checks {
            let mark = match c.verdict {
                Verdict::Ok => "ok     ",
                Verdict::Warning => "WARN   ",
                Verdict::Problem => "PROBLEM",
                Verdict::Unknown => "?      ",
            };
            writeln!(f, "{mark} {:<24} {}", c.name, c.found)?;
            if let Some(fix) = &c.fix {
                writeln!(f, "        {:<24} fix: {fix}", "")?;
            }
        }
        writeln!(
            f,
            "{}",
            if self.healthy {
                "nothing wrong"
            } else {
                "something to fix (above)"
            }
        )
    }
}
