//! The 3D channels of a run, encoded once for both their readers: the live server
//! ([`crate::Bridge`]) and the recording (`hexapod run` writes them beside the raw topics,
//! `hexapod export` adds them to an older file), so that a recording dropped into Foxglove shows
//! the vehicle walking in 3D.
//!
//! Every channel is a ROS 2 type in ros2msg and CDR, so that one layout serves a live run and a
//! recording, and a recording of profile `ros2` holds nothing else: `/scene` and `/terrain`
//! (`visualization_msgs/msg/MarkerArray`, [`crate::markers`]), `/tf` (`tf2_msgs/msg/TFMessage`),
//! `/joint_states` (`sensor_msgs/msg/JointState`) and `/robot_description` (`std_msgs/msg/String`,
//! the generated URDF).

use foxglove::messages::Timestamp;
use hexapod_ipc_types::{Feedback, Plan, Truth};
use hexapod_vehicle::kinematics::JointPositions;
use hexapod_vehicle::urdf::{all_joint_names, joint_values, urdf};
use hexapod_vehicle::{LegId, Vehicle};

use crate::latest::Latest;
use crate::markers::{Replace, marker_array};
use crate::ros_std;

/// The 3D scene.
pub const SCENE: &str = "/scene";
/// The simulator's terrain (sent once, and again now and then to a live viewer).
pub const TERRAIN: &str = "/terrain";
/// The frames.
pub const TF: &str = "/tf";
/// The joints, for a URDF viewer.
pub const JOINT_STATES: &str = "/joint_states";
/// The URDF.
pub const ROBOT_DESCRIPTION: &str = "/robot_description";

/// A channel's topic, schema and message encoding.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Channel3d {
    /// The topic.
    pub topic: &'static str,
    /// Schema name.
    pub schema_name: String,
    /// Schema encoding (`protobuf`, `ros2msg`).
    pub schema_encoding: String,
    /// Schema data.
    pub schema: Vec<u8>,
    /// Message encoding (`protobuf`, `cdr`).
    pub message_encoding: String,
}

/// A ROS 2 channel (ros2msg, cdr).
pub fn ros2(topic: &'static str, name: &str, schema: &str) -> Channel3d {
    Channel3d {
        topic,
        schema_name: name.to_owned(),
        schema_encoding: "ros2msg".to_owned(),
        schema: schema.as_bytes().to_vec(),
        message_encoding: "cdr".to_owned(),
    }
}

/// The five 3D channels.
pub fn channels() -> Vec<Channel3d> {
    let markers = ros_std::marker_array_schema();
    vec![
        ros2(SCENE, ros_std::MARKER_ARRAY, &markers),
        ros2(TERRAIN, ros_std::MARKER_ARRAY, &markers),
        ros2(TF, ros_std::TF_MESSAGE, &ros_std::tf_message_schema()),
        ros2(
            JOINT_STATES,
            ros_std::JOINT_STATE,
            &ros_std::joint_state_schema(),
        ),
        ros2(ROBOT_DESCRIPTION, ros_std::STRING, ros_std::STRING_SCHEMA),
    ]
}

