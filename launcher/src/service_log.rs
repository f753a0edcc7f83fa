//! The services' logs, collected (docs/architecture.md, "Logs"): each service writes its
//! `tracing` events to its stderr, one JSON object a line (`hexapod_runtime::log`); a thread per
//! service reads them, shows each as a readable line (on the launcher's stderr, or in the
//! services' log file while the console owns the terminal) and hands it to the recorder, which
//! writes it as `/log` (`foxglove.Log`) with the service's name, the level and the tick. A line
//! that is not JSON (a panic's message, a library's print) is kept as it is, as a warning.

use std::io::{BufRead as _, BufReader, Write as _};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};

/// A log line's level (foxglove.Log's numbering).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Level {
    /// TRACE and DEBUG.
    Debug = 1,
    /// INFO.
    Info = 2,
    /// WARN.
    Warning = 3,
    /// ERROR.
    Error = 4,
}

impl Level {
    /// The level in `rcl_interfaces/msg/Log` numbers (10 debug, 20 info, 30 warn, 40 error).
    pub fn ros2(self) -> u8 {
        self as u8 * 10
    }

    fn parse(s: &str) -> Level {
        match s {
            "ERROR" => Level::Error,
            "WARN" => Level::Warning,
            "INFO" => Level::Info,
            _ => Level::Debug,
        }
    }

    /// As `tracing` names it.
    pub fn name(self) -> &'static str {
        match self {
            Level::Debug => "DEBUG",
            Level::Info => "INFO",
            Level::Warning => "WARN",
            Level::Error => "ERROR",
        }
    }
}

/// One line of a service's log.
#[derive(Clone, Debug, PartialEq)]
pub struct LogLine {
    /// The service (its binary).
    pub service: &'static str,
    /// Its level.
    pub level: Level,
    /// The message with its fields (`key=value`).
    pub message: String,
    /// Where it was logged.
    pub file: String,
    /// See `file`.
    pub line: u32,
    /// The service sent what it logged as an Event of its own too (the field `evented`), so
    /// it is not forwarded as a Log event again.
    pub evented: bool,
}

impl LogLine {
    /// The line a person reads.
    pub fn human(&self) -> String {
        format!("{} {}: {}", self.level.name(), self.service, self.message)
    }
}

