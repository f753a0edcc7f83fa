//! The bridge as a task ([`hexapod_task`]): each step passes what the table lets cross, both
//! ways, checks every sample that arrives, and publishes the link's state. It is not on the
//! control path: no control service waits for it, and the safe stop does not depend on it
//! (the input halts the vehicle when the remote input stops coming, whatever the bridge does).
//!
//! The robot's side reads the console's topics and sends them at the table's rates; it passes
//! each checked `remote` sample to the input, stamped with the newest Feedback tick it has seen
//! (the input judges its age in ticks), and echoes the station's send time back so the station
//! measures the round trip. The station's side publishes what the robot sends into its own
//! graph for its console, and sends the operator's input (its console's keys, its gamepad, or a
//! script) at the table's rate whether or not anything changed: its arrival is the heartbeat.

use std::collections::{BTreeSet, VecDeque};
use std::time::Duration;

use anyhow::Context as _;
use hexapod_input::gamepad::{PadMap, PadState, read_gilrs};
use hexapod_input::operator::OperatorConfig;
use hexapod_ipc_types::topics::{self, AnyTopic, Topic};
use hexapod_ipc_types::{Event, EventKind, Link, Remote, Source, Stamp, Stamped, key_codes};
use hexapod_task::{Context, Fatal, Idle, Next, Task, TaskError, Wiring};
use zenoh::Wait as _;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::{Sample, SampleKind};

use crate::config::{BridgeConfig, Side};
use crate::script::Script;
use crate::session;
use crate::wire::{self, Crossing, WireError};

/// How often a step runs: the most a sample waits in the bridge.
pub const STEP: Duration = Duration::from_millis(2);
/// How often the link's state is published when nothing changes.
const LINK_EVERY_NS: u64 = 100_000_000;
/// Samples an incoming topic may queue between two steps.
const QUEUE: usize = 256;
/// Keys each Remote sample repeats.
const KEY_WINDOW: usize = 8;

const ROBOT_READS: [AnyTopic; 5] = [
    topics::FEEDBACK.erased(),
    topics::PLAN.erased(),
    topics::COMMAND.erased(),
    topics::STATUS.erased(),
    topics::EVENT.erased(),
];
const ROBOT_PUBLISHES: [AnyTopic; 3] = [
    topics::REMOTE.erased(),
    topics::LINK.erased(),
    topics::EVENT.erased(),
];
const STATION_READS: [AnyTopic; 1] = [topics::KEY.erased()];

/// The robot side's wiring: it reads the console's topics, publishes the remote input.
pub const ROBOT_WIRING: Wiring = Wiring {
    name: "bridge",
    source: Source::Bridge,
    subscribes: &[],
    triggered: false,
    idle: Idle::After(STEP),
    reads: &ROBOT_READS,
    publishes: &ROBOT_PUBLISHES,
};

/// The station side's wiring: it reads its console's keys, publishes what the robot sends.
pub const STATION_WIRING: Wiring = Wiring {
    reads: &STATION_READS,
    // What the robot sends, into the station's graph.
    publishes: &crate::config::TO_STATION,
    ..ROBOT_WIRING
};

/// The counters of one side (in its Link samples).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Samples sent to the other side.
    pub sent: u64,
    /// Samples received and passed on.
    pub received: u64,
    /// Dropped on arrival as malformed.
    pub malformed: u64,
    /// Dropped on arrival as late.
    pub late: u64,
}

/// One topic toward the other side.
struct Outgoing {
    topic: AnyTopic,
    publisher: Publisher<'static>,
    /// 0: every sample.
    period_ns: u64,
    last_sent_ns: u64,
    /// The newest sample not yet sent (rate-limited topics).
    pending: Option<Vec<u8>>,
}

/// What became of a sample that arrived well-formed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Arrival {
    /// Passed on.
    New,
    /// Older than one already passed on: dropped, counted.
    Late,
    /// The same as the last passed on (it came over the second connection too).
    Duplicate,
}

/// One topic from the other side.
struct Incoming {
    topic: AnyTopic,
    subscriber: Subscriber<FifoChannelHandler<Sample>>,
}

/// The station's operator: keys, a pad, or a script.
struct StationOperator {
    keys: VecDeque<u32>,
    key_count: u64,
    map: PadMap,
    pads: Option<gilrs::Gilrs>,
    pad_before: PadState,
    script: Option<Script>,
    script_s: f64,
    seq: u64,
}

