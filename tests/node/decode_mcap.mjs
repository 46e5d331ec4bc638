// Decode every ros2msg/cdr channel of an MCAP file as the Foxglove viewer does: @mcap/core reads
// the file, @foxglove/rosmsg parses each channel's schema text and
// @foxglove/rosmsg2-serialization's MessageReader decodes each message. Prints JSON
// {topic: {fields: [...], rows: [[...], ...]}} (64-bit integers as decimal strings).
// Usage: node decode_mcap.mjs FILE   (the modules resolved from the working folder)
import { createRequire } from "node:module";
import { openMcap } from "./open_mcap.mjs";
const require = createRequire(process.cwd() + "/");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");

const reader = await openMcap(process.argv[2]);
const out = {};
const readers = new Map();
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  if (ch.messageEncoding !== "cdr" || !schema || schema.encoding !== "ros2msg") continue;
  const defs = parse(new TextDecoder().decode(schema.data), { ros2: true });
  readers.set(id, new MessageReader(defs));
  out[ch.topic] = { fields: defs[0].definitions.map((d) => d.name), rows: [] };
}
for await (const msg of reader.readMessages()) {
  const r = readers.get(msg.channelId);
  if (!r) continue;
  const ch = reader.channelsById.get(msg.channelId);
  const m = r.readMessage(msg.data);
  out[ch.topic].rows.push(out[ch.topic].fields.map((f) => m[f]));
}
process.stdout.write(JSON.stringify(out, (k, v) => (typeof v === "bigint" ? v.toString() : v)), () => process.exit(0));