/// A line of a service's stderr.
pub fn parse(service: &'static str, text: &str) -> LogLine {
    let raw = || LogLine {
        service,
        level: Level::Warning,
        message: text.trim_end().to_owned(),
        file: String::new(),
        line: 0,
        evented: false,
    };
    let Ok(serde_json::Value::Object(o)) = serde_json::from_str::<serde_json::Value>(text) else {
        return raw();
    };
    let Some(level) = o.get("level").and_then(|l| l.as_str()) else {
        return raw();
    };
    let mut message = o
        .get("message")
        .and_then(|m| m.as_str())
        .unwrap_or_default()
        .to_owned();
    for (k, v) in &o {
        if matches!(
            k.as_str(),
            "timestamp" | "level" | "message" | "target" | "filename" | "line_number" | "evented"
        ) {
            continue;
        }
        let v = match v {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        message.push_str(&format!(" {k}={v}"));
    }
    // A service's last word names it already (`hexapod-foxglove: cannot serve ...`); the line
    // is shown and recorded under its name, once.
    if let Some(rest) = message
        .strip_prefix(service)
        .and_then(|m| m.strip_prefix(": "))
    {
        message = rest.to_owned();
    }
    LogLine {
        service,
        level: Level::parse(level),
        message,
        file: o
            .get("filename")
            .and_then(|f| f.as_str())
            .unwrap_or_default()
            .to_owned(),
        line: o.get("line_number").and_then(|l| l.as_u64()).unwrap_or(0) as u32,
        evented: o.get("evented").and_then(|e| e.as_bool()).unwrap_or(false),
    }
}

/// The recording's log channel.
pub const LOG_TOPIC: &str = "/log";

/// The log channel as the 3D ones are described (`rcl_interfaces/msg/Log`, CDR).
pub fn log_channel() -> hexapod_foxglove::view3d::Channel3d {
    use hexapod_foxglove::ros_std;
    hexapod_foxglove::view3d::ros2(LOG_TOPIC, ros_std::LOG, &ros_std::log_schema())
}

impl LogLine {
    /// A launcher Event as a log line of `hexapod` (exits, restarts and lateness are warnings).
    pub fn of_event(e: &hexapod_ipc_types::Event) -> LogLine {
        use hexapod_ipc_types::EventKind as K;
        let warning = [
            K::ServiceExited,
            K::ServiceRestarted,
            K::ServiceLate,
            K::RecordingFailed,
            K::RecordingGap,
            K::FeedbackStale,
        ]
        .iter()
        .any(|k| *k as u32 == e.kind);
        LogLine {
            service: "hexapod",
            level: if e.kind == K::RunFailed as u32 {
                Level::Error
            } else if warning {
                Level::Warning
            } else {
                Level::Info
            },
            message: e.text(),
            file: String::new(),
            line: 0,
            evented: false,
        }
    }

    /// As `rcl_interfaces/msg/Log` at `tick`, stamped `time_ns`: the service as its name, the
    /// tick at the end of the message (`... tick=N`).
    pub fn encoded(&self, tick: u64, time_ns: u64) -> Vec<u8> {
        hexapod_foxglove::ros_std::log(
            time_ns,
            self.level.ros2(),
            self.service,
            &format!("{} tick={tick}", self.message),
            &self.file,
            self.line,
        )
    }
}

/// Where readable lines are shown.
type Echo = Arc<Mutex<Box<dyn std::io::Write + Send>>>;

/// The collector: every service's lines, in the order they came.
pub struct Collector {
    tx: Sender<LogLine>,
    rx: Receiver<LogLine>,
    echo: Echo,
    /// Each service's last error line: the cause a fault names when it exits.
    last_errors: Arc<Mutex<std::collections::BTreeMap<&'static str, String>>>,
}

impl Collector {
    /// A collector showing lines on `echo`.
    pub fn new(echo: Box<dyn std::io::Write + Send>) -> Collector {
        let (tx, rx) = channel();
        Collector {
            tx,
            rx,
            echo: Arc::new(Mutex::new(echo)),
            last_errors: Arc::default(),
        }
    }

    /// Reads a service's stderr until it closes (the service ended).
    pub fn attach(&self, service: &'static str, stderr: std::process::ChildStderr) {
        let (tx, echo, errors) = (self.tx.clone(), self.echo.clone(), self.last_errors.clone());
        let _ = std::thread::Builder::new()
            .name(format!("log-{service}"))
            .spawn(move || {
                for text in BufReader::new(stderr).lines().map_while(Result::ok) {
                    let line = parse(service, &text);
                    if line.level >= Level::Error
                        && let Ok(mut errors) = errors.lock()
                    {
                        errors.insert(service, line.message.clone());
                    }
                    if let Ok(mut e) = echo.lock() {
                        let _ = writeln!(e, "{}", line.human());
                    }
                    if tx.send(line).is_err() {
                        break;
                    }
                }
            });
    }

    /// The last error `service` logged, waiting up to `wait` for it (a service that has just
    /// exited may still be in its reader's pipe).
    pub fn last_error(&self, service: &str, wait: std::time::Duration) -> Option<String> {
        let until = std::time::Instant::now() + wait;
        loop {
            let found = self
                .last_errors
                .lock()
                .ok()
                .and_then(|e| e.get(service).cloned());
            if found.is_some() || std::time::Instant::now() >= until {
                return found;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
    }

    /// The lines that came since the last call.
    pub fn drain(&self) -> Vec<LogLine> {
        self.rx.try_iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_json_line_becomes_a_log_line_with_its_fields_and_other_text_a_warning() {
        let l = parse(
            "hexapod-link",
            r#"{"timestamp":"2026-12-15T16:00:00Z","level":"WARN","message":"frame dropped","crc":"0x1234","tick":77,"target":"x","filename":"nodes/src/bin/hexapod-link.rs","line_number":42}"#,
        );
        assert_eq!(l.level, Level::Warning);
        assert_eq!(l.message, "frame dropped crc=0x1234 tick=77");
        assert_eq!(
            (l.file.as_str(), l.line),
            ("nodes/src/bin/hexapod-link.rs", 42)
        );
        assert_eq!(
            l.human(),
            "WARN hexapod-link: frame dropped crc=0x1234 tick=77"
        );
        let p = parse("hexapod-planner", "thread 'main' panicked at src/x.rs:1:1:");
        assert_eq!(
            (p.level, p.message.as_str()),
            (Level::Warning, "thread 'main' panicked at src/x.rs:1:1:")
        );
        assert_eq!(
            parse("x", r#"{"level":"ERROR","message":"m"}"#).level,
            Level::Error
        );
        assert_eq!(
            parse("x", "{}").level,
            Level::Warning,
            "no level: kept as text"
        );
        assert!(!l.evented);
        // A service's last word names it: shown once under its name, not twice.
        let e = parse(
            "hexapod-foxglove",
            r#"{"level":"ERROR","message":"hexapod-foxglove: cannot serve Foxglove"}"#,
        );
        assert_eq!(e.human(), "ERROR hexapod-foxglove: cannot serve Foxglove");
    }

    #[test]
    fn a_line_the_service_sent_as_an_event_says_so_and_keeps_its_message() {
        let l = parse(
            "hexapod-link",
            r#"{"level":"WARN","message":"servo 7 (leg 3 hip yaw): no answer","evented":true,"servo":7}"#,
        );
        assert!(l.evented);
        assert_eq!(l.message, "servo 7 (leg 3 hip yaw): no answer servo=7");
    }
}