/// The bridge of one side.
pub struct BridgeTask {
    config: BridgeConfig,
    session: zenoh::Session,
    _token: zenoh::liveliness::LivelinessToken,
    peers_sub: Subscriber<FifoChannelHandler<Sample>>,
    peers: BTreeSet<String>,
    outgoing: Vec<Outgoing>,
    incoming: Vec<Incoming>,
    counters: Counters,
    /// When the newest sample from the other side arrived, ns.
    newest_in_ns: Option<u64>,
    /// The robot: the newest Feedback tick it has seen.
    feedback_tick: u64,
    /// The robot: the newest station sample passed on (its seq and send time).
    newest_remote: Option<(u64, u64)>,
    /// The station: the newest round trip, ns.
    round_trip_ns: u64,
    last_link_ns: u64,
    last_link: Option<(u8, u64, u64)>,
    started_ns: Option<u64>,
    contact_ns: Option<u64>,
    operator: Option<StationOperator>,
    lost_said: bool,
    /// The station: a second connection that carries the operator's input again. TCP delivers
    /// in order, so one lost packet whose retransmission is lost too holds everything behind it
    /// until a retransmission timeout (200 ms at least): on a lossy link one connection stalls
    /// past the deadline now and then, two at once rarely.
    spare: Option<(zenoh::Session, Publisher<'static>)>,
}

fn peer_name(key: &str, side: Side) -> String {
    let prefix = match side {
        Side::Robot => "hexapod/robots/",
        Side::Station => "hexapod/stations/",
    };
    let rest = key.strip_prefix(prefix).unwrap_or(key);
    rest.rsplit('/').next().unwrap_or(rest).to_owned()
}

impl BridgeTask {
    /// Opens the network session of `config` and declares everything the table crosses.
    pub fn new(config: BridgeConfig) -> anyhow::Result<BridgeTask> {
        config.check()?;
        anyhow::ensure!(
            session::valid_name(&config.robot) && session::valid_name(&config.name),
            "robot and station names are letters, digits, '-', '_' and '.': {:?}, {:?}",
            config.robot,
            config.name
        );
        let zs = session::open(&config)?;
        let zerr = |what: &str, e: zenoh::Error| anyhow::anyhow!("{what}: {e}");
        let token_key = match config.side {
            Side::Robot => session::robot_token(&config.robot),
            Side::Station => session::station_token(&config.robot, &config.name),
        };
        let token = zs
            .liveliness()
            .declare_token(token_key)
            .wait()
            .map_err(|e| zerr("declaring the liveliness token", e))?;
        let watch = match config.side {
            Side::Robot => format!("hexapod/stations/{}/*", config.robot),
            Side::Station => session::robot_token(&config.robot),
        };
        let peers_sub = zs
            .liveliness()
            .declare_subscriber(watch)
            .history(true)
            .with(zenoh::handlers::FifoChannel::new(QUEUE))
            .wait()
            .map_err(|e| zerr("watching the other side", e))?;
        let mut outgoing = Vec::new();
        for row in config.toward(config.side.other()) {
            let topic = crossing_topic(&row.topic)?;
            let publisher = publisher(&zs, &config.robot, topic)?;
            outgoing.push(Outgoing {
                topic,
                publisher,
                period_ns: if row.rate_hz > 0.0 {
                    (1e9 / row.rate_hz) as u64
                } else {
                    0
                },
                last_sent_ns: 0,
                pending: None,
            });
        }
        let mut incoming = Vec::new();
        for row in config.toward(config.side) {
            let topic = crossing_topic(&row.topic)?;
            let subscriber = zs
                .declare_subscriber(session::topic_key(&config.robot, topic.name))
                .with(zenoh::handlers::FifoChannel::new(QUEUE))
                .wait()
                .map_err(|e| zerr("declaring a subscriber", e))?;
            incoming.push(Incoming { topic, subscriber });
        }
        let operator = match config.side {
            Side::Robot => None,
            Side::Station => Some(StationOperator::new(&config)?),
        };
        let spare = match config.side {
            Side::Robot => None,
            Side::Station => {
                let s = session::open(&config)?;
                let p = publisher(&s, &config.robot, topics::REMOTE.erased())?;
                Some((s, p))
            }
        };
        match config.side {
            Side::Robot => tracing::info!(
                robot = config.robot,
                endpoints = ?config.endpoints,
                secured = config.credentials.is_some(),
                "the bridge listens for a station"
            ),
            Side::Station => tracing::info!(
                robot = config.robot,
                endpoints = ?config.endpoints,
                "the station connects to its robot"
            ),
        }
        Ok(BridgeTask {
            config,
            session: zs,
            _token: token,
            peers_sub,
            peers: BTreeSet::new(),
            outgoing,
            incoming,
            counters: Counters::default(),
            newest_in_ns: None,
            feedback_tick: 0,
            newest_remote: None,
            round_trip_ns: 0,
            last_link_ns: 0,
            last_link: None,
            started_ns: None,
            contact_ns: None,
            operator,
            lost_said: false,
            spare,
        })
    }

