//! The graph seen in Foxglove (docs/architecture.md, "Foxglove"): a reader of the graph's
//! topics, like the console, that never holds up the control path.
//!
//! * [`scene`]: the 3D scene of one tick from the display's model and the measured joints, in
//!   Foxglove's primitives.
//! * [`terrain`]: the scenario's terrain (base plane, platforms, ditches, rocks) in `world`.
//! * [`transforms`]: world to body and body to each foot.
//! * [`markers`]: a scene as ROS 2 markers (`/scene`, `/terrain`).
//! * [`ros_std`]: the ROS standard messages of the view and the log (JointState, String,
//!   TFMessage, MarkerArray, Log) in ros2msg and CDR.
//! * [`view3d`]: the 3D channels of a tick, encoded once for the live view and the recording.
//! * [`teleop`]: a Foxglove Teleop panel's Twist on `/cmd_vel`, as a Teleop sample.
//! * [`bridge`]: every channel of the live server on one foxglove context.
//! * [`latest`]: the newest plan with the feedback and truth it belongs with.

pub mod bridge;
pub mod config;
pub mod latest;
pub mod markers;
pub mod ros_std;
pub mod scene;
pub mod task;
pub mod teleop;
pub mod terrain;
pub mod transforms;
pub mod view3d;

pub use bridge::Bridge;
pub use view3d::View3d;
