// Read an amb-cosim MCAP file with the independent TypeScript reader (@mcap/core), decode every
// CDR message with @foxglove/cdr and print {topic: {schema, encoding, fields, values}} as JSON.
// Usage: node read_mcap.mjs FILE   (the modules resolved from NODE_PATH or the working folder)
import { createRequire } from "node:module";
import { openMcap } from "./open_mcap.mjs";
const require = createRequire(process.cwd() + "/");
const { CdrReader } = require("@foxglove/cdr");

const reader = await openMcap(process.argv[2]);
const out = {};
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  out[ch.topic] = { schema: schema ? schema.name : "", schemaEncoding: schema ? schema.encoding : "",
                    encoding: ch.messageEncoding, metadata: Object.fromEntries(ch.metadata), values: [],
                    count: Number(reader.statistics.channelMessageCounts.get(id) ?? 0n) };
}
for await (const msg of reader.readMessages()) {
  const ch = reader.channelsById.get(msg.channelId);
  const o = out[ch.topic];
  if (ch.messageEncoding !== "cdr") continue;
  const schema = reader.schemasById.get(ch.schemaId);
  const n = new TextDecoder().decode(schema.data).split("\n").filter((l) => l.startsWith("float64 ")).length;
  const r = new CdrReader(msg.data);
  const row = [];
  for (let i = 0; i < n; i++) row.push(r.float64());
  if (r.offset !== msg.data.length) throw new Error(`${ch.topic}: ${msg.data.length - r.offset} bytes left over`);
  if (BigInt(Math.round(row[0] * 1e9)) !== msg.logTime) throw new Error(`${ch.topic}: t ${row[0]} != log time ${msg.logTime}`);
  o.values.push(row);
}
process.stdout.write(JSON.stringify(out));
