//! Every channel of the live view on one foxglove context: the graph's topics as they are
//! recorded (the same names, `ros2msg` schemas and `cdr` bytes, so one layout serves a live run
//! and a recording), and the 3D channels of [`crate::view3d`].

use std::sync::Arc;

use foxglove::{ChannelBuilder, Context, FoxgloveError, RawChannel, Schema};
use hexapod_ipc_types::topics::AnyTopic;

use crate::view3d::{Channel3d, ROBOT_DESCRIPTION, Tick3d, channels};

/// The channels of the live view.
pub struct Bridge {
    raw: Vec<(AnyTopic, Arc<RawChannel>)>,
    view: Vec<(&'static str, Arc<RawChannel>)>,
}

fn channel(
    ctx: &Arc<Context>,
    topic: &str,
    schema: Schema,
    message_encoding: &str,
) -> Result<Arc<RawChannel>, FoxgloveError> {
    ChannelBuilder::new(topic)
        .context(ctx)
        .schema(schema)
        .message_encoding(message_encoding)
        .build_raw()
}

impl Bridge {
    /// The channels of `topics` (by their channel names, as the recording has them: `/plan`)
    /// and the 3D ones.
    pub fn new(ctx: &Arc<Context>, topics: &[AnyTopic]) -> Result<Bridge, FoxgloveError> {
        let raw = topics
            .iter()
            .map(|t| {
                let schema = Schema::new(
                    hexapod_ipc_types::ros::ros2_type_name(t.schema_name),
                    "ros2msg",
                    (t.schema)().into_bytes(),
                );
                Ok((*t, channel(ctx, t.channel, schema, "cdr")?))
            })
            .collect::<Result<Vec<_>, FoxgloveError>>()?;
        let view = channels()
            .into_iter()
            .map(|c: Channel3d| {
                let schema = Schema::new(c.schema_name, c.schema_encoding, c.schema);
                Ok((c.topic, channel(ctx, c.topic, schema, &c.message_encoding)?))
            })
            .collect::<Result<Vec<_>, FoxgloveError>>()?;
        Ok(Bridge { raw, view })
    }

    /// A sample of a graph topic, as its CDR bytes.
    pub fn raw(&self, topic: AnyTopic, cdr: &[u8]) {
        if let Some((_, c)) = self.raw.iter().find(|(t, _)| *t == topic) {
            c.log(cdr);
        }
    }

    fn view(&self, topic: &str, data: &[u8]) {
        if let Some((_, c)) = self.view.iter().find(|(t, _)| *t == topic) {
            c.log(data);
        }
    }

    /// The robot description (sent again now and then, for viewers that join late).
    pub fn robot_description(&self, data: &[u8]) {
        self.view(ROBOT_DESCRIPTION, data);
    }

    /// The terrain (`/terrain`).
    pub fn terrain(&self, data: &[u8]) {
        self.view(crate::view3d::TERRAIN, data);
    }

    /// Whether a viewer subscribes to any of the 3D channels (if none does, the tick need not
    /// be drawn).
    pub fn watched(&self) -> bool {
        self.view.iter().any(|(_, c)| c.has_sinks())
    }

    /// One tick's 3D messages.
    pub fn tick(&self, messages: &Tick3d) {
        for (topic, data) in messages {
            self.view(topic, data);
        }
    }
}
