// Writes rosbag2's sqlite3 storage with sql.js (SQLite compiled to WebAssembly), in the tables and
// metadata.yaml rosbag2 writes:
//   rover_db3/        the drive split over two .db3 files (metadata.yaml lists both)
//   rover_db3_zstd/   two frames, each message compressed with zstd (compression_mode: message)
//   encodings.db3     one small image in every raw encoding, and a PNG (a lone .db3)
//     node make_db3.mjs PLAN.json OUT_DIR
import initSqlJs from "sql.js";
import * as zstd from "@foxglove/wasm-zstd";
import { mkdirSync, readFileSync, writeFileSync } from "node:fs";
import * as msg from "./messages.mjs";

const [planPath, outDir] = process.argv.slice(2);
const plan = JSON.parse(readFileSync(planPath, "utf8"));
const SQL = await initSqlJs();
await zstd.isLoaded;

const SCHEMA = `
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                    serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
                      data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
INSERT INTO schema VALUES (3, 'humble');
`;
const TOPICS = [
  ["/camera/image_raw/compressed", msg.TYPES.compressed],
  ["/camera/camera_info", msg.TYPES.info],
  ["/joint_states", msg.TYPES.joints],
];

// The drive's messages in time order: [topic index, stamp ns (BigInt), data].
function drive(frameCount) {
  const frames = plan.frames.slice(0, frameCount);
  const end = BigInt(frames[frames.length - 1].stamp_ns);
  const out = [];
  for (const f of frames) {
    out.push([1, BigInt(f.stamp_ns), msg.cameraInfo(f.stamp_ns, plan.camera)]);
    out.push([0, BigInt(f.stamp_ns), msg.compressed(f.stamp_ns, "jpeg", Buffer.from(f.jpeg, "base64"))]);
  }
  for (const j of plan.joints)
    if (BigInt(j.stamp_ns) <= end) out.push([2, BigInt(j.stamp_ns), msg.jointState(j.stamp_ns, j.name, j.position)]);
  out.sort((a, b) => (a[1] < b[1] ? -1 : a[1] > b[1] ? 1 : 0));
  return out;
}

function writeBag(dir, messages, files, compress) {
  mkdirSync(`${outDir}/${dir}`, { recursive: true });
  const per = Math.ceil(messages.length / files);
  const names = [];
  const counts = TOPICS.map(() => 0);
  let id = 1;
  for (let k = 0; k < files; ++k) {
    const db = new SQL.Database();
    db.run(SCHEMA);
    TOPICS.forEach(([name, type], i) =>
      db.run("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", [i + 1, name, type]));
    for (const [topic, stamp, data] of messages.slice(k * per, (k + 1) * per)) {
      const t = stamp + BigInt(plan.receive_delay_ns);
      // The time stamp as an SQL integer literal: JavaScript numbers cannot hold it exactly.
      db.run(`INSERT INTO messages VALUES (?, ?, ${t.toString()}, ?)`,
        [id++, topic + 1, compress ? zstd.compress(data, 3) : data]);
      counts[topic]++;
    }
    const name = `${dir}_${k}.db3`;
    writeFileSync(`${outDir}/${dir}/${name}`, db.export());
    names.push(name);
    db.close();
  }
  const start = messages[0][1] + BigInt(plan.receive_delay_ns);
  const duration = messages[messages.length - 1][1] - messages[0][1];
  const yaml = [
    "rosbag2_bagfile_information:",
    "  version: 5",
    "  storage_identifier: sqlite3",
    `  duration:\n    nanoseconds: ${duration}`,
    `  starting_time:\n    nanoseconds_since_epoch: ${start}`,
    `  message_count: ${messages.length}`,
    "  topics_with_message_count:",
    ...TOPICS.flatMap(([name, type], i) => [
      "    - topic_metadata:",
      `        name: ${name}`,
      `        type: ${type}`,
      "        serialization_format: cdr",
      '        offered_qos_profiles: ""',
      `      message_count: ${counts[i]}`,
    ]),
    `  compression_format: "${compress ? "zstd" : ""}"`,
    `  compression_mode: "${compress ? "MESSAGE" : ""}"`,
    "  relative_file_paths:",
    ...names.map((n) => `    - ${n}`),
    "",
  ].join("\n");
  writeFileSync(`${outDir}/${dir}/metadata.yaml`, yaml);
}

writeBag("rover_db3", drive(plan.frames.length), 2, false);
{
  const db = new SQL.Database();
  db.run(SCHEMA);
  let t = BigInt(plan.frames[0].stamp_ns);
  const add = (id, topic, type, data) => {
    db.run("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", [id, topic, type]);
    db.run(`INSERT INTO messages VALUES (?, ?, ${t.toString()}, ?)`, [id, id, data]);
    t += 1000n;
  };
  plan.encodings.forEach((e, i) =>
    add(i + 1, `/enc/${i}_${e.encoding}${e.big_endian ? "_be" : ""}`, msg.TYPES.image, msg.image(t, e)));
  const c = plan.compressed;
  add(plan.encodings.length + 1, "/enc/png", msg.TYPES.compressed,
    msg.compressed(t, c.format, Buffer.from(c.data, "base64")));
  writeFileSync(`${outDir}/encodings.db3`, db.export());
  db.close();
}
writeBag("rover_db3_zstd", drive(2), 1, true);