    /// The counters so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    fn event(
        &self,
        ctx: &Context<'_>,
        kind: EventKind,
        value: i64,
        text: &str,
    ) -> Result<(), TaskError> {
        let tick = self.feedback_tick;
        ctx.publish(
            topics::EVENT,
            Event::new(tick, kind, Source::Bridge, value, text),
        )?;
        Ok(())
    }

    /// The other side's liveliness tokens: who is there.
    fn watch_peers(&mut self, ctx: &Context<'_>) -> Result<(), TaskError> {
        while let Some(s) = self.peers_sub.try_recv().map_err(|e| e.to_string())? {
            let name = peer_name(s.key_expr().as_str(), self.config.side.other());
            let (came, text) = match s.kind() {
                SampleKind::Put => (self.peers.insert(name.clone()), "connected"),
                SampleKind::Delete => (self.peers.remove(&name), "gone"),
            };
            if came {
                let up = s.kind() == SampleKind::Put;
                if up {
                    tracing::info!(peer = name, "the other side connected");
                } else {
                    tracing::warn!(peer = name, "the other side is gone");
                }
                if self.config.side == Side::Robot {
                    self.event(
                        ctx,
                        EventKind::LinkPeer,
                        i64::from(up),
                        &format!("station {name} {text}"),
                    )?;
                }
            }
        }
        Ok(())
    }

    /// Reads the local topics that cross, sending each as its row says.
    fn send_out(&mut self, ctx: &Context<'_>, now: u64) -> Result<(), TaskError> {
        // The robot always reads Feedback: its tick stamps the remote input.
        if self.config.side == Side::Robot {
            self.take(ctx, topics::FEEDBACK)?;
            self.take(ctx, topics::PLAN)?;
            self.take(ctx, topics::COMMAND)?;
            self.take(ctx, topics::STATUS)?;
            self.take(ctx, topics::EVENT)?;
        }
        for out in &mut self.outgoing {
            let due = out.period_ns > 0 && now.saturating_sub(out.last_sent_ns) >= out.period_ns;
            if due && let Some(bytes) = out.pending.take() {
                if out.publisher.put(bytes).wait().is_ok() {
                    self.counters.sent += 1;
                }
                out.last_sent_ns = now;
            }
        }
        Ok(())
    }

