// Open an MCAP file with @mcap/core's indexed reader (zstd chunks through fzstd); the modules are
// resolved from the working folder, where the test helper installed them.
import { readFile } from "node:fs/promises";
import { createRequire } from "node:module";
const require = createRequire(process.cwd() + "/");
const { McapIndexedReader } = require("@mcap/core");
const fzstd = require("fzstd");

export async function openMcap(path) {
  const data = await readFile(path);
  const readable = {
    size: async () => BigInt(data.length),
    read: async (offset, length) => data.subarray(Number(offset), Number(offset + length)),
  };
  return McapIndexedReader.Initialize({
    readable,
    decompressHandlers: { zstd: (buf, size) => fzstd.decompress(buf, new Uint8Array(Number(size))) },
  });
}
