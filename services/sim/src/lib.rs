//! The simulated vehicle at the far end of the serial link: quasi-static six-leg physics on a
//! terrain, 8-bit drives into lagging, rate-limited joints with hard stops, compliant no-slip
//! foot contacts, a body pose solved from force and moment balance, tip-over detection, and the
//! OSU data-link sensors (seed L476-483), all as one pure, deterministic step function.
//!
//! * [`terrain`]: flat or inclined ground with platforms, ditches, rocks, boxes and cylinders.
//! * [`collision`]: the body and the leg links as capsules against the obstacles.
//! * [`actuator`]: drive code to joint motion.
//! * [`body_pose`]: the quasi-static stance solve.
//! * [`sim`]: the state, the step, the feedback words and the ground truth.
//! * [`scenario`]: the scenario file's vehicle, terrain, initial pose and parameters.
//! * [`serial_vehicle`]: the vehicle's end of the data link (frames in, frames out).
//! * [`bus_vehicle`]: the vehicle behind a virtual Dynamixel servo bus instead.
//! * [`far_end`]: either, as the `hexapod-sim` shell drives it.
//!
//! Nothing in the control path may depend on this crate: it is the vehicle's truth.

pub mod actuator;
pub mod body_pose;
pub mod bus_vehicle;
pub mod collision;
pub mod config;
pub mod far_end;
pub mod line;
pub mod scenario;
pub mod serial_vehicle;
pub mod sim;
pub mod task;
pub mod terrain;

pub use body_pose::{BodyPose, Tipping};
pub use bus_vehicle::{BusVehicle, BusVehicleConfig, BusVehicleError};
pub use far_end::FarEnd;
pub use scenario::{Scenario, ScenarioError};
pub use serial_vehicle::{SerialVehicle, SerialVehicleConfig};
pub use sim::{SimError, SimParams, SimState, Simulator, Truth};
pub use terrain::Terrain;