    /// Drains `topic`: each sample sent (a row of every sample), or the newest kept for the
    /// row's next turn (encoded once, not every sample it drains).
    fn take<M: Crossing + Stamped + Copy + 'static>(
        &mut self,
        ctx: &Context<'_>,
        topic: Topic<M>,
    ) -> Result<(), TaskError> {
        let is_feedback = topic.name() == topics::FEEDBACK.name();
        let mut newest = None;
        let mut out = self
            .outgoing
            .iter_mut()
            .find(|o| o.topic.name == topic.name());
        while let Some(m) = ctx.try_recv(topic)? {
            if is_feedback {
                self.feedback_tick = self.feedback_tick.max(m.stamp().tick);
            }
            if m.stamp().source == Source::Bridge as u32 {
                continue; // our own events do not go back out
            }
            let Some(o) = out.as_deref_mut() else {
                continue; // not in the table: read, never sent
            };
            if o.period_ns > 0 {
                newest = Some(m);
            } else if o.publisher.put(wire::encode(&m)).wait().is_ok() {
                self.counters.sent += 1;
            }
        }
        if let (Some(o), Some(m)) = (out, newest) {
            o.pending = Some(wire::encode(&m));
        }
        Ok(())
    }

    /// Passes on what arrived from the other side, checked.
    fn take_in(&mut self, ctx: &Context<'_>, now: u64) -> Result<(), TaskError> {
        for i in 0..self.incoming.len() {
            while let Some(s) = self.incoming[i]
                .subscriber
                .try_recv()
                .map_err(|e| e.to_string())?
            {
                let bytes = s.payload().to_bytes();
                let topic = self.incoming[i].topic;
                let passed = match self.config.side {
                    Side::Robot => self.remote_in(ctx, &bytes, now)?,
                    Side::Station => self.station_in(ctx, topic, &bytes, now)?,
                };
                match passed {
                    Ok(Arrival::New) => {
                        self.counters.received += 1;
                        self.newest_in_ns = Some(now);
                        self.contact_ns.get_or_insert(now);
                    }
                    Ok(Arrival::Duplicate) => {}
                    Ok(Arrival::Late) => self.counters.late += 1,
                    Err(e) => {
                        self.counters.malformed += 1;
                        tracing::warn!(topic = topic.name, error = %e, "dropped a malformed sample from the other side");
                    }
                }
            }
        }
        Ok(())
    }

    /// The robot: a station's input, to the input service if it is newer than the last.
    fn remote_in(
        &mut self,
        ctx: &Context<'_>,
        bytes: &[u8],
        now: u64,
    ) -> Result<Result<Arrival, WireError>, TaskError> {
        let mut r: Remote = match wire::decode(bytes) {
            Ok(r) => r,
            Err(e) => return Ok(Err(e)),
        };
        if self.newest_remote == Some((r.station_seq, r.station_sent_ns)) {
            // The same sample over the second connection: passed on already.
            return Ok(Ok(Arrival::Duplicate));
        }
        let newer = self
            .newest_remote
            .is_none_or(|(seq, sent)| r.station_seq > seq || r.station_sent_ns > sent);
        if !newer {
            return Ok(Ok(Arrival::Late));
        }
        self.newest_remote = Some((r.station_seq, r.station_sent_ns));
        r.stamp = Stamp {
            tick: self.feedback_tick,
            ..Stamp::default()
        };
        ctx.publish(topics::REMOTE, r)?;
        // The echo, at once: the station's round trip.
        let link = self.link_state(now, r.station_sent_ns);
        if let Some(o) = self
            .outgoing
            .iter_mut()
            .find(|o| o.topic.name == topics::LINK.name())
            && o.publisher.put(wire::encode(&link)).wait().is_ok()
        {
            self.counters.sent += 1;
        }
        Ok(Ok(Arrival::New))
    }

    /// The station: a robot sample, into the station's graph.
    fn station_in(
        &mut self,
        ctx: &Context<'_>,
        topic: AnyTopic,
        bytes: &[u8],
        now: u64,
    ) -> Result<Result<Arrival, WireError>, TaskError> {
        fn pass<M: Crossing + Stamped + Copy + Default + Send + 'static>(
            ctx: &Context<'_>,
            topic: Topic<M>,
            bytes: &[u8],
        ) -> Result<Result<Arrival, WireError>, TaskError> {
            match wire::decode::<M>(bytes) {
                Ok(m) => {
                    // The robot's stamp is kept (its tick, its seq, its source).
                    ctx.publish_at(topic, m, m.stamp().t_pub_ns)?;
                    Ok(Ok(Arrival::New))
                }
                Err(e) => Ok(Err(e)),
            }
        }
        match topic.name {
            n if n == topics::PLAN.name() => pass(ctx, topics::PLAN, bytes),
            n if n == topics::FEEDBACK.name() => pass(ctx, topics::FEEDBACK, bytes),
            n if n == topics::COMMAND.name() => pass(ctx, topics::COMMAND, bytes),
            n if n == topics::STATUS.name() => pass(ctx, topics::STATUS, bytes),
            n if n == topics::EVENT.name() => pass(ctx, topics::EVENT, bytes),
            _ => match wire::decode::<Link>(bytes) {
                Ok(l) => {
                    if l.echo_station_sent_ns > 0 {
                        self.round_trip_ns = now.saturating_sub(l.echo_station_sent_ns);
                    }
                    Ok(Ok(Arrival::New))
                }
                Err(e) => Ok(Err(e)),
            },
        }
    }

    fn link_state(&self, now: u64, echo: u64) -> Link {
        let mut peer = [0u8; 32];
        if let Some(name) = self.peers.iter().next() {
            for (b, c) in peer.iter_mut().zip(name.bytes()) {
                *b = c;
            }
        }
        let age = self
            .newest_in_ns
            .map_or(u64::MAX, |t| now.saturating_sub(t));
        let fresh = age <= (self.config.deadline_s * 1e9) as u64;
        Link {
            stamp: Stamp {
                tick: self.feedback_tick,
                ..Stamp::default()
            },
            connected: u8::from(!self.peers.is_empty() && fresh),
            side: self.config.side.code(),
            round_trip_ns: self.round_trip_ns,
            newest_age_ns: if self.newest_in_ns.is_some() { age } else { 0 },
            sent: self.counters.sent,
            received: self.counters.received,
            dropped_malformed: self.counters.malformed,
            dropped_late: self.counters.late,
            echo_station_sent_ns: echo,
            peer,
        }
    }

    /// The link's state into this side's graph: a few times a second, and when it changes.
    fn publish_link(&mut self, ctx: &Context<'_>, now: u64) -> Result<(), TaskError> {
        let link = self.link_state(now, 0);
        let key = (link.connected, link.dropped_malformed, link.dropped_late);
        if self.last_link != Some(key) || now.saturating_sub(self.last_link_ns) >= LINK_EVERY_NS {
            ctx.publish(topics::LINK, link)?;
            self.last_link = Some(key);
            self.last_link_ns = now;
        }
        if self.config.side == Side::Station && self.contact_ns.is_some() {
            let lost = link.connected == 0;
            if lost && !self.lost_said {
                tracing::warn!(
                    age_ms = link.newest_age_ns / 1_000_000,
                    "LINK LOST: nothing from the robot"
                );
            } else if !lost && self.lost_said {
                tracing::info!(
                    "link back: the robot stays halted until you re-arm it (a mode key, or the deadman again)"
                );
            }
            self.lost_said = lost;
        }
        Ok(())
    }
}

