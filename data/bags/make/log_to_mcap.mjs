// A log folder written as an MCAP bag with the npm @mcap/core writer, its frames' image files as
// they are (CompressedImage: a PNG stays lossless), its reference as JointState, its camera as a
// CameraInfo with every frame; zstd chunks with a summary (rosbag2's default). Streams: one
// frame in memory at a time. For tools/bench/bag_bench.py.
//   node log_to_mcap.mjs LOG CAMERA_INFO_YAML OUT.mcap
import { McapWriter } from "@mcap/core";
import * as zstd from "@foxglove/wasm-zstd";
import { closeSync, openSync, readFileSync, writeSync } from "node:fs";
import * as msg from "./messages.mjs";
import { readLog } from "./read_log.mjs";

const [logDir, cameraInfo, out] = process.argv.slice(2);
await zstd.isLoaded;
const log = readLog(logDir, cameraInfo);

const fd = openSync(out, "w");
let size = 0n;
const writable = {
  position: () => size,
  write: async (buffer) => {
    writeSync(fd, buffer);
    size += BigInt(buffer.byteLength);
  },
};
const w = new McapWriter({
  writable,
  chunkSize: 4 * 1024 * 1024,
  compressChunk: (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 1) }),
});
await w.start({ profile: "ros2", library: "@mcap/core (optikin log_to_mcap)" });
const channels = {};
const channel = async (topic, type) => {
  if (!(topic in channels)) {
    const schemaId = await w.registerSchema({ name: type, encoding: "ros2msg",
      data: new TextEncoder().encode(msg.DEFINITIONS[type]) });
    channels[topic] = await w.registerChannel({ topic, schemaId, messageEncoding: "cdr", metadata: new Map() });
  }
  return channels[topic];
};
let sequence = 0;
for (const e of log.events()) {
  const id = await channel(e.topic, e.type);
  await w.addMessage({ channelId: id, sequence: sequence++, logTime: e.t, publishTime: e.t, data: e.data() });
}
await w.end();
closeSync(fd);
