//! How a process of the graph (a service, or the launcher) reports the error it ends with: the
//! error and its causes on one line, each once, and exit status 1, or [`FATAL_EXIT`] for a
//! [`Fatal`] error: a fault that starting the service again cannot mend (a servo missing, a
//! silent bus with its drives off), which the launcher never restarts.

/// The exit status of a service that ended on a [`Fatal`] error.
pub const FATAL_EXIT: u8 = 3;

pub use hexapod_task::Fatal;

/// The text of an error and its causes, each cause once: a cause whose text the message already
/// holds (a `source` shown in its parent's message) is not repeated.
pub fn error_text(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    text
}

/// A service's `main`: installs its log ([`crate::log`]), runs it, and on an error logs it once
/// (`name: the error`, level error) and exits 1.
pub fn main_of(name: &str, run: impl FnOnce() -> anyhow::Result<()>) -> std::process::ExitCode {
    crate::log::init();
    match crate::realtime::enter_from_env() {
        Ok(Some(priority)) => {
            tracing::info!(
                service = name,
                priority,
                "real-time mode: SCHED_FIFO {priority}, memory locked"
            )
        }
        Ok(None) => {}
        Err(e) => {
            tracing::error!(service = name, error = %e, "{name}: {e}");
            return std::process::ExitCode::FAILURE;
        }
    }
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // The message alone: the service's name is the line's, and the error is in it.
            tracing::error!("{name}: {}", error_text(&e));
            if e.chain().any(|c| c.is::<Fatal>()) {
                std::process::ExitCode::from(FATAL_EXIT)
            } else {
                std::process::ExitCode::FAILURE
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_already_in_the_message_is_not_repeated() {
        let io = std::io::Error::other("No such file or directory");
        let e = anyhow::Error::new(io).context("reading x.toml: No such file or directory");
        assert_eq!(error_text(&e), "reading x.toml: No such file or directory");
        let e = anyhow::anyhow!("the line hung up").context("hexapod-link");
        assert_eq!(error_text(&e), "hexapod-link: the line hung up");
    }
}
