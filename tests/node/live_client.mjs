// Watch a Foxglove WebSocket server as the Foxglove app does: Foxglove's own protocol client
// (@foxglove/ws-protocol) over `ws`, subscribe to TOPIC, decode every message with the
// advertised ros2msg schema by @foxglove/rosmsg + @foxglove/rosmsg2-serialization (the viewer's
// decoders), and print JSON when the server closes:
// {serverInfo, channels, subscribed, messages: [{timestamp, ...decoded fields}], timeFrames, lastTime}.
// Usage: node live_client.mjs URL TOPIC   (the modules resolved from the working folder)
import { createRequire } from "node:module";
const require = createRequire(process.cwd() + "/");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const WebSocket = require("ws");

const [url, topic] = process.argv.slice(2);
const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const out = { serverInfo: null, channels: [], subscribed: null, messages: [], timeFrames: 0, lastTime: null };
let reader = null;
let subscription = null;
client.on("serverInfo", (info) => { out.serverInfo = info; });
client.on("advertise", (channels) => {
  out.channels.push(...channels.map((c) => ({ id: c.id, topic: c.topic, encoding: c.encoding,
    schemaName: c.schemaName, schemaEncoding: c.schemaEncoding })));
  const ch = channels.find((c) => c.topic === topic);
  if (ch && subscription === null) {
    reader = new MessageReader(parse(ch.schema, { ros2: true }));
    subscription = client.subscribe(ch.id);
    out.subscribed = { channel: ch.id, subscription };
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  if (subscriptionId !== subscription) return;
  const m = reader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  out.messages.push({ timestamp: timestamp.toString(), ...m });
});
client.on("time", ({ timestamp }) => { out.timeFrames += 1; out.lastTime = timestamp.toString(); });
client.on("error", (e) => { process.stderr.write(`error: ${e}\n`); });
client.on("close", () => { process.stdout.write(JSON.stringify(out), () => process.exit(0)); });
