//! A gamepad drives the graph: a virtual gamepad made through `/dev/uinput` (evdev), read by the
//! input service through gilrs exactly as a real one, during a real-time run. Checked in the
//! recording: with the deadman held, full stick forward is a full forward command; released,
//! the command is centred although the stick is still pushed; a button is its mode key; and
//! unplugging the pad mid-command gives a centred command from the next tick on.
//!
//! Where `/dev/uinput` does not exist or cannot be opened (containers, CI runners without the
//! module), the test says so and passes without running: there is no device to test with.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::Path;
use std::process::Command as Process;
use std::time::Duration;

use evdev::uinput::VirtualDevice;
use evdev::{
    AbsInfo, AbsoluteAxisCode, AttributeSet, EventType, InputEvent, KeyCode, UinputAbsSetup,
};
use hexapod_recording::recording::RecordedRun;

const UINPUT: &str = "/dev/uinput";

/// A virtual gamepad with the buttons and sticks of a common pad (evdev's gamepad codes, which
/// gilrs maps without a mapping file: BTN_TR is RightTrigger, the deadman of
/// configs/operator.toml; BTN_WEST is West, the N key).
fn virtual_pad() -> std::io::Result<VirtualDevice> {
    let mut keys = AttributeSet::<KeyCode>::new();
    for k in [
        KeyCode::BTN_SOUTH,
        KeyCode::BTN_EAST,
        KeyCode::BTN_NORTH,
        KeyCode::BTN_WEST,
        KeyCode::BTN_TL,
        KeyCode::BTN_TR,
        KeyCode::BTN_SELECT,
        KeyCode::BTN_START,
    ] {
        keys.insert(k);
    }
    let stick = AbsInfo::new(0, -32768, 32767, 16, 128, 0);
    let mut builder = VirtualDevice::builder()?
        .name("hexapod test gamepad")
        .with_keys(&keys)?;
    for axis in [
        AbsoluteAxisCode::ABS_X,
        AbsoluteAxisCode::ABS_Y,
        AbsoluteAxisCode::ABS_RX,
        AbsoluteAxisCode::ABS_RY,
    ] {
        builder = builder.with_absolute_axis(&UinputAbsSetup::new(axis, stick))?;
    }
    builder.build()
}

fn button(pad: &mut VirtualDevice, code: KeyCode, down: bool) {
    pad.emit(&[InputEvent::new(EventType::KEY.0, code.0, i32::from(down))])
        .unwrap();
}

fn stick_y(pad: &mut VirtualDevice, value: i32) {
    pad.emit(&[InputEvent::new(
        EventType::ABSOLUTE.0,
        AbsoluteAxisCode::ABS_Y.0,
        value,
    )])
    .unwrap();
}

#[test]
fn a_virtual_gamepad_drives_the_graph() {
    if !Path::new(UINPUT).exists() {
        eprintln!("skipped: {UINPUT} does not exist on this machine (no virtual gamepad possible)");
        return;
    }
    let mut pad = match virtual_pad() {
        Ok(pad) => pad,
        Err(e) => {
            eprintln!("skipped: cannot create a virtual gamepad through {UINPUT}: {e}");
            return;
        }
    };
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("pad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("run.mcap");
    let prefix = format!("hxpad_{}_", std::process::id());
    let child = Process::new(env!("CARGO_BIN_EXE_hexapod"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args([
            "run",
            "--json",
            "--gamepad",
            "--scenario",
            "configs/scenarios/operator.toml",
            "--ticks",
            "800",
            "--prefix",
            &prefix,
            "--record",
        ])
        .arg(&record)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    assert!(
        common::wait_for_service("hexapod-input", &prefix),
        "the graph did not start"
    );
    // gilrs opens the pad when the input service starts.
    std::thread::sleep(Duration::from_millis(1000));
    button(&mut pad, KeyCode::BTN_WEST, true);
    std::thread::sleep(Duration::from_millis(200));
    button(&mut pad, KeyCode::BTN_WEST, false);
    // Deadman held, stick full forward (evdev's Y grows downward).
    button(&mut pad, KeyCode::BTN_TR, true);
    stick_y(&mut pad, -32768);
    std::thread::sleep(Duration::from_millis(1000));
    // Deadman released, stick still forward.
    button(&mut pad, KeyCode::BTN_TR, false);
    std::thread::sleep(Duration::from_millis(1000));
    // Held again, then the pad is unplugged mid-command.
    button(&mut pad, KeyCode::BTN_TR, true);
    std::thread::sleep(Duration::from_millis(1000));
    drop(pad);
    let unplugged_ns = hexapod_runtime::monotonic_ns();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );

    let run = RecordedRun::load(&record).unwrap();
    let commands: Vec<_> = run.commands().collect();
    assert!(
        commands.iter().any(|c| c.mode == b'N'),
        "the West button is the N key"
    );
    let full = commands
        .iter()
        .filter(|c| c.deadman == 1 && c.axes[1] > 0.95)
        .count();
    assert!(
        full > 50,
        "deadman held, stick forward: full forward ({full} ticks)"
    );
    for c in &commands {
        assert!(c.axes.iter().all(|a| a.is_finite() && a.abs() <= 1.0));
        if c.deadman == 0 {
            assert_eq!(
                c.axes, [0.0; 3],
                "tick {}: released is centred",
                c.stamp.tick
            );
        }
    }
    // Unplugged while held and pushed: once the kernel has told gilrs (allow 50 ms), every
    // command is centred (with no pad the keyboard may drive, so the deadman may read 1).
    let after: Vec<_> = commands
        .iter()
        .filter(|c| c.stamp.t_pub_ns > unplugged_ns + 50_000_000)
        .collect();
    assert!(after.len() > 100, "the run went on after the unplug");
    for c in after {
        assert_eq!(
            c.axes, [0.0; 3],
            "tick {}: unplugged is centred",
            c.stamp.tick
        );
    }
    // And just before the unplug the pad was driving.
    assert!(
        commands
            .iter()
            .rfind(|c| c.stamp.t_pub_ns < unplugged_ns)
            .is_some_and(|c| c.deadman == 1 && c.axes[1] > 0.95)
    );
}
