//! The vehicle's end of the line, whichever protocol it speaks: the `hexapod-sim` shell moves
//! bytes and the clock, and this is what it moves them to.

use std::time::Duration;

use hexapod_clock::Clock;
use hexapod_ipc_types as msg;

use crate::{BusVehicle, SerialVehicle};

/// A simulated vehicle at the far end of a serial line.
pub trait FarEnd {
    /// Starts the clock at `now_ns`; what the vehicle says first goes to `wire`.
    fn start(&mut self, now_ns: u64, wire: &mut Vec<u8>);
    /// How long the next read of the line may wait at `now_ns`.
    fn read_timeout(&self, now_ns: u64) -> Duration;
    /// One pass with the bytes read (maybe none): answers to `wire`, a truth per tick stepped.
    fn poll(&mut self, bytes: &[u8], now_ns: u64, wire: &mut Vec<u8>, truths: &mut Vec<msg::Truth>);
    /// The line could not take what this pass wrote.
    fn frame_dropped(&mut self);
    /// The ground truth now.
    fn truth(&self) -> msg::Truth;
}

impl FarEnd for SerialVehicle {
    fn start(&mut self, now_ns: u64, wire: &mut Vec<u8>) {
        SerialVehicle::start(self, now_ns, wire);
    }
    fn read_timeout(&self, now_ns: u64) -> Duration {
        SerialVehicle::read_timeout(self, now_ns)
    }
    fn poll(
        &mut self,
        bytes: &[u8],
        now_ns: u64,
        wire: &mut Vec<u8>,
        truths: &mut Vec<msg::Truth>,
    ) {
        SerialVehicle::poll(self, bytes, now_ns, wire, truths);
    }
    fn frame_dropped(&mut self) {
        SerialVehicle::frame_dropped(self);
    }
    fn truth(&self) -> msg::Truth {
        SerialVehicle::truth(self)
    }
}

impl FarEnd for BusVehicle {
    /// A bus says nothing unasked.
    fn start(&mut self, now_ns: u64, _wire: &mut Vec<u8>) {
        BusVehicle::start(self, now_ns);
    }
    fn read_timeout(&self, now_ns: u64) -> Duration {
        BusVehicle::read_timeout(self, now_ns)
    }
    fn poll(
        &mut self,
        bytes: &[u8],
        now_ns: u64,
        wire: &mut Vec<u8>,
        truths: &mut Vec<msg::Truth>,
    ) {
        BusVehicle::poll(self, bytes, now_ns, wire, truths);
    }
    /// A status packet lost on a full line is the controller's timeout.
    fn frame_dropped(&mut self) {}
    fn truth(&self) -> msg::Truth {
        BusVehicle::truth(self)
    }
}

/// How late a late answer of the virtual bus is (fault injection): past the link's 20 ms.
pub const LATE_NS: u64 = 30_000_000;

/// Which line the vehicle speaks.
#[derive(Clone, Debug, PartialEq)]
pub enum LineKind {
    /// The OSU data link; test aid: line noise before every Nth feedback frame.
    Osu {
        /// Line noise every Nth frame.
        line_noise_every: Option<u64>,
    },
    /// A Dynamixel bus of the servos of the map at `robot`.
    Dynamixel {
        /// The bus protocol.
        protocol: hexapod_dynamixel::Protocol,
        /// The servo map.
        robot: std::path::PathBuf,
        /// Faults to inject.
        faults: hexapod_dynamixel::BusFaults,
    },
}

/// The vehicle of `scenario` on `line`, on the run's `clock`, the run ending at `end_tick`.
pub fn open(
    scenario: crate::Scenario,
    line: LineKind,
    clock: Clock,
    end_tick: Option<u64>,
) -> Result<Box<dyn FarEnd>, crate::BusVehicleError> {
    Ok(match line {
        LineKind::Osu { line_noise_every } => Box::new(SerialVehicle::new(
            scenario,
            crate::SerialVehicleConfig {
                clock,
                end_tick,
                line_noise_every,
            },
        )),
        LineKind::Dynamixel {
            protocol,
            robot,
            faults,
        } => {
            let config = crate::BusVehicleConfig {
                clock,
                end_tick,
                faults,
                position_gain_per_s: crate::bus_vehicle::POSITION_GAIN_PER_S,
                late_ns: LATE_NS,
            };
            Box::new(BusVehicle::from_robot(scenario, &robot, protocol, config)?)
        }
    })
}
