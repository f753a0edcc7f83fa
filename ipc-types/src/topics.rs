//! The graph's topics, typed: a [`Topic<T>`] names one topic and the message type it carries,
//! so a port of the wrong type cannot be opened and no topic name is written as a string
//! anywhere else. Each topic is an iceoryx2 publish-subscribe service `hexapod/<name>` (and an
//! event service of the same name for wake-ups) and an MCAP channel `/<name>` of ROS 2 type
//! `hexapod_msgs/msg/<Type>` (a recording made before the ROS 2 names has the channel `<name>`:
//! [`graph_name`] reads both).

use core::marker::PhantomData;

use crate::ros::RosMessage;
use crate::{Command, Event, Feedback, Joints, Key, Link, Plan, Remote, Status, Teleop, Truth};

/// A topic carrying messages of type `T`.
pub struct Topic<T> {
    name: &'static str,
    channel: &'static str,
    _message: PhantomData<fn() -> T>,
}

impl<T> Clone for Topic<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Topic<T> {}

impl<T> core::fmt::Debug for Topic<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "Topic({})", self.name)
    }
}

impl<T> Topic<T> {
    const fn new(name: &'static str, channel: &'static str) -> Topic<T> {
        Topic {
            name,
            channel,
            _message: PhantomData,
        }
    }

    /// The topic's name in the graph (`plan`).
    pub const fn name(self) -> &'static str {
        self.name
    }

    /// Its channel in a recording and the live view, a ROS 2 topic name (`/plan`).
    pub const fn channel(self) -> &'static str {
        self.channel
    }

    /// The topic's iceoryx2 service name.
    pub fn service_name(self) -> String {
        service_name(self.name)
    }
}

impl<T: RosMessage> Topic<T> {
    /// Its message type's schema name.
    pub const fn schema(self) -> &'static str {
        T::NAME
    }
}

/// The operator's Command of each tick (input -> planner).
pub const COMMAND: Topic<Command> = Topic::new("command", "/command");
/// The vehicle's Feedback of each tick (link -> planner, servo, input).
pub const FEEDBACK: Topic<Feedback> = Topic::new("feedback", "/feedback");
/// The planner's Plan of each tick (planner -> servo).
pub const PLAN: Topic<Plan> = Topic::new("plan", "/plan");
/// The servo's Joints of each tick (servo -> link).
pub const JOINTS: Topic<Joints> = Topic::new("joints", "/joints");
/// The console's keys (display -> input).
pub const KEY: Topic<Key> = Topic::new("key", "/key");
/// Launcher and fault events.
pub const EVENT: Topic<Event> = Topic::new("event", "/event");
/// Service health (the link's per-tick Status closes the control path).
pub const STATUS: Topic<Status> = Topic::new("status", "/status");
/// The simulator's ground truth (recorded; never read by the control path).
pub const TRUTH: Topic<Truth> = Topic::new("truth", "/truth");
/// A Foxglove Teleop panel's velocity (foxglove -> input).
pub const TELEOP: Topic<Teleop> = Topic::new("teleop", "/teleop");
/// The remote operator's input as it arrived from the station (bridge -> input).
pub const REMOTE: Topic<Remote> = Topic::new("remote", "/remote");
/// The link to the other computer, as this side's bridge sees it.
pub const LINK: Topic<Link> = Topic::new("link", "/link");

/// Lockstep's pace-maker: the launcher's progress, a Status whose tick is the newest tick whose
/// Joints it has drained (and recorded). In lockstep the link holds a tick's drives while the
/// launcher is [`RECORDER_LAG_TICKS`] behind, so the recorder never loses a sample to a full
/// buffer however fast the graph runs. Not recorded (it is not in [`ALL`]).
pub const RECORDED: Topic<Status> = Topic::new("recorded", "/recorded");

/// How many ticks the launcher may lag behind the link in lockstep (well within a subscriber's
/// buffer of samples).
pub const RECORDER_LAG_TICKS: u64 = 256;

/// A topic with its message type erased: what a table of topics (the graph spec, the
/// recorder's channel list) holds.
#[derive(Clone, Copy, Debug)]
pub struct AnyTopic {
    /// The topic's name.
    pub name: &'static str,
    /// Its channel in a recording (`/plan`).
    pub channel: &'static str,
    /// Its message type's name in the schemas (`hexapod_msgs/Plan`; a channel's schema is
    /// named with [`crate::ros::ros2_type_name`]).
    pub schema_name: &'static str,
    /// Its message type's ros2msg schema text.
    pub schema: fn() -> String,
    /// The size of one sample, bytes.
    pub sample_bytes: usize,
}

impl PartialEq for AnyTopic {
    fn eq(&self, other: &AnyTopic) -> bool {
        self.name == other.name
    }
}

impl Eq for AnyTopic {}

impl<T: RosMessage> Topic<T> {
    /// The topic with its type erased.
    pub const fn erased(self) -> AnyTopic {
        AnyTopic {
            name: self.name,
            channel: self.channel,
            schema_name: T::NAME,
            schema: T::schema,
            sample_bytes: core::mem::size_of::<T>(),
        }
    }
}

/// Every topic, in recording order.
pub const ALL: [AnyTopic; 11] = [
    COMMAND.erased(),
    FEEDBACK.erased(),
    PLAN.erased(),
    JOINTS.erased(),
    KEY.erased(),
    EVENT.erased(),
    STATUS.erased(),
    TRUTH.erased(),
    TELEOP.erased(),
    REMOTE.erased(),
    LINK.erased(),
];

/// The graph topic a recorded channel carries: `/plan` (and `plan`, as recordings before the ROS 2
/// names have it) is `plan`; any other channel (`/scene`) is itself.
pub fn graph_name(channel: &str) -> &str {
    match channel.strip_prefix('/') {
        Some(name) if ALL.iter().any(|t| t.name == name) => name,
        _ => channel,
    }
}

/// The iceoryx2 service name of a topic name.
pub fn service_name(topic: &str) -> String {
    format!("hexapod/{topic}")
}

/// The raw iceoryx2 hop `hexapod bench` measures the graph against: Key samples sent back and
/// forth between two threads, outside the graph's own topics.
pub mod bench {
    use super::Topic;
    use crate::Key;

    /// Ping, there.
    pub const PING: Topic<Key> = Topic::new("bench-ping", "/bench-ping");
    /// Pong, back.
    pub const PONG: Topic<Key> = Topic::new("bench-pong", "/bench-pong");
}