/// The publisher of `topic` for `robot` on `session`: it drops rather than blocks (a step never
/// waits for the network); the operator's input and the link's echo go at once, ahead of the
/// rest.
fn publisher(
    zs: &zenoh::Session,
    robot: &str,
    topic: AnyTopic,
) -> anyhow::Result<Publisher<'static>> {
    let express = topic.name == topics::REMOTE.name() || topic.name == topics::LINK.name();
    zs.declare_publisher(session::topic_key(robot, topic.name))
        .congestion_control(CongestionControl::Drop)
        .priority(if express {
            Priority::RealTime
        } else {
            Priority::Data
        })
        .express(express)
        .wait()
        .map_err(|e| anyhow::anyhow!("declaring the publisher of {}: {e}", topic.name))
}

/// The topic of a table row (checked by `BridgeConfig::check`).
fn crossing_topic(name: &str) -> anyhow::Result<AnyTopic> {
    topics::ALL
        .into_iter()
        .find(|t| t.name == name)
        .with_context(|| format!("[bridge] topic {name:?} is no topic of the graph"))
}

impl StationOperator {
    fn new(config: &BridgeConfig) -> anyhow::Result<StationOperator> {
        let map = match &config.operator {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("reading {}", path.display()))?;
                toml::from_str::<OperatorConfig>(&text)
                    .with_context(|| format!("operator file {}", path.display()))?
                    .gamepad
            }
            None => PadMap::default(),
        };
        let pads = config.gamepad.then(gilrs::Gilrs::new).and_then(|g| {
            g.map_err(|e| tracing::warn!(error = %e, "no gamepad support; the keys drive"))
                .ok()
        });
        Ok(StationOperator {
            keys: VecDeque::with_capacity(KEY_WINDOW),
            key_count: 0,
            map,
            pads,
            pad_before: PadState::default(),
            script: config.script.as_deref().map(Script::load).transpose()?,
            script_s: 0.0,
            seq: 0,
        })
    }

    fn press(&mut self, c: char) {
        let code = u32::from(c);
        if !key_codes::is_key(code) {
            return;
        }
        if self.keys.len() == KEY_WINDOW {
            self.keys.pop_front();
        }
        self.keys.push_back(code);
        self.key_count += 1;
    }

    /// The operator's input now: `since_contact_s` after the robot first answered (none yet:
    /// the script waits).
    fn sample(&mut self, now: u64, since_contact_s: Option<f64>) -> Remote {
        let (mut stick, mut deadman, mut pad_connected) = ([0.0; 3], false, false);
        if let Some(pads) = self.pads.as_mut() {
            let pad = read_gilrs(pads);
            let reading = self.map.read(&pad);
            for k in self.map.pressed_keys(&self.pad_before, &pad) {
                self.press(k);
            }
            (stick, deadman, pad_connected) = (reading.stick, reading.deadman, pad.connected);
            self.pad_before = pad;
        }
        if let (Some(script), Some(t)) = (self.script.as_ref(), since_contact_s) {
            let (keys, held) = script.between(self.script_s, t);
            self.script_s = t;
            for k in keys {
                self.press(k);
            }
            (stick, deadman, pad_connected) = (held.stick, held.deadman, true);
        }
        self.seq += 1;
        let mut keys = [0u32; 8];
        for (k, c) in keys.iter_mut().zip(&self.keys) {
            *k = *c;
        }
        Remote {
            station_seq: self.seq,
            station_sent_ns: now,
            stick: stick.map(|a| {
                if a.is_finite() {
                    a.clamp(-1.0, 1.0)
                } else {
                    0.0
                }
            }),
            deadman: u8::from(deadman),
            pad_connected: u8::from(pad_connected),
            key_count: self.keys.len() as u8,
            keys,
            newest_key: self.key_count,
            ..Remote::default()
        }
    }
}

