//! The run's clock on a service's command line: the period and the pace the launcher chose,
//! read once into a [`Clock`] that the service's library asks from then on.

use hexapod_clock::{Clock, Pace};

/// `--dt` and `--lockstep`, flattened into a service's flags.
#[derive(Clone, Copy, Debug, clap::Args)]
pub struct ClockArgs {
    /// Tick period, s.
    #[arg(long, default_value_t = hexapod_clock::DEFAULT_PERIOD_S)]
    pub dt: f64,
    /// Lockstep: every tick waits for its inputs, nothing falls back on time (reproducible).
    #[arg(long)]
    pub lockstep: bool,
}

impl ClockArgs {
    /// The run's clock.
    pub fn clock(&self) -> Clock {
        let pace = if self.lockstep {
            Pace::Lockstep
        } else {
            Pace::RealTime
        };
        Clock::new(self.dt, pace)
    }
}
