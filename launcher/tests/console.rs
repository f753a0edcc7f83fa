//! The operator console in a real terminal: `hexapod run --console` in a tmux pane, driven by
//! keys sent to the pane and checked on the captured screen, then in the recording. The keys are
//! the operator's (I before N, N, I, D, then the arrow "stick" keys, then q), so this is the
//! path a user takes: terminal -> hexapod-display -> `key` topic -> input -> planner -> display.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use hexapod_ipc_types::{Source, key_codes};
use hexapod_recording::recording::{RecordedRun, Sample};

/// A tmux server of this test's own (its own socket), killed when the test ends.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn start(name: &str, width: u16, height: u16, command: &str) -> Tmux {
        let socket = format!("hexapod-{name}-{}", std::process::id());
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let ok = Command::new("tmux")
            .args(["-L", &socket, "-f", "/dev/null", "new-session", "-d"])
            .args(["-x", &width.to_string(), "-y", &height.to_string()])
            .arg("-c")
            .arg(&root)
            .args(["-s", "console", command])
            .env("TERM", "xterm-256color")
            .status()
            .unwrap_or_else(|e| panic!("tmux is needed for the console test (make deps): {e}"))
            .success();
        assert!(ok, "tmux could not start a session");
        Tmux { socket }
    }

    fn pane(&self) -> String {
        let out = Command::new("tmux")
            .args(["-L", &self.socket, "capture-pane", "-p", "-t", "console"])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    fn keys(&self, keys: &[&str]) {
        for k in keys {
            let ok = Command::new("tmux")
                .args(["-L", &self.socket, "send-keys", "-t", "console", k])
                .status()
                .unwrap()
                .success();
            assert!(ok, "tmux send-keys {k}");
            // One key per console frame (20 Hz), as a hand would type them.
            std::thread::sleep(Duration::from_millis(120));
        }
    }

    /// Waits until the pane shows what `ok` looks for; panics with the pane if it never does.
    fn wait_for(&self, what: &str, timeout_s: u64, ok: impl Fn(&str) -> bool) -> String {
        let until = Instant::now() + Duration::from_secs(timeout_s);
        loop {
            let pane = self.pane();
            if ok(&pane) {
                return pane;
            }
            if Instant::now() > until {
                panic!("the console did not show {what} within {timeout_s} s:\n{pane}");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn wait_text(&self, text: &str, timeout_s: u64) -> String {
        self.wait_for(&format!("{text:?}"), timeout_s, |p| p.contains(text))
    }

    /// Waits until one capture shows every one of `texts`. A capture can catch the console
    /// half-way through drawing a frame (a large frame reaches tmux in several writes, more so
    /// on a loaded machine), so what one frame must show together is waited for together.
    fn wait_all(&self, texts: &[&str], timeout_s: u64) -> String {
        self.wait_for(&format!("{texts:?}"), timeout_s, |p| {
            texts.iter().all(|t| p.contains(t))
        })
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux")
            .args(["-L", &self.socket, "kill-server"])
            .status();
    }
}

fn work_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The shell command of a run in the pane: its exit code lands in a file; the pane stays open.
fn run_command(args: &str, exit_file: &Path) -> String {
    format!(
        "{} run --console {args}; echo $? > {}; sleep 600",
        env!("CARGO_BIN_EXE_hexapod"),
        exit_file.display()
    )
}

fn wait_exit(exit_file: &Path, tmux: &Tmux) -> i32 {
    let until = Instant::now() + Duration::from_secs(20);
    loop {
        if let Ok(t) = std::fs::read_to_string(exit_file)
            && !t.trim().is_empty()
        {
            return t.trim().parse().unwrap();
        }
        if Instant::now() > until {
            panic!("the run did not end:\n{}", tmux.pane());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The plan's commanded forward velocity the console shows (`plan u +0.025`).
fn shown_u(pane: &str) -> Option<f64> {
    let at = pane.find("plan u ")?;
    pane[at + 7..].split_whitespace().next()?.parse().ok()
}

/// The stick's fore/aft deflection the input line shows (`fwd +0.30`).
fn shown_fwd(pane: &str) -> Option<f64> {
    let at = pane.find(" fwd ")?;
    pane[at + 5..].split_whitespace().next()?.parse().ok()
}

/// The operator's first drive, at one terminal size: N, I, a refused lift (CRITICAL names the
/// foot), D with the arrows, H (the input line still holds the stick, the plan stops), D again
/// (it walks at the held stick), J (the assignment by name), reading ESM and the static margin
/// on the way.
fn first_drive(name: &str, width: u16, height: u16) {
    let dir = work_dir(name);
    let exit_file = dir.join("exit");
    let prefix = format!("hx{name}_{}_", std::process::id());
    let tmux = Tmux::start(
        name,
        width,
        height,
        &run_command(
            &format!(
                "--scenario configs/scenarios/operator.toml --prefix {prefix} --record {}",
                dir.join("run.mcap").display()
            ),
            &exit_file,
        ),
    );
    // The script drives, the mode help says what comes first, and the key help is one line
    // at the bottom, not wrapped (all in one complete frame).
    let help = "q quit  H halt, holds stick  X stop, zeroes stick";
    tmux.wait_for("the first frame complete, with one help line", 30, |p| {
        ["MODE H Halt", "input script", "I needs a normalized body"]
            .iter()
            .all(|t| p.contains(t))
            && p.lines().last().is_some_and(|l| l.starts_with(help))
    });
    tmux.keys(&["N"]);
    tmux.wait_text("MODE N Normalize Body", 10);
    tmux.wait_text("MODE H Halt", 40);
    tmux.keys(&["I"]);
    tmux.wait_text("MODE I Tripod Initialize", 10);
    tmux.wait_text("MODE H Halt", 40);
    // On the tripod Tripod Initialize leaves, foot 1 is critical: lifting it is refused, and
    // the console says which foot and why.
    tmux.keys(&["F", "1", "<"]);
    tmux.wait_all(
        &[
            "CRITICAL: foot 1, lifting it leaves",
            "leg 1",
            "ESM ",
            "static margin ",
            "critical feet 1",
        ],
        10,
    );
    tmux.keys(&["Space", "D", "Up", "Up", "Up"]);
    tmux.wait_text("MODE D Dual Tripod", 10);
    tmux.wait_for("the plan walking forward", 20, |p| {
        shown_u(p).is_some_and(|u| u > 0.0)
    });
    // H: the plan stops, the input line still shows the stick the operator holds.
    tmux.keys(&["H"]);
    tmux.wait_for("a halt at a zero plan, the stick held", 10, |p| {
        p.contains("MODE H Halt")
            && shown_u(p) == Some(0.0)
            && shown_fwd(p) == Some(0.3)
            && p.contains("input keys")
    });
    // D again walks at the held stick.
    tmux.keys(&["D"]);
    tmux.wait_for("walking again", 20, |p| {
        p.contains("MODE D Dual Tripod") && shown_u(p).is_some_and(|u| u > 0.0)
    });
    // J under the held stick is refused, and the console says why; centred, it switches.
    tmux.keys(&["J"]);
    tmux.wait_text("last key J: centre the stick first", 10);
    tmux.keys(&["Space", "J"]);
    tmux.wait_all(&["J turning centre", "ESM ", "static margin "], 10);
    tmux.keys(&["q"]);
    assert_eq!(wait_exit(&exit_file, &tmux), 0, "{}", tmux.pane());
}

#[test]
fn a_first_drive_on_a_large_terminal() {
    first_drive("drive200", 200, 55);
}

#[test]
fn a_first_drive_on_an_80x24_terminal() {
    first_drive("drive80", 80, 24);
}

/// Inside the top view's box: the left part of the pane without its title line, its bottom
/// border and the help lines under it.
fn top_view(pane: &str, width: usize) -> String {
    let lines: Vec<&str> = pane.lines().collect();
    let inside = &lines[1.min(lines.len())..lines.len().saturating_sub(3).max(1)];
    inside
        .iter()
        .map(|l| {
            l.chars()
                .skip(1)
                .take(width * 58 / 100 - 2)
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_operator_drives_through_the_modes_from_the_console() {
    let dir = work_dir("console-drive");
    let record = dir.join("run.mcap");
    let exit_file = dir.join("exit");
    let prefix = format!("hxconsole_{}_", std::process::id());
    let tmux = Tmux::start(
        "drive",
        140,
        44,
        &run_command(
            &format!(
                "--scenario configs/scenarios/operator.toml --prefix {prefix} --record {}",
                record.display()
            ),
            &exit_file,
        ),
    );
    tmux.wait_all(&["MODE H Halt", "q quit"], 30);

    // Tripod Initialize before Normalize Body: refused with the seed's message.
    tmux.keys(&["I"]);
    tmux.wait_text("BODY MUST FIRST BE NORMALIZED", 10);
    tmux.keys(&["N"]);
    tmux.wait_text("MODE N Normalize Body", 10);
    tmux.wait_text("MODE H Halt", 40);
    tmux.keys(&["I"]);
    tmux.wait_text("MODE I Tripod Initialize", 10);
    tmux.wait_text("MODE H Halt", 40);
    tmux.keys(&["D"]);
    let pane = tmux.wait_text("MODE D Dual Tripod", 10);
    assert!(!pane.contains("BODY MUST FIRST BE NORMALIZED"), "{pane}");
    // Stick keys: three steps forward.
    tmux.keys(&["Up", "Up", "Up"]);
    tmux.wait_for("a forward velocity and the stability numbers", 10, |p| {
        shown_u(p).is_some_and(|u| u > 0.0)
            && ["ESM ", "static margin", "critical feet", "pitch", "roll"]
                .iter()
                .all(|t| p.contains(t))
    });
    // The view: the support polygon and reach circles (braille lines), support feet X, feet in
    // transfer o once the tripods step.
    let braille = |p: &str| {
        p.chars()
            .filter(|c| ('\u{2801}'..='\u{28ff}').contains(c))
            .count()
    };
    tmux.wait_for(
        "a tripod in transfer, the polygons and circles drawn",
        20,
        |p| {
            let view = top_view(p, 140);
            view.contains('o') && view.contains('X') && braille(p) > 200
        },
    );

    tmux.keys(&["q"]);
    assert_eq!(wait_exit(&exit_file, &tmux), 0, "{}", tmux.pane());
    let pane = tmux.wait_text("console closed", 5);
    assert!(
        pane.contains("hexapod run:"),
        "the terminal is back:\n{pane}"
    );

    // The recording has the operator's keys, from the display, in order, and what they did.
    let run = RecordedRun::load(&record).unwrap();
    let keys: Vec<char> = run
        .topic(|s| match s {
            Sample::Key(k) => Some(*k),
            _ => None,
        })
        .inspect(|k| assert_eq!(k.stamp.source, Source::Display as u32))
        .map(|k| char::from_u32(k.code).unwrap())
        .collect();
    let up = key_codes::UP;
    assert_eq!(keys, ['I', 'N', 'I', 'D', up, up, up], "{keys:?}");
    let plans: Vec<_> = run.plans().collect();
    assert!(plans.iter().any(|p| p.mode == b'N'));
    assert!(plans.iter().any(|p| p.mode == b'I'));
    let walking = plans
        .iter()
        .filter(|p| p.mode == b'D' && p.command_velocity.x > 0.0)
        .count();
    assert!(walking > 0, "the vehicle walked in Dual Tripod");
    // The console never held the control loop up.
    let late = run
        .events()
        .filter(|e| e.kind == hexapod_ipc_types::EventKind::ServiceLate as u32)
        .count();
    assert_eq!(late, 0);
}

#[test]
fn the_console_closes_and_gives_the_terminal_back_when_the_run_ends() {
    let dir = work_dir("console-end");
    let exit_file = dir.join("exit");
    let prefix = format!("hxconsole_end_{}_", std::process::id());
    let tmux = Tmux::start(
        "end",
        120,
        40,
        &run_command(
            &format!(
                "--scenario configs/scenarios/stand-4s.toml --ticks 200 --prefix {prefix} --record {}",
                dir.join("run.mcap").display()
            ),
            &exit_file,
        ),
    );
    tmux.wait_text("MODE D Dual Tripod", 30);
    assert_eq!(wait_exit(&exit_file, &tmux), 0, "{}", tmux.pane());
    let pane = tmux.wait_text("hexapod run: 200 ticks", 5);
    assert!(!pane.contains("console closed"), "{pane}");
    assert!(
        !pane.contains("MODE D"),
        "the console's screen is gone:\n{pane}"
    );
}

/// The demo waits for its driver: while the script drives, the console counts its end down and
/// the run ends with it; once the operator has taken over, the run goes on past the script's
/// end until q.
#[test]
fn the_run_waits_for_its_driver_once_the_operator_takes_over() {
    for take_over in [false, true] {
        let name = if take_over {
            "driver-taken"
        } else {
            "driver-script"
        };
        let dir = work_dir(name);
        let exit_file = dir.join("exit");
        let record = dir.join("run.mcap");
        let prefix = format!("hx{}_{}_", name.replace('-', ""), std::process::id());
        let tmux = Tmux::start(
            name,
            120,
            40,
            &run_command(
                &format!(
                    "--scenario configs/scenarios/stand-4s.toml --prefix {prefix} --record {}",
                    record.display()
                ),
                &exit_file,
            ),
        );
        // The run's time in seconds, and the script's end counted down.
        tmux.wait_all(&["MODE D Dual Tripod", "script ends in ", "t "], 30);
        if !take_over {
            assert_eq!(wait_exit(&exit_file, &tmux), 0, "{}", tmux.pane());
            let pane = tmux.wait_text("hexapod run: 400 ticks", 5);
            assert!(!pane.contains("console closed"), "{pane}");
            continue;
        }
        tmux.keys(&["Up"]);
        tmux.wait_for("the keys driving, the countdown gone", 10, |p| {
            p.contains("input keys") && !p.contains("script ends in")
        });
        // Past the script's four seconds, and still running.
        tmux.wait_for("the run going on past the script's end", 30, |p| {
            p.lines().any(|l| {
                l.split("t ")
                    .nth(1)
                    .and_then(|r| r.split(" s").next())
                    .and_then(|t| t.trim().parse::<f64>().ok())
                    .is_some_and(|t| t > 6.0)
            })
        });
        assert!(
            std::fs::read_to_string(&exit_file).is_err(),
            "still running"
        );
        tmux.keys(&["q"]);
        assert_eq!(wait_exit(&exit_file, &tmux), 0, "{}", tmux.pane());
        let run = RecordedRun::load(&record).unwrap();
        let last = run.plans().map(|p| p.stamp.tick).max().unwrap();
        assert!(
            last > 600,
            "the run went past the script's 400 ticks: {last}"
        );
    }
}

/// `hexapod replay FILE --console`: the recording plays into the console; space pauses, `.`
/// steps a tick, `g` seeks to a tick typed, `n` jumps to the next event, q ends it.
#[test]
fn a_recording_plays_pauses_steps_and_seeks_in_the_console() {
    let dir = work_dir("replay-console");
    let exit_file = dir.join("exit");
    let tmux = Tmux::start(
        "replay",
        120,
        40,
        &format!(
            "{} replay recordings/golden/walk-short.mcap --console; echo $? > {}; sleep 600",
            env!("CARGO_BIN_EXE_hexapod"),
            exit_file.display()
        ),
    );
    tmux.wait_all(&["PLAYING tick ", "MODE "], 30);
    tmux.keys(&["Space"]);
    let pane = tmux.wait_text("PAUSED tick ", 10);
    let shown = |pane: &str| -> u64 {
        let at = pane.find("PAUSED tick ").unwrap() + 12;
        pane[at..].split('/').next().unwrap().parse().unwrap()
    };
    let paused = shown(&pane);
    tmux.keys(&["."]);
    tmux.wait_text(&format!("PAUSED tick {}/2999", paused + 1), 10);
    tmux.keys(&["g", "1", "2", "0", "0", "Enter"]);
    let pane = tmux.wait_text("PAUSED tick 1200/2999 t 12.0 s", 10);
    // The console shows that tick, as the run did: its time on the panel's head.
    assert!(pane.contains("t 12.0 s"), "{pane}");
    tmux.keys(&["n"]);
    tmux.wait_for("the next event's tick", 10, |p| {
        p.contains("last event tick ") && p.find("PAUSED tick ").is_some_and(|_| shown(p) > 1200)
    });
    tmux.keys(&["q"]);
    assert_eq!(wait_exit(&exit_file, &tmux), 0, "{}", tmux.pane());
}

#[test]
fn the_console_without_a_terminal_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args(["run", "--console", "--lockstep", "--ticks", "10"])
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--console needs a terminal"), "{err}");
}

#[test]
fn the_operator_reaches_the_precision_footing_modes_from_the_console() {
    let dir = work_dir("console-footing");
    let exit_file = dir.join("exit");
    let prefix = format!("hxconsole_pf_{}_", std::process::id());
    let tmux = Tmux::start(
        "footing",
        140,
        44,
        &run_command(
            &format!(
                "--scenario configs/scenarios/operator.toml --prefix {prefix} --record {}",
                dir.join("run.mcap").display()
            ),
            &exit_file,
        ),
    );
    tmux.wait_text("MODE H Halt", 30);
    // The first frames may come before every foot is drawn (a loaded machine): wait for six.
    let pane = tmux.wait_for("six feet drawn", 10, |p| {
        top_view(p, 140).matches('X').count() == 6
    });
    assert!(
        !top_view(&pane, 140).contains('o'),
        "six feet down:\n{pane}"
    );
    // F, leg 1, twist up three steps: foot 1 lifts (o in the top view), the others hold.
    tmux.keys(&["F", "1", "<", "<", "<"]);
    tmux.wait_text("MODE F Foot Control", 10);
    tmux.wait_text("leg 1", 10);
    tmux.wait_for("foot 1 in transfer", 20, |p| top_view(p, 140).contains('o'));
    // Space stops it; L and A are the body motions; M with T is Manual Tripod.
    tmux.keys(&["Space", "L"]);
    tmux.wait_text("MODE L Linear Motion", 10);
    tmux.keys(&["A"]);
    tmux.wait_text("MODE A Angular Motion", 10);
    tmux.keys(&["M", "T"]);
    tmux.wait_text("MODE M Manual Tripod", 10);
    tmux.wait_text("sub-mode T", 10);
    tmux.keys(&["q"]);
    assert_eq!(wait_exit(&exit_file, &tmux), 0, "{}", tmux.pane());
}

/// Whether the `hexapod run --prefix PREFIX` process still exists.
fn launcher_alive(prefix: &str) -> bool {
    let needle = format!("--prefix\0{prefix}\0");
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(Result::ok)
        .any(|e| {
            std::fs::read(e.path().join("cmdline"))
                .is_ok_and(|c| c.windows(needle.len()).any(|w| w == needle.as_bytes()))
        })
}

#[test]
fn closing_the_terminal_stops_the_run_in_order_and_finishes_the_recording() {
    let dir = work_dir("console-hangup");
    let record = dir.join("run.mcap");
    let prefix = format!("hxconsole_hup_{}_", std::process::id());
    let tmux = Tmux::start(
        "hangup",
        120,
        40,
        &run_command(
            &format!(
                "--scenario configs/scenarios/operator.toml --prefix {prefix} --record {} --log-level info --foxglove 127.0.0.1:0",
                record.display()
            ),
            &dir.join("exit"),
        ),
    );
    // A service logs at start (the Foxglove view, INFO): what the services printed while the
    // console owned the terminal is shown after it closes, here to a terminal that is gone.
    // That print once panicked before the recording was finished.
    tmux.wait_text("MODE H Halt", 30);
    // The recorder is writing (the partial file grows past its header): the run is under way,
    // not starting (a start cut short leaves no recording, by design).
    let partial = hexapod_launcher::recording_file::partial_of(&record);
    let size = |p: &Path| std::fs::metadata(p).map_or(0, |m| m.len());
    let header = size(&partial);
    let until = Instant::now() + Duration::from_secs(20);
    while size(&partial) <= header + 4096 && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
    // The window closes: tmux hangs up the pane's terminal.
    let ok = Command::new("tmux")
        .args(["-L", &tmux.socket, "kill-session", "-t", "console"])
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let until = Instant::now() + Duration::from_secs(20);
    while launcher_alive(&prefix)
        || ["hexapod-sim", "hexapod-display", "hexapod-planner"]
            .iter()
            .any(|n| common::find_service(n, &prefix).is_some())
    {
        assert!(Instant::now() < until, "the run did not stop");
        std::thread::sleep(Duration::from_millis(50));
    }
    // The recording was finished (summary, index), ending with the launcher's stop event.
    let info = Command::new(env!("CARGO_BIN_EXE_hexapod"))
        .args(["info", "--json"])
        .arg(&record)
        .output()
        .unwrap();
    let info: serde_json::Value = serde_json::from_slice(&info.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&info.stderr)));
    assert_eq!(info["complete"], true, "{info}");
    let run = RecordedRun::load(&record).unwrap();
    let last = run.events().last().unwrap();
    assert_eq!(
        (last.kind, last.value),
        (hexapod_ipc_types::EventKind::Stopped as u32, 2),
        "stopped as interrupted"
    );
}
