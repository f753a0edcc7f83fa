//! Driving from another computer, tested as two computers on one machine: two network
//! namespaces joined by a veth pair, the robot's graph (simulated vehicle) in one, a station
//! with a scripted operator in the other, and the link between them broken in every way a
//! real one breaks. Each case starts fresh. The recording of the robot says what happened:
//! the vehicle walked while the operator drove, it was halted with `LINK LOST` within 300 ms of
//! each fault, it stayed halted after the link came back until the operator re-armed it, and a
//! station with wrong credentials moved nothing.
//!
//! Needs root (network namespaces, nftables); anywhere else each case says why it is skipped.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use hexapod_ipc_types::{Driver, EventKind, StampFlags};
use hexapod_recording::recording::{RecordedRun, Sample};

use common::workspace;

/// One case at a time: each runs two graphs in real time, and the 300 ms it checks should be
/// the network's and the stack's, not the other cases'.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

const CREDENTIALS: &str = "operator:correct-horse-battery\n";
const WRONG: &str = "operator:not-the-password\n";

/// The scripted operator: arms with D at 0.5 s and drives forward with the deadman held;
/// releases the deadman at 7 s and presses it again at 7.5 s (the re-arm after a fault).
const SCRIPT: &str = r#"
end_s = 12.0
[[at]]
t_s = 0.5
keys = "d"
stick = [0.0, 1.0, 0.0]
deadman = true
[[at]]
t_s = 7.0
deadman = false
[[at]]
t_s = 7.5
deadman = true
"#;

/// Seconds after the station starts that a fault begins (the operator drives from about 0.6 s
/// after contact), and how long it lasts.
const FAULT_AT_S: f64 = 3.0;
const FAULT_FOR_S: f64 = 1.5;
/// How long a fault lasts (the random loss long enough to have its worst moments), s.
fn fault_for_s(fault: Fault) -> f64 {
    if fault == Fault::RandomLoss {
        LOSS_FOR_S
    } else {
        FAULT_FOR_S
    }
}
const LOSS_FOR_S: f64 = 5.0;
/// The robot's run, s.
const ROBOT_S: f64 = 12.0;

fn monotonic_ns() -> u64 {
    let t = nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC).unwrap();
    t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64
}

