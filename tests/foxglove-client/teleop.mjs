// A Teleop panel as Foxglove's client library makes one: advertise /cmd_vel
// (geometry_msgs/Twist, json) on a server with the clientPublish capability, send a Twist every
// 50 ms for SECONDS, then stop and stay connected for AFTER seconds.
// Usage: node teleop.mjs ws://HOST:PORT SECONDS AFTER LINEAR_X [INTERVAL_MS BURST SCHEMA]
// (a flood: BURST Twists every INTERVAL_MS; SCHEMA: the schema name advertised).
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
const [url, seconds, after, linearX] = [
  process.argv[2],
  Number(process.argv[3]),
  Number(process.argv[4]),
  Number(process.argv[5]),
];
const intervalMs = Number(process.argv[6] ?? 50);
const burst = Number(process.argv[7] ?? 1);
const schemaName = process.argv[8] ?? "geometry_msgs/Twist";
const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
const client = new FoxgloveClient({ ws });
const report = { capabilities: [], sent: 0, errors: [] };

client.on("serverInfo", (info) => {
  report.capabilities = info.capabilities;
  if (!info.capabilities.includes("clientPublish")) {
    // The server takes no teleop: nothing to send.
    setTimeout(() => {
      ws.close();
      process.stdout.write(JSON.stringify(report) + "\n", () => process.exit(0));
    }, 200);
    return;
  }
  const channel = client.advertise({ topic: "/cmd_vel", encoding: "json", schemaName });
  const twist = new TextEncoder().encode(
    JSON.stringify({ linear: { x: linearX, y: 0, z: 0 }, angular: { x: 0, y: 0, z: 0 } }),
  );
  const timer = setInterval(() => {
    for (let k = 0; k < burst; k++) {
      client.sendMessage(channel, twist);
      report.sent += 1;
    }
  }, intervalMs);
  setTimeout(() => {
    clearInterval(timer);
    setTimeout(() => {
      ws.close();
      process.stdout.write(JSON.stringify(report) + "\n", () => process.exit(0));
    }, after * 1000);
  }, seconds * 1000);
});
client.on("error", (e) => report.errors.push(String(e?.message ?? e)));
