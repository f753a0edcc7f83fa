//! `hexapod deploy`: the systemd unit, the iceoryx2 configuration and the udev rule, checked
//! field by field, by `systemd-analyze verify` where the machine has it, and by iceoryx2's own
//! configuration reader.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn deploy(out: &Path, extra: &[&str]) -> std::process::Output {
    let bin = Path::new(env!("CARGO_BIN_EXE_hexapod"));
    Command::new(bin)
        .current_dir(repo())
        .args(["deploy", "--config", "configs/graph.toml", "-o"])
        .arg(out)
        .arg("--bin-dir")
        .arg(bin.parent().unwrap())
        .args(extra)
        .output()
        .unwrap()
}

/// The unit's `Key=value` lines.
fn keys(unit: &str) -> Vec<(String, String)> {
    unit.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('['))
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| (k.to_owned(), v.to_owned()))
        .collect()
}

#[test]
fn the_kit_has_what_iceoryx2_real_time_and_the_serial_adapter_need() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("deploy-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = deploy(&out, &["--usb-id", "0403:6015", "--usb-serial", "A1B2C3"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let unit = std::fs::read_to_string(out.join("hexapod.service")).unwrap();
    let k = keys(&unit);
    let get = |key: &str| -> Vec<&str> {
        k.iter()
            .filter(|(a, _)| a == key)
            .map(|(_, v)| v.as_str())
            .collect()
    };
    assert_eq!(get("RemoveIPC"), ["no"]);
    assert_eq!(get("DynamicUser"), ["no"]);
    assert_eq!(get("User"), ["hexapod"]);
    assert_eq!(get("LimitMEMLOCK"), ["infinity"]);
    assert_eq!(get("LimitRTPRIO"), ["90"]);
    assert_eq!(get("Restart"), ["on-failure"]);
    assert_eq!(
        get("KillSignal"),
        ["SIGINT"],
        "a run ends in order: the recording is finished"
    );
    assert!(get("AmbientCapabilities")[0].contains("CAP_SYS_NICE"));
    assert!(get("AmbientCapabilities")[0].contains("CAP_IPC_LOCK"));
    assert_eq!(get("StateDirectory"), ["hexapod"]);
    assert_eq!(get("WorkingDirectory"), ["/var/lib/hexapod"]);
    let graph = std::fs::canonicalize(repo().join("configs/graph.toml")).unwrap();
    let bin = Path::new(env!("CARGO_BIN_EXE_hexapod"));
    assert_eq!(
        get("ExecStart"),
        [format!(
            "\"{}\" run --config \"{}\" --headless",
            bin.display(),
            graph.display()
        )
        .as_str()]
    );
    // No other user's /tmp, and a runtime folder of the service user's alone.
    assert_eq!(get("PrivateTmp"), ["yes"]);
    assert_eq!(get("RuntimeDirectory"), ["hexapod"]);
    assert_eq!(get("RuntimeDirectoryMode"), ["0700"]);
    assert_eq!(get("Environment"), ["TMPDIR=/run/hexapod"]);
    // CPUAffinity: every CPU the graph file places a process on.
    let g = hexapod_launcher::graph_config::GraphConfig::load(&graph).unwrap();
    let mut cpus: Vec<usize> = g
        .scheduling
        .control_cpus
        .iter()
        .chain(&g.scheduling.other_cpus)
        .copied()
        .collect();
    cpus.sort_unstable();
    cpus.dedup();
    let want: Vec<String> = cpus.iter().map(usize::to_string).collect();
    if want.is_empty() {
        assert!(get("CPUAffinity").is_empty());
    } else {
        assert_eq!(get("CPUAffinity"), [want.join(" ").as_str()]);
    }
    // systemd's own check, where this machine has systemd.
    match Command::new("systemd-analyze")
        .arg("verify")
        .arg(out.join("hexapod.service"))
        .output()
    {
        Ok(v) => assert!(
            v.status.success() && v.stderr.is_empty(),
            "systemd-analyze verify: {}",
            String::from_utf8_lossy(&v.stderr)
        ),
        Err(e) => println!("systemd-analyze not here ({e}): checked field by field only"),
    }

    let rule = std::fs::read_to_string(out.join("99-hexapod-serial.rules")).unwrap();
    let tty = rule
        .lines()
        .find(|l| l.starts_with("SUBSYSTEM==\"tty\""))
        .unwrap();
    for want in [
        "ATTRS{idVendor}==\"0403\"",
        "ATTRS{idProduct}==\"6015\"",
        "ATTRS{serial}==\"A1B2C3\"",
        "SYMLINK+=\"hexapod-link\"",
    ] {
        assert!(tty.contains(want), "{want} in {tty}");
    }
    assert!(rule.contains("ATTR{latency_timer}=\"1\""), "{rule}");

    let ice = out.join("iceoryx2.toml");
    hexapod_runtime::iceoryx2_config::check_config_file(&ice).unwrap();
    assert!(
        std::fs::read_to_string(&ice)
            .unwrap()
            .contains("[defaults.publish-subscribe]")
    );
    let steps = std::fs::read_to_string(out.join("INSTALL.txt")).unwrap();
    assert!(steps.contains("/etc/iceoryx2/iceoryx2.toml") && steps.contains("hexapod doctor"));
}