fn sh(args: &[&str]) -> bool {
    Command::new(args[0])
        .args(&args[1..])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn must(args: &[&str]) {
    let out = Command::new(args[0]).args(&args[1..]).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Two namespaces joined by a veth pair, removed when dropped (whatever happened).
struct TwoComputers {
    robot: String,
    station: String,
    robot_ip: String,
    veth_s: String,
}

impl TwoComputers {
    /// The pair for case `n`, or why there cannot be one here.
    fn new(n: u8) -> Result<TwoComputers, String> {
        if !nix::unistd::Uid::effective().is_root() {
            return Err("not root: network namespaces need root".into());
        }
        for tool in ["ip", "nft"] {
            if !sh(&["sh", "-c", &format!("command -v {tool}")]) {
                return Err(format!(
                    "{tool} is not installed (apt-get install iproute2 nftables)"
                ));
            }
        }
        let id = std::process::id() % 10_000;
        let t = TwoComputers {
            robot: format!("hxr{id}-{n}"),
            station: format!("hxs{id}-{n}"),
            robot_ip: format!("10.77.{n}.1"),
            veth_s: format!("hxvs{id}{n}"),
        };
        let veth_r = format!("hxvr{id}{n}");
        let (r, s) = (t.robot.as_str(), t.station.as_str());
        t.cleanup();
        if !sh(&["ip", "netns", "add", r]) {
            return Err("`ip netns add` failed: no network namespaces here".into());
        }
        must(&["ip", "netns", "add", s]);
        must(&[
            "ip", "link", "add", &veth_r, "type", "veth", "peer", "name", &t.veth_s,
        ]);
        must(&["ip", "link", "set", &veth_r, "netns", r]);
        must(&["ip", "link", "set", &t.veth_s, "netns", s]);
        must(&[
            "ip",
            "-n",
            r,
            "addr",
            "add",
            &format!("{}/24", t.robot_ip),
            "dev",
            &veth_r,
        ]);
        must(&[
            "ip",
            "-n",
            s,
            "addr",
            "add",
            &format!("10.77.{n}.2/24"),
            "dev",
            &t.veth_s,
        ]);
        for (ns, dev) in [(r, veth_r.as_str()), (s, t.veth_s.as_str())] {
            must(&["ip", "-n", ns, "link", "set", "lo", "up"]);
            must(&["ip", "-n", ns, "link", "set", dev, "up"]);
        }
        Ok(t)
    }

    fn cleanup(&self) {
        sh(&["ip", "netns", "del", &self.robot]);
        sh(&["ip", "netns", "del", &self.station]);
    }

    fn endpoint(&self) -> String {
        format!("tcp/{}:7447", self.robot_ip)
    }

    /// An nftables rule set in the station's namespace, on its traffic both ways.
    fn nft(&self, rule: &str) {
        let script = format!(
            "table inet hxfault {{\n chain fault_in {{ type filter hook input priority 0; {rule}; }}\n chain fault_out {{ type filter hook output priority 0; {rule}; }}\n}}\n"
        );
        let mut child = Command::new("ip")
            .args(["netns", "exec", &self.station, "nft", "-f", "-"])
            .stdin(Stdio::piped())
            .spawn()
            .unwrap();
        use std::io::Write as _;
        child
            .stdin
            .take()
            .unwrap()
            .write_all(script.as_bytes())
            .unwrap();
        assert!(child.wait().unwrap().success(), "nft {rule}");
    }

    fn nft_clear(&self) {
        must(&[
            "ip",
            "netns",
            "exec",
            &self.station,
            "nft",
            "delete",
            "table",
            "inet",
            "hxfault",
        ]);
    }

    fn carrier(&self, up: bool) {
        must(&[
            "ip",
            "-n",
            &self.station,
            "link",
            "set",
            &self.veth_s,
            if up { "up" } else { "down" },
        ]);
    }
}

impl Drop for TwoComputers {
    fn drop(&mut self) {
        self.cleanup();
    }
}

/// What breaks, when.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Fault {
    None,
    Blackhole,
    Carrier,
    KillStationBridge,
    KillRobotBridge,
    RandomLoss,
    WrongCredentials,
}

/// What the robot recorded, and when the fault began (CLOCK_MONOTONIC, ns).
struct Outcome {
    run: RecordedRun,
    station: RecordedRun,
    record: PathBuf,
    fault_ns: u64,
    station_ok: bool,
    listed: String,
}

fn pkill_bridge(prefix: &str) {
    // The bridge's service file is in its run's work folder, named by the prefix.
    let out = Command::new("pgrep")
        .args(["-f", &format!("hexapod-bridge .*{prefix}")])
        .output()
        .unwrap();
    let pids = String::from_utf8_lossy(&out.stdout);
    let pid = pids
        .lines()
        .next()
        .unwrap_or_else(|| panic!("no bridge of {prefix} running"));
    must(&["kill", "-9", pid]);
}

fn run_case(n: u8, fault: Fault) -> Option<Outcome> {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let net = match TwoComputers::new(n) {
        Ok(net) => net,
        Err(why) => {
            eprintln!("SKIPPED station case {fault:?}: {why}");
            return None;
        }
    };
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("station-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("robot.txt"), CREDENTIALS).unwrap();
    let station_creds = if fault == Fault::WrongCredentials {
        WRONG
    } else {
        CREDENTIALS
    };
    std::fs::write(dir.join("station.txt"), station_creds).unwrap();
    std::fs::write(dir.join("operator.toml"), SCRIPT).unwrap();
    let record = dir.join("robot.mcap");
    let robot_prefix = format!("hxst_r{}_{n}", std::process::id());
    let station_prefix = format!("hxst_s{}_{n}", std::process::id());
    let hexapod = env!("CARGO_BIN_EXE_hexapod");
    let robot_log = std::fs::File::create(dir.join("robot.log")).unwrap();
    let mut robot: Child = Command::new("ip")
        .args(["netns", "exec", &net.robot, hexapod, "run", "--headless"])
        .args([
            "--scenario",
            &workspace()
                .join("configs/scenarios/teleop.toml")
                .display()
                .to_string(),
        ])
        .args(["--listen", &net.endpoint(), "--robot-name", "osu"])
        .arg("--credentials")
        .arg(dir.join("robot.txt"))
        .args([
            "--duration",
            &ROBOT_S.to_string(),
            "--prefix",
            &robot_prefix,
        ])
        .arg("--record")
        .arg(&record)
        .current_dir(workspace())
        .stdout(robot_log.try_clone().unwrap())
        .stderr(robot_log)
        .spawn()
        .unwrap();
    // The robot's graph up (its bridge listening) before the station connects.
    std::thread::sleep(Duration::from_millis(2500));
    let listed = Command::new("ip")
        .args(["netns", "exec", &net.station, hexapod, "station", "--list"])
        .args(["--connect", &net.endpoint()])
        .arg("--credentials")
        .arg(dir.join("station.txt"))
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    let station_log = std::fs::File::create(dir.join("station.log")).unwrap();
    let started = Instant::now();
    let mut station = Command::new("ip")
        .args([
            "netns",
            "exec",
            &net.station,
            hexapod,
            "station",
            "--headless",
        ])
        .args([
            "--connect",
            &net.endpoint(),
            "--robot",
            "osu",
            "--connect-timeout",
            "5",
        ])
        .arg("--credentials")
        .arg(dir.join("station.txt"))
        .arg("--script")
        .arg(dir.join("operator.toml"))
        .arg("--record")
        .arg(dir.join("station.mcap"))
        .args(["--prefix", &station_prefix])
        .current_dir(workspace())
        .stdout(station_log.try_clone().unwrap())
        .stderr(station_log)
        .spawn()
        .unwrap();
    let wait_until = |s: f64| {
        let t = started + Duration::from_secs_f64(s);
        if let Some(d) = t.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    };
    wait_until(FAULT_AT_S);
    let fault_ns = monotonic_ns();
    match fault {
        Fault::Blackhole => net.nft("drop"),
        Fault::RandomLoss => net.nft("numgen random mod 100 < 30 drop"),
        Fault::Carrier => net.carrier(false),
        Fault::KillStationBridge => pkill_bridge(&station_prefix),
        Fault::KillRobotBridge => pkill_bridge(&robot_prefix),
        Fault::None | Fault::WrongCredentials => {}
    }
    if matches!(fault, Fault::Blackhole | Fault::Carrier | Fault::RandomLoss) {
        wait_until(FAULT_AT_S + fault_for_s(fault));
        match fault {
            Fault::Carrier => net.carrier(true),
            _ => net.nft_clear(),
        }
    }
    let station_ok = station.wait().unwrap().success();
    let robot_ok = robot.wait().unwrap().success();
    // Neither side leaves anything in shared memory, whatever the fault.
    for prefix in [&station_prefix, &robot_prefix] {
        let left: Vec<String> = std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| hexapod_runtime::graph::is_segment_of(n, prefix))
            .collect();
        assert!(left.is_empty(), "{prefix} left {left:?} ({fault:?})");
    }
    let log = std::fs::read_to_string(dir.join("robot.log")).unwrap_or_default();
    assert!(robot_ok, "the robot's run failed ({fault:?}):\n{log}");
    let run = RecordedRun::load(&record).unwrap();
    let station_run = RecordedRun::load(&dir.join("station.mcap")).unwrap();
    drop(net);
    Some(Outcome {
        run,
        station: station_run,
        record,
        fault_ns,
        station_ok,
        listed,
    })
}

/// How many of a recording's samples `is` says yes to.
fn count(run: &RecordedRun, is: impl Fn(&Sample) -> bool) -> usize {
    run.samples.iter().filter(|(_, s)| is(s)).count()
}

impl Outcome {
    fn commands(&self) -> impl Iterator<Item = (u64, &hexapod_ipc_types::Command)> {
        self.run.samples.iter().filter_map(|(t, s)| match s {
            Sample::Command(c) => Some((*t, c)),
            _ => None,
        })
    }

    fn plans(&self) -> impl Iterator<Item = (u64, &hexapod_ipc_types::Plan)> {
        self.run.samples.iter().filter_map(|(t, s)| match s {
            Sample::Plan(p) => Some((*t, p)),
            _ => None,
        })
    }

    fn events(&self, kind: EventKind) -> Vec<(u64, &hexapod_ipc_types::Event)> {
        self.run
            .samples
            .iter()
            .filter_map(|(t, s)| match s {
                Sample::Event(e) if e.kind == kind as u32 => Some((*t, e)),
                _ => None,
            })
            .collect()
    }

    fn walking(p: &hexapod_ipc_types::Plan) -> bool {
        p.mode == b'D' && p.body_linear_m_s.x.hypot(p.body_linear_m_s.y) > 1e-4
    }

    /// The vehicle walked under the station's stick before the fault.
    fn drove_before_fault(&self) {
        let driven = self
            .commands()
            .filter(|(t, c)| {
                *t < self.fault_ns && c.driver == Driver::Remote as u8 && c.deadman == 1
            })
            .count();
        assert!(
            driven > 100,
            "the station drove before the fault: {driven} commands"
        );
        let walking = self
            .plans()
            .filter(|(t, p)| *t < self.fault_ns && Self::walking(p))
            .count();
        assert!(
            walking > 100,
            "the vehicle walked before the fault: {walking} plans"
        );
    }

    /// Halted, with LINK LOST recorded, within 300 ms of the fault; returns when.
    fn halted_within_300_ms(&self) -> u64 {
        let lost = self.events(EventKind::LinkLost);
        let (t_lost, lost_event) = *lost
            .iter()
            .find(|(t, _)| *t >= self.fault_ns)
            .expect("LINK LOST recorded after the fault");
        let (t_halt, _) = self
            .plans()
            .find(|(t, p)| *t >= self.fault_ns && p.mode == b'H')
            .expect("a Halt plan after the fault");
        let ms = |t: u64| (t - self.fault_ns) as f64 / 1e6;
        eprintln!(
            "fault -> LINK LOST {:.0} ms, -> Halt plan {:.0} ms",
            ms(t_lost),
            ms(t_halt)
        );
        assert!(
            ms(t_lost) <= 300.0,
            "LINK LOST {:.0} ms after the fault",
            ms(t_lost)
        );
        assert!(
            ms(t_halt) <= 300.0,
            "halted {:.0} ms after the fault",
            ms(t_halt)
        );
        // And it stays halted (no walking plan) until a re-arm, if any.
        let (rearm, rearm_tick) = self
            .events(EventKind::LinkRearmed)
            .into_iter()
            .map(|(t, e)| (t, e.stamp.tick))
            .find(|&(t, _)| t > t_halt)
            .unwrap_or((u64::MAX, u64::MAX));
        let walked = self
            .plans()
            .filter(|(t, p)| *t > t_halt + 50_000_000 && *t < rearm && Self::walking(p))
            .count();
        assert_eq!(walked, 0, "no walking between the halt and the re-arm");
        let flagged = self
            .commands()
            .filter(|(_, c)| c.stamp.tick >= lost_event.stamp.tick && c.stamp.tick < rearm_tick)
            .all(|(_, c)| {
                StampFlags(c.stamp.flags).contains(StampFlags::LINK_LOST) && c.mode == b'H'
            });
        assert!(
            flagged,
            "every command between the loss and the re-arm is Halt, LINK LOST"
        );
        t_halt
    }

    /// After the link returned the vehicle stayed still until the scripted operator re-armed
    /// it, and then walked again.
    fn rearmed_only_on_purpose(&self) {
        let back = self.events(EventKind::LinkReturned);
        let (t_back, _) = *back.first().expect("the link came back (LinkReturned)");
        let rearms: Vec<u64> = self
            .events(EventKind::LinkRearmed)
            .into_iter()
            .map(|(t, _)| t)
            .collect();
        let t_rearm = *rearms
            .iter()
            .find(|&&t| t > t_back)
            .expect("re-armed after the return");
        assert!(
            t_rearm - t_back > 200_000_000,
            "still for a while after the return: re-armed {} ms after it",
            (t_rearm - t_back) / 1_000_000
        );
        let walked_after = self
            .plans()
            .filter(|(t, p)| *t > t_rearm && Self::walking(p))
            .count();
        assert!(
            walked_after > 50,
            "it walks again once re-armed: {walked_after} plans"
        );
    }
}

#[test]
fn the_station_drives_the_robot_through_the_link() {
    let Some(o) = run_case(1, Fault::None) else {
        return;
    };
    assert!(o.station_ok, "the scripted station ends cleanly");
    assert!(
        o.listed.lines().any(|l| l == "osu"),
        "station --list names the robot: {:?}",
        o.listed
    );
    o.drove_before_fault();
    assert!(
        o.events(EventKind::LinkLost).is_empty(),
        "no LINK LOST on a good link"
    );
    let remote = count(&o.run, |s| matches!(s, Sample::Remote(_)));
    assert!(
        remote > 300,
        "the remote input is recorded as it arrived: {remote}"
    );
    let links = count(&o.run, |s| matches!(s, Sample::Link(_)));
    assert!(
        links > 20,
        "the bridge's link state and counters are recorded: {links}"
    );
    // The station's side is recorded: what the robot sent, and its own view of the link.
    let plans = count(&o.station, |s| matches!(s, Sample::Plan(_)));
    assert!(
        plans > 100,
        "the station recorded the robot's plans: {plans}"
    );
    let mut rtt_ms: Vec<f64> = o
        .station
        .samples
        .iter()
        .filter_map(|(_, s)| match s {
            Sample::Link(l) if l.side == 2 && l.connected == 1 && l.round_trip_ns > 0 => {
                Some(l.round_trip_ns as f64 / 1e6)
            }
            _ => None,
        })
        .collect();
    assert!(
        rtt_ms.len() > 20,
        "the station measured the round trip: {rtt_ms:?}"
    );
    rtt_ms.sort_by(f64::total_cmp);
    eprintln!(
        "round trip, ms: p50 {:.2}, max {:.2}",
        rtt_ms[rtt_ms.len() / 2],
        rtt_ms[rtt_ms.len() - 1]
    );
    // `hexapod profile` shows the network hop as a stage (one machine: one clock).
    let out = common::hexapod(&["profile", "--json", &o.record.display().to_string()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let p: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for stage in ["station_to_bridge", "station_to_command"] {
        let s = &p["stages"][stage];
        eprintln!("{stage}: {s}");
        assert!(s["count"].as_u64().unwrap() > 300, "{stage}: {s}");
        let (p50, p99) = (s["p50"].as_f64().unwrap(), s["p99"].as_f64().unwrap());
        assert!(0.0 < p50 && p50 <= p99 && p99 < 200_000.0, "{stage}: {s}");
    }
}

#[test]
fn a_silent_blackhole_halts_within_300_ms_and_the_robot_waits_to_be_re_armed() {
    let Some(o) = run_case(2, Fault::Blackhole) else {
        return;
    };
    o.drove_before_fault();
    o.halted_within_300_ms();
    o.rearmed_only_on_purpose();
}

#[test]
fn a_carrier_loss_halts_within_300_ms_and_the_robot_waits_to_be_re_armed() {
    let Some(o) = run_case(3, Fault::Carrier) else {
        return;
    };
    o.drove_before_fault();
    o.halted_within_300_ms();
    o.rearmed_only_on_purpose();
}

#[test]
fn the_station_bridge_killed_halts_within_300_ms() {
    let Some(o) = run_case(4, Fault::KillStationBridge) else {
        return;
    };
    assert!(!o.station_ok, "a station whose bridge died says so");
    o.drove_before_fault();
    o.halted_within_300_ms();
}

#[test]
fn the_robot_bridge_killed_halts_within_300_ms() {
    let Some(o) = run_case(5, Fault::KillRobotBridge) else {
        return;
    };
    o.drove_before_fault();
    o.halted_within_300_ms();
    let restarted = o.events(EventKind::ServiceRestarted);
    assert!(!restarted.is_empty(), "the robot's bridge is restarted");
}

#[test]
fn thirty_percent_random_loss_does_not_stop_the_vehicle() {
    let Some(o) = run_case(6, Fault::RandomLoss) else {
        return;
    };
    o.drove_before_fault();
    let end = o.fault_ns + (LOSS_FOR_S * 1e9) as u64;
    let arrivals: Vec<u64> = o
        .run
        .samples
        .iter()
        .filter_map(|(t, s)| matches!(s, Sample::Remote(_)).then_some(*t))
        .filter(|t| (o.fault_ns..end).contains(t))
        .collect();
    // From the loss's start, through every arrival, to its end.
    let edges: Vec<u64> = std::iter::once(o.fault_ns)
        .chain(arrivals.iter().copied())
        .chain(std::iter::once(end))
        .collect();
    let gap_ms = edges
        .windows(2)
        .map(|w| (w[1] - w[0]) / 1_000_000)
        .max()
        .unwrap_or(0);
    eprintln!(
        "30 % loss: {} samples arrived, the longest gap {gap_ms} ms",
        arrivals.len()
    );
    assert!(
        o.events(EventKind::LinkLost).is_empty() && gap_ms < 200,
        "no LINK LOST under 30 % loss (longest gap {gap_ms} ms)"
    );
    let walking = o
        .plans()
        .filter(|(t, p)| *t > o.fault_ns && *t < end && Outcome::walking(p))
        .count();
    assert!(
        walking > 100,
        "it walked on through the loss: {walking} plans"
    );
}

#[test]
fn a_station_with_wrong_credentials_is_refused_and_moves_nothing() {
    let Some(o) = run_case(7, Fault::WrongCredentials) else {
        return;
    };
    assert!(!o.station_ok, "the refused station fails, saying why");
    let remote = count(&o.run, |s| matches!(s, Sample::Remote(_)));
    assert_eq!(remote, 0, "none of its samples reached the input");
    let walking = o.plans().filter(|(_, p)| Outcome::walking(p)).count();
    assert_eq!(walking, 0, "the vehicle never moved");
    assert!(
        o.commands()
            .all(|(_, c)| StampFlags(c.stamp.flags).contains(StampFlags::LINK_LOST)),
        "every command is Halt, waiting for a station"
    );
}
