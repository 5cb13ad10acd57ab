// Writes the MCAP fixtures with the official @mcap/core writer:
//   rover.mcap                  chunked, zstd, with its summary and indexes (rosbag2's default)
//   rover_lz4_no_summary.mcap   chunked, lz4, no summary, no index (a linear scan reads it)
//   rover_unchunked.mcap        messages outside chunks, with a summary
//   encodings.mcap              one small image in every raw encoding, and a PNG
//     node make_mcap.mjs PLAN.json OUT_DIR
import { McapWriter } from "@mcap/core";
import * as zstd from "@foxglove/wasm-zstd";
import lz4 from "lz4js";
import { readFileSync, writeFileSync } from "node:fs";
import * as msg from "./messages.mjs";

const [planPath, outDir] = process.argv.slice(2);
const plan = JSON.parse(readFileSync(planPath, "utf8"));
await zstd.isLoaded;

class MemoryWritable {
  chunks = [];
  size = 0n;
  position() {
    return this.size;
  }
  async write(buffer) {
    this.chunks.push(Buffer.from(buffer));
    this.size += BigInt(buffer.byteLength);
  }
  bytes() {
    return Buffer.concat(this.chunks);
  }
}

async function write(name, options, fill) {
  const writable = new MemoryWritable();
  const w = new McapWriter({ writable, ...options });
  await w.start({ profile: "ros2", library: "@mcap/core (optikin fixtures)" });
  const channels = {};
  let sequence = 0;
  const channel = async (topic, type) => {
    if (!channels[topic]) {
      const schemaId = await w.registerSchema({
        name: type,
        encoding: "ros2msg",
        data: new TextEncoder().encode(msg.DEFINITIONS[type]),
      });
      channels[topic] = await w.registerChannel({ topic, schemaId, messageEncoding: "cdr", metadata: new Map() });
    }
    return channels[topic];
  };
  const add = async (topic, type, stampNs, data) => {
    const logTime = BigInt(stampNs) + BigInt(plan.receive_delay_ns);
    await w.addMessage({ channelId: await channel(topic, type), sequence: sequence++, logTime, publishTime: logTime, data });
  };
  await fill(add);
  await w.end();
  writeFileSync(`${outDir}/${name}`, writable.bytes());
}

// The rover's drive: joint readings and frames in time order, a CameraInfo with every frame.
function rover(frameCount) {
  return async (add) => {
    const frames = plan.frames.slice(0, frameCount);
    const end = BigInt(frames[frames.length - 1].stamp_ns);
    const events = [];
    for (const f of frames) events.push({ t: BigInt(f.stamp_ns), f });
    for (const j of plan.joints) if (BigInt(j.stamp_ns) <= end) events.push({ t: BigInt(j.stamp_ns), j });
    events.sort((a, b) => (a.t < b.t ? -1 : a.t > b.t ? 1 : 0));
    for (const e of events) {
      if (e.f) {
        await add("/camera/camera_info", msg.TYPES.info, e.f.stamp_ns, msg.cameraInfo(e.f.stamp_ns, plan.camera));
        await add("/camera/image_raw/compressed", msg.TYPES.compressed, e.f.stamp_ns,
          msg.compressed(e.f.stamp_ns, "jpeg", Buffer.from(e.f.jpeg, "base64")));
      } else {
        await add("/joint_states", msg.TYPES.joints, e.j.stamp_ns, msg.jointState(e.j.stamp_ns, e.j.name, e.j.position));
      }
    }
  };
}

const none = {
  useStatistics: false, useSummaryOffsets: false, repeatSchemas: false, repeatChannels: false,
  useAttachmentIndex: false, useMetadataIndex: false, useMessageIndex: false, useChunkIndex: false,
};
await write("rover.mcap", {
  chunkSize: 64 * 1024,  // about a frame a chunk: a damaged chunk costs one frame
  compressChunk: (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) }),
}, rover(plan.frames.length));
await write("rover_lz4_no_summary.mcap", {
  ...none,
  chunkSize: 128 * 1024,
  compressChunk: (data) => ({ compression: "lz4", compressedData: lz4.compress(data) }),
}, rover(2));
await write("rover_unchunked.mcap", { useChunks: false }, rover(2));
await write("encodings.mcap", {}, async (add) => {
  let t = BigInt(plan.frames[0].stamp_ns);
  for (const [i, e] of plan.encodings.entries()) {
    const topic = `/enc/${i}_${e.encoding}${e.big_endian ? "_be" : ""}`;
    await add(topic, msg.TYPES.image, t, msg.image(t, e, i === 4));  // mono8 in big-endian CDR
    t += 1000n;
  }
  const c = plan.compressed;
  await add("/enc/png", msg.TYPES.compressed, t, msg.compressed(t, c.format, Buffer.from(c.data, "base64")));
});