#[test]
fn bad_arguments_are_named() {
    let out =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("deploy-bad-{}", std::process::id()));
    let o = deploy(&out, &["--usb-id", "FTDI"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--usb-id"));
    let o = deploy(&out, &["--user", "a b"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--user"));
}

#[test]
fn no_value_injects_a_line_or_a_command_and_no_symlink_is_written_through() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("deploy-inject-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    // A crafted serial number would add a RUN+= command to the udev rule.
    let o = deploy(
        &out,
        &["--usb-serial", "A1\", RUN+=\"/bin/sh -c 'touch /tmp/pwned'"],
    );
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--usb-serial"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!out.join("99-hexapod-serial.rules").exists());
    // A newline in the binaries' folder would add an ExecStartPre= line.
    let bin = Path::new(env!("CARGO_BIN_EXE_hexapod"));
    let o = Command::new(bin)
        .current_dir(repo())
        .args(["deploy", "--config", "configs/graph.toml", "-o"])
        .arg(&out)
        .arg("--bin-dir")
        .arg("/opt/hexapod\nExecStartPre=/bin/sh -c id")
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--bin-dir"));
    assert!(!out.join("hexapod.service").exists());

    // A graph file whose path has a space: one argument, quoted.
    let spaced = out.join("my configs");
    std::fs::create_dir_all(&spaced).unwrap();
    std::fs::copy(repo().join("configs/graph.toml"), spaced.join("graph.toml")).unwrap();
    let o = Command::new(bin)
        .current_dir(repo())
        .args(["deploy", "-o"])
        .arg(&out)
        .arg("--config")
        .arg(spaced.join("graph.toml"))
        .arg("--bin-dir")
        .arg(bin.parent().unwrap())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let unit = std::fs::read_to_string(out.join("hexapod.service")).unwrap();
    let exec = keys(&unit)
        .into_iter()
        .find(|(k, _)| k == "ExecStart")
        .unwrap()
        .1;
    assert!(
        exec.contains(&format!(
            "--config \"{}\"",
            spaced.join("graph.toml").display()
        )),
        "{exec}"
    );

    // A symlink planted in the output folder is refused; its target is untouched.
    let target = out.join("target.txt");
    std::fs::write(&target, "precious").unwrap();
    std::fs::remove_file(out.join("INSTALL.txt")).unwrap();
    std::os::unix::fs::symlink(&target, out.join("INSTALL.txt")).unwrap();
    let o = deploy(&out, &[]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("symbolic link"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "precious");
    std::fs::remove_dir_all(&out).unwrap();
}
