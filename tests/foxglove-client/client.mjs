// Foxglove's own client (@foxglove/ws-protocol) and decoders (@foxglove/rosmsg2-serialization
// for cdr: every channel of the live view is a ROS 2 type) against the live view.
// Usage: node client.mjs ws://HOST:PORT SECONDS
// Prints one JSON report: the plan ticks in arrival order, and per scene its tick, feet and
// support polygon checked against the plan of that tick, and the body pose against truth.
import wsProtocol from "@foxglove/ws-protocol";
import rosmsg from "@foxglove/rosmsg";
import rosmsg2 from "@foxglove/rosmsg2-serialization";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
const { parse } = rosmsg;
const { MessageReader } = rosmsg2;

const [url, seconds] = [process.argv[2], Number(process.argv[3] ?? 5)];
// The SDK's server names the ws-protocol "foxglove.sdk.v1" (the client library's own name for it
// is "foxglove.websocket.v1"; the library takes the WebSocket as given).
const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
const client = new FoxgloveClient({ ws });
const decoders = new Map(); // subscription id -> { topic, decode }
const report = { channels: [], planTicks: [], scenes: [], poses: [], errors: [] };
const plans = new Map(); // tick -> plan
const truths = new Map(); // tick -> truth
const scenes = []; // the scenes seen: judged against their plans at the end
let lastSceneTick = null;

function decoderOf(channel) {
  if (channel.encoding === "cdr") {
    const reader = new MessageReader(parse(channel.schema, { ros2: true }));
    return (data) => reader.readMessage(data);
  }
  if (channel.encoding === "protobuf") {
    const bytes = Buffer.from(channel.schema, "base64");
    const set = descriptor.FileDescriptorSet.decode(bytes);
    const type = protobuf.Root.fromDescriptor(set).lookupType(channel.schemaName);
    return (data) => type.toObject(type.decode(data), { defaults: true, longs: Number });
  }
  return null;
}

client.on("advertise", (channels) => {
  for (const c of channels) {
    report.channels.push({ topic: c.topic, encoding: c.encoding, schemaName: c.schemaName });
    if (["/plan", "/scene", "/terrain", "/tf", "/truth", "/joint_states", "/robot_description"].includes(c.topic)) {
      const decode = decoderOf(c);
      if (decode) {
        decoders.set(client.subscribe(c.id), { topic: c.topic, decode });
      }
    }
  }
});

const near = (a, b) => Math.abs(a - b) < 1e-6;

client.on("message", ({ subscriptionId, data }) => {
  const d = decoders.get(subscriptionId);
  if (!d) return;
  let m;
  try {
    m = d.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  } catch (e) {
    report.errors.push(`${d.topic}: ${e}`);
    return;
  }
  if (d.topic === "/plan") {
    const tick = Number(m.stamp.tick);
    report.planTicks.push(tick);
    plans.set(tick, m);
  } else if (d.topic === "/truth") {
    truths.set(Number(m.stamp.tick), m);
  } else if (d.topic === "/terrain") {
    // visualization_msgs/MarkerArray: the slab and every feature, CUBE markers and the like.
    const cubes = m.markers.filter((k) => k.type === 1);
    report.terrain = { frame: m.markers[0]?.header.frame_id, cubes: cubes.length };
  } else if (d.topic === "/scene") {
    // A tick's markers: a DELETEALL first, then each entity's primitives in its namespace, and
    // the tick's label (TEXT_VIEW_FACING, ns "tick").
    const ns = (name) => m.markers.filter((k) => k.ns === name && k.action === 0);
    const label = ns("tick").find((k) => k.type === 9);
    const tick = Number(label.text.split(" ")[1]);
    lastSceneTick = tick;
    const poly = ns("support_polygon").filter((k) => k.type === 4);
    // A closed line: its first point again at the end.
    const vertices = poly.length ? poly[0].points.slice(0, -1) : [];
    // Judged at the end against the plan of its tick: the scene and the plan reach the server
    // by different paths, so under load a scene may come a moment before its plan.
    scenes.push({
      tick,
      deletesFirst: m.markers[0]?.action === 3,
      // The feet: one SPHERE_LIST (7), a point a foot.
      feetX: ns("feet").flatMap((k) => (k.type === 7 ? k.points.map((p) => p.x) : k.type === 2 ? [k.pose.position.x] : [])),
      vertices,
    });
  } else if (d.topic === "/tf") {
    // tf2_msgs/TFMessage.
    const body = m.transforms.find((t) => t.header.frame_id === "world" && t.child_frame_id === "base_link");
    const truth = truths.get(lastSceneTick);
    if (body && truth) {
      const p = truth.position_world_m;
      const t = body.transform.translation;
      report.poses.push({
        tick: lastSceneTick,
        error_m: Math.hypot(t.x - p.x, t.y - p.y, t.z - p.z),
      });
    }
  } else if (d.topic === "/robot_description") {
    report.robotDescription = m.data.length;
  } else if (d.topic === "/joint_states") {
    report.jointStates = m.name.length;
  }
});

client.on("error", (e) => report.errors.push(String(e?.message ?? e)));
setTimeout(() => {
  // Each channel's subscription takes effect on its own, so the first scenes may come before
  // the first plan, and the last ones after the last: only scenes between are judged.
  const first = Math.min(...report.planTicks);
  const last = Math.max(...report.planTicks);
  for (const { tick, feetX, vertices, deletesFirst } of scenes.filter((s) => s.tick >= first && s.tick <= last)) {
    const plan = plans.get(tick);
    const support = plan ? plan.feet.filter((f) => f.phase === 0).map((f) => f.desired_pos_body_m) : [];
    report.scenes.push({
      tick,
      feet: feetX.length,
      deletesFirst,
      vertices: vertices.length,
      planSeen: Boolean(plan),
      verticesAreSupportFeet:
        Boolean(plan) &&
        vertices.length >= 3 &&
        vertices.every((p) => support.some((f) => near(f.x, p.x) && near(f.y, p.y) && near(f.z, p.z))),
      feetArePlanFeet: Boolean(plan) && feetX.every((x, i) => near(x, plan.feet[i].desired_pos_body_m.x)),
    });
  }
  // Exit once the report is written: a pipe takes 64 KiB at a time, and exit would cut it.
  ws.close();
  process.stdout.write(JSON.stringify(report) + "\n", () => process.exit(0));
}, seconds * 1000);
