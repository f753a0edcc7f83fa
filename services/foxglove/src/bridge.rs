//! Every channel of the live view on one foxglove context: the graph's topics as they are
//! recorded (`ros2msg` schemas, `cdr` bytes), and the 3D channels built from them: `/scene`,
//! `/tf`, `/joint_states` and `/robot_description`.

use std::sync::Arc;

use foxglove::messages::{FrameTransforms, SceneUpdate, Timestamp};
use foxglove::{Channel, ChannelBuilder, Context, FoxgloveError, RawChannel, Schema};
use hexapod_ipc_types::topics::AnyTopic;
use hexapod_ipc_types::{Feedback, Plan, Truth};
use hexapod_vehicle::urdf::{all_joint_names, joint_values, urdf};
use hexapod_vehicle::{LegId, Vehicle};

use crate::ros_std;

/// The channels, and the vehicle the 3D ones are drawn for.
pub struct Bridge {
    vehicle: Vehicle,
    raw: Vec<(AnyTopic, Arc<RawChannel>)>,
    scene: Channel<SceneUpdate>,
    tf: Channel<FrameTransforms>,
    joint_states: Arc<RawChannel>,
    robot_description: Arc<RawChannel>,
    urdf: String,
    joint_names: Vec<String>,
}

/// A raw channel with a ros2msg schema and cdr messages.
fn ros_channel(
    ctx: &Arc<Context>,
    topic: &str,
    schema_name: &str,
    schema: &str,
) -> Result<Arc<RawChannel>, FoxgloveError> {
    ChannelBuilder::new(topic)
        .context(ctx)
        .schema(Schema::new(
            schema_name,
            "ros2msg",
            schema.as_bytes().to_vec(),
        ))
        .message_encoding("cdr")
        .build_raw()
}

impl Bridge {
    /// The channels of `topics` (by their graph names, `/plan` for `plan`) and the 3D ones.
    pub fn new(
        ctx: &Arc<Context>,
        vehicle: Vehicle,
        topics: &[AnyTopic],
    ) -> Result<Bridge, FoxgloveError> {
        let raw = topics
            .iter()
            .map(|t| {
                Ok((
                    *t,
                    ros_channel(ctx, &format!("/{}", t.name), t.schema_name, &(t.schema)())?,
                ))
            })
            .collect::<Result<Vec<_>, FoxgloveError>>()?;
        Ok(Bridge {
            raw,
            scene: ctx.channel_builder("/scene").build(),
            tf: ctx.channel_builder("/tf").build(),
            joint_states: ros_channel(
                ctx,
                "/joint_states",
                ros_std::JOINT_STATE,
                ros_std::JOINT_STATE_SCHEMA,
            )?,
            robot_description: ros_channel(
                ctx,
                "/robot_description",
                ros_std::STRING,
                ros_std::STRING_SCHEMA,
            )?,
            urdf: urdf(&vehicle),
            joint_names: all_joint_names(&vehicle),
            vehicle,
        })
    }

    /// A sample of a graph topic, as its CDR bytes.
    pub fn raw(&self, topic: AnyTopic, cdr: &[u8]) {
        if let Some((_, c)) = self.raw.iter().find(|(t, _)| *t == topic) {
            c.log(cdr);
        }
    }

    /// The robot description (sent again now and then, for viewers that join late).
    pub fn robot_description(&self) {
        self.robot_description.log(&ros_std::string(&self.urdf));
    }

    /// The 3D channels of one tick: its plan, the feedback it used, and the simulator's truth
    /// of the tick when there is one; `stamp_ns` the time they are shown at (ns since the
    /// epoch).
    pub fn tick(&self, plan: &Plan, feedback: &Feedback, truth: Option<&Truth>, stamp_ns: u64) {
        let stamp = Timestamp::new(
            (stamp_ns / 1_000_000_000) as u32,
            (stamp_ns % 1_000_000_000) as u32,
        );
        if self.scene.has_sinks() {
            self.scene
                .log(&crate::scene::scene(&self.vehicle, plan, feedback, stamp));
        }
        let height = self.vehicle.config().geometry.normalized_body_height_m;
        self.tf
            .log(&crate::transforms::transforms(plan, truth, height, stamp));
        let mut position = Vec::with_capacity(self.joint_names.len());
        let mut velocity = Vec::with_capacity(self.joint_names.len());
        for leg in LegId::ALL {
            let q = feedback.joint_position[leg.index()];
            let qd = feedback.joint_rate[leg.index()];
            position.extend(joint_values(
                &self.vehicle,
                &hexapod_vehicle::kinematics::JointPositions(q.into()),
            ));
            velocity.extend(joint_values(
                &self.vehicle,
                &hexapod_vehicle::kinematics::JointPositions(qd.into()),
            ));
        }
        self.joint_states.log(&ros_std::joint_state(
            stamp_ns,
            &self.joint_names,
            &position,
            &velocity,
        ));
    }
}
