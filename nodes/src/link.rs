//! The link process: on the OSU data link, two tasks over one serial line (the feedback side on
//! a thread of its own, since it blocks on the line; the drive side on the process's); on a
//! servo bus, the bus link ([`crate::bus_link`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::time::Duration;

use anyhow::Context as _;
use hexapod_link::config::LinkConfig;
use hexapod_link::task::{DriveTask, FeedbackTask, RX_WIRING, WIRING as DRIVE_WIRING};
use hexapod_link::{DriveLine, FeedbackLine};
use hexapod_vehicle::data_link::FeedbackScales;

use crate::serial::{PortIn, PortOut};
use hexapod_runtime::service_file::Service;

/// How long a read of the line waits before the feedback side looks whether it is to stop.
const READ_TIMEOUT: Duration = Duration::from_millis(20);

/// Runs the link of `service` until the graph stops or the line fails.
pub fn run(service: &Service<LinkConfig>) -> anyhow::Result<()> {
    let (config, clock) = (&service.config, service.clock);
    config.check(&clock)?;
    if let Some(robot) = &config.line.robot
        && config.line.protocol.bus().is_some()
    {
        return crate::bus_link::run(service, robot);
    }
    if let Some(declared) = &service.ports {
        hexapod_task::conforms(&[RX_WIRING, DRIVE_WIRING], declared)?;
    }
    let scales = FeedbackScales::for_vehicle(&hexapod_vehicle::Vehicle::load(&config.vehicle)?);
    let port = serialport::new(&config.line.device, config.line.baud)
        .timeout(READ_TIMEOUT)
        .open_native()
        .with_context(|| format!("serial device {}", config.line.device))?;
    let writer = port.try_clone_native()?;
    // A termination request reaches one node of the process: the reader is told explicitly,
    // and tells the drive side when its line fails.
    let (stop, dropped, rx_done) = (
        Arc::new(AtomicBool::new(false)),
        Arc::new(AtomicU64::new(0)),
        Arc::new(AtomicBool::new(false)),
    );
    let reader = std::thread::spawn({
        let (stop, dropped, rx_done) = (stop.clone(), dropped.clone(), rx_done.clone());
        move || {
            let line = FeedbackLine::new(scales);
            let mut task = FeedbackTask::new(PortIn(port), line, stop, dropped);
            let result = hexapod_runtime::executor::run(&mut task, clock);
            rx_done.store(true, Relaxed);
            result
        }
    });
    let mut task = DriveTask::new(
        DriveLine::new(clock),
        PortOut(writer),
        config.paced_by_launcher,
        Duration::from_secs_f64(config.watchdog_s),
        dropped,
        rx_done,
    );
    let result = hexapod_runtime::executor::run(&mut task, clock);
    stop.store(true, Relaxed);
    drop(task);
    let received = reader
        .join()
        .map_err(|_| anyhow::anyhow!("link reader panicked"))?;
    // The line's own failure first: it is why the drive side stopped.
    received?;
    Ok(result?)
}
