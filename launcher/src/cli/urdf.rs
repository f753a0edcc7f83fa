//! `hexapod urdf VEHICLE.toml`: the vehicle's URDF robot description on stdout (for Foxglove's
//! URDF layer, RViz, or any URDF library).

use std::path::PathBuf;

use clap::Args;
use hexapod_vehicle::Vehicle;

#[derive(Args)]
pub struct UrdfArgs {
    /// The vehicle file.
    vehicle: PathBuf,
}

pub fn execute(a: UrdfArgs) -> anyhow::Result<()> {
    let vehicle = Vehicle::load(&a.vehicle)?;
    print!("{}", hexapod_vehicle::urdf::urdf(&vehicle));
    Ok(())
}