impl Task for BridgeTask {
    fn wiring(&self) -> Wiring {
        match self.config.side {
            Side::Robot => ROBOT_WIRING,
            Side::Station => STATION_WIRING,
        }
    }

    fn step(&mut self, ctx: &Context<'_>, _woken: bool) -> Result<Next, TaskError> {
        let now = ctx.now_ns();
        if self.started_ns.is_none() && self.config.side == Side::Robot && self.config.insecure {
            let open: Vec<&String> = self
                .config
                .endpoints
                .iter()
                .filter(|e| !crate::config::is_loopback(e))
                .collect();
            if let Some(e) = open.first() {
                tracing::warn!(endpoint = %e, "listening without credentials (--insecure): anyone who reaches the port may drive the robot");
                self.event(ctx, EventKind::LinkInsecure, 0, &format!("insecure: {e}"))?;
            }
        }
        let started = *self.started_ns.get_or_insert(now);
        self.watch_peers(ctx)?;
        self.take_in(ctx, now)?;
        if let Some(op) = self.operator.as_mut() {
            while let Some(k) = ctx.try_recv(topics::KEY)? {
                if let Some(c) = char::from_u32(k.code) {
                    op.press(c);
                }
            }
            let since = self.contact_ns.map(|c| now.saturating_sub(c) as f64 / 1e9);
            if let Some(out) = self
                .outgoing
                .iter_mut()
                .find(|o| o.topic.name == topics::REMOTE.name())
                && now.saturating_sub(out.last_sent_ns) >= out.period_ns
            {
                let bytes = wire::encode(&op.sample(now, since));
                if let Some((_, spare)) = &self.spare {
                    let _ = spare.put(bytes.clone()).wait();
                }
                if out.publisher.put(bytes).wait().is_ok() {
                    self.counters.sent += 1;
                }
                out.last_sent_ns = now;
            }
            if let (Some(script), Some(t)) = (op.script.as_ref(), since)
                && t >= script.end_s
            {
                tracing::info!(counters = ?self.counters, "the script is done");
                return Ok(Next::Stop);
            }
            let timeout_ns = (self.config.contact_timeout_s * 1e9) as u64;
            if self.contact_ns.is_none() && now.saturating_sub(started) > timeout_ns {
                return Err(Box::new(Fatal(format!(
                    "no answer from robot {:?} at {} in {} s: is it listening there, and are the credentials right?",
                    self.config.robot,
                    self.config.endpoints.join(", "),
                    self.config.contact_timeout_s
                ))));
            }
        }
        self.send_out(ctx, now)?;
        self.publish_link(ctx, now)?;
        Ok(Next::Sleep(STEP))
    }
}

impl Drop for BridgeTask {
    fn drop(&mut self) {
        if let Some((s, _)) = &self.spare {
            let _ = s.close().wait();
        }
        let _ = self.session.close().wait();
    }
}