/// A time in ns since the epoch (or the recording's clock) as a Foxglove timestamp.
pub fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// One tick's 3D messages, each with its topic.
pub type Tick3d = [(&'static str, Vec<u8>); 3];

/// The 3D view of a run: fed the plans, feedback and truth as they come, it draws each plan
/// once its partners are in.
pub struct View3d {
    vehicle: Vehicle,
    terrain: Option<hexapod_sim::Terrain>,
    urdf: String,
    joint_names: Vec<String>,
    latest: Latest,
    simulated: bool,
}

impl View3d {
    /// The view of a vehicle; `simulated`: truth comes too (the body's pose is taken from it).
    pub fn new(vehicle: Vehicle, simulated: bool) -> View3d {
        View3d {
            terrain: None,
            urdf: urdf(&vehicle),
            joint_names: all_joint_names(&vehicle),
            vehicle,
            latest: Latest::default(),
            simulated,
        }
    }

    /// As [`View3d::new`], for a recorder: it may drain `backlog` ticks of every topic at
    /// once (a lockstep graph runs ahead of it by up to `RECORDER_LAG_TICKS`, a real-time one
    /// by up to a subscriber's buffer), and draws each of them.
    pub fn for_recording(vehicle: Vehicle, simulated: bool, backlog: usize) -> View3d {
        View3d {
            latest: Latest::with_history(backlog),
            ..View3d::new(vehicle, simulated)
        }
    }

    /// A plan came.
    pub fn plan(&mut self, p: Plan) {
        self.latest.plan(p);
    }

    /// A feedback came.
    pub fn feedback(&mut self, f: Feedback) {
        self.latest.feedback(f);
    }

    /// A truth came.
    pub fn truth(&mut self, t: Truth) {
        self.latest.truth(t);
    }

    /// The view draws the simulator's terrain too.
    pub fn with_terrain(mut self, terrain: hexapod_sim::Terrain) -> View3d {
        self.terrain = Some(terrain);
        self
    }

    /// The terrain as a `/terrain` message stamped `stamp_ns` (none without a simulator): sent
    /// once at the start, and again now and then to a live viewer.
    pub fn terrain(&self, stamp_ns: u64) -> Option<Vec<u8>> {
        let stamp = timestamp(stamp_ns);
        self.terrain
            .as_ref()
            .map(|t| marker_array(&crate::terrain::terrain(t, stamp), Replace::Same, None))
    }

    /// The robot description message.
    pub fn robot_description(&self) -> Vec<u8> {
        ros_std::string(&self.urdf)
    }

    /// The newest plan not drawn yet, drawn at `stamp_ns` (ns since the epoch): scene,
    /// transforms and joint states, with the plan's tick (the live view).
    pub fn take(&mut self, stamp_ns: u64) -> Option<(u64, Tick3d)> {
        let (plan, feedback, truth) = self.latest.take(self.simulated)?;
        Some((
            plan.stamp.tick,
            self.draw(&plan, &feedback, truth.as_ref(), stamp_ns),
        ))
    }

    /// Every plan whose partners are in, oldest first, drawn at `stamp_ns` if `wanted(tick)`
    /// (the recording, which may keep fewer 3D frames than ticks).
    pub fn take_all(&mut self, stamp_ns: u64, wanted: impl Fn(u64) -> bool) -> Vec<(u64, Tick3d)> {
        let mut out = Vec::new();
        self.draw_ready(stamp_ns, wanted, |tick, frame| {
            out.push((tick, frame));
            Ok::<(), std::convert::Infallible>(())
        })
        .unwrap_or_else(|e| match e {});
        out
    }

    /// As [`View3d::take_all`], each frame handed to `each` as soon as it is drawn: a recorder
    /// that catches up on a backlog holds one frame's bytes at a time, not the backlog's. The
    /// first error stops it (the frames not drawn yet are dropped, as the recorder stops).
    pub fn draw_ready<E>(
        &mut self,
        stamp_ns: u64,
        wanted: impl Fn(u64) -> bool,
        mut each: impl FnMut(u64, Tick3d) -> Result<(), E>,
    ) -> Result<(), E> {
        for (p, f, t) in self.latest.ready(self.simulated) {
            if wanted(p.stamp.tick) {
                each(p.stamp.tick, self.draw(&p, &f, t.as_ref(), stamp_ns))?;
            }
        }
        Ok(())
    }

    /// The 3D messages of a plan with its feedback and truth.
    pub fn draw(
        &self,
        plan: &Plan,
        feedback: &Feedback,
        truth: Option<&Truth>,
        stamp_ns: u64,
    ) -> Tick3d {
        let stamp = timestamp(stamp_ns);
        let height = self.vehicle.config().geometry.normalized_body_height_m;
        let mut position = Vec::with_capacity(self.joint_names.len());
        let mut velocity = Vec::with_capacity(self.joint_names.len());
        for leg in LegId::ALL {
            let q = JointPositions(feedback.joint_position[leg.index()].into());
            let qd = JointPositions(feedback.joint_rate[leg.index()].into());
            position.extend(joint_values(&self.vehicle, &q));
            velocity.extend(joint_values(&self.vehicle, &qd));
        }
        [
            (
                SCENE,
                marker_array(
                    &crate::scene::scene(&self.vehicle, plan, feedback, stamp),
                    Replace::All,
                    Some((plan.stamp.tick, "body")),
                ),
            ),
            (
                TF,
                ros_std::tf_message(&crate::transforms::transforms(plan, truth, height, stamp)),
            ),
            (
                JOINT_STATES,
                ros_std::joint_state(stamp_ns, &self.joint_names, &position, &velocity),
            ),
        ]
    }
}
