#!/usr/bin/env node
// Reads a navsafe MCAP recording back with the official MCAP reader
// (@mcap/core, as Foxglove uses it) and checks what Foxglove needs to show
// the episode without plugins: the channels and their encodings, the ROS 2
// schemas (every type a schema uses is defined in it), the message counts
// (the summary's statistics against the messages read, and per episode),
// one LaserScan decoded from its CDR bytes, and that a flipped byte is
// caught by the chunk CRC.
//
//   node check_recording.js FILE --episodes N [--beams 360] [--robot robot_0]
//   node check_recording.js FILE.partial --partial
// --partial: the file of a killed run: read from the start with the stream
// reader (chunk CRCs checked), it must hold at least one finished episode
// and end before a footer. Exit status 0 when every check holds; 1 with the
// failures listed.
"use strict";

const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");

function parseArgs(argv) {
  const a = { file: null, episodes: null, beams: 360, robot: "robot_0", partial: false };
  for (let i = 2; i < argv.length; ++i) {
    if (argv[i] === "--partial") a.partial = true;
    else if (argv[i] === "--episodes") a.episodes = Number(argv[++i]);
    else if (argv[i] === "--beams") a.beams = Number(argv[++i]);
    else if (argv[i] === "--robot") a.robot = argv[++i];
    else a.file = argv[i];
  }
  if (!a.file || (!a.partial && !Number.isInteger(a.episodes))) {
    console.error("usage: check_recording.js FILE --episodes N [--beams B] [--robot R]");
    process.exit(2);
  }
  return a;
}

const failures = [];
function check(cond, what) {
  if (!cond) failures.push(what);
  return cond;
}

// A random-access readable over a file, as McapIndexedReader wants.
async function fileReadable(path) {
  const fd = await fs.promises.open(path, "r");
  const size = (await fd.stat()).size;
  return {
    fd,
    size: async () => BigInt(size),
    read: async (offset, length) => {
      const buf = Buffer.alloc(Number(length));
      await fd.read(buf, 0, Number(length), Number(offset));
      return new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);
    },
  };
}

const PRIMITIVES = new Set([
  "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
  "int32", "uint32", "int64", "uint64", "string", "wstring",
]);

// Checks a ros2msg schema: the top-level definition, then "MSG: pkg/msg/Name"
// sections after lines of 80 '='; every field type resolves to a section.
function checkRos2Schema(name, text) {
  const sep = "=".repeat(80);
  const parts = text.split("\n" + sep + "\n");
  const defs = new Map([[name, parts[0]]]);
  for (const p of parts.slice(1)) {
    const first = p.split("\n")[0];
    if (!check(first.startsWith("MSG: "), `${name}: a section starts with '${first}'`)) continue;
    defs.set(first.slice(5).trim(), p.split("\n").slice(1).join("\n"));
  }
  const norm = (pkg, t) => {
    const s = t.split("/");
    return s.length === 1 ? `${pkg}/msg/${s[0]}` : `${s[0]}/msg/${s[s.length - 1]}`;
  };
  for (const [type, body] of defs) {
    const pkg = type.split("/")[0];
    for (const raw of body.split("\n")) {
      const line = raw.split("#")[0].trim();
      if (!line || line.includes("=")) continue;  // blank, comment, constant
      const t = line.split(/\s+/)[0].replace(/\[.*$/, "").replace(/<.*$/, "");
      if (PRIMITIVES.has(t)) continue;
      check(defs.has(norm(pkg, t)), `${name}: ${type} uses ${t}, not defined in the schema`);
    }
  }
  return defs;
}

// Plain CDR (XCDR1) reader of a ROS 2 payload: 4-byte encapsulation header,
// then little-endian values aligned relative to the byte after it.
class Cdr {
  constructor(bytes) {
    this.view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    this.bytes = bytes;
    this.at = 4;
  }
  align(n) {
    while ((this.at - 4) % n !== 0) this.at++;
  }
  u32() { this.align(4); const v = this.view.getUint32(this.at, true); this.at += 4; return v; }
  i32() { this.align(4); const v = this.view.getInt32(this.at, true); this.at += 4; return v; }
  f32() { this.align(4); const v = this.view.getFloat32(this.at, true); this.at += 4; return v; }
  string() {
    const n = this.u32();  // length including the terminating NUL
    const s = Buffer.from(this.bytes.subarray(this.at, this.at + n - 1)).toString("utf8");
    check(this.bytes[this.at + n - 1] === 0, "CDR string is NUL-terminated");
    this.at += n;
    return s;
  }
  f32seq() {
    const n = this.u32();
    const out = new Float32Array(n);
    for (let i = 0; i < n; ++i) out[i] = this.f32();
    return out;
  }
}

function decodeLaserScan(data) {
  check(data[0] === 0x00 && data[1] === 0x01, `CDR encapsulation is CDR_LE (got ${data[0]},${data[1]})`);
  const c = new Cdr(data);
  const s = {};
  s.sec = c.i32();
  s.nanosec = c.u32();
  s.frame_id = c.string();
  for (const f of ["angle_min", "angle_max", "angle_increment", "time_increment", "scan_time",
                   "range_min", "range_max"]) {
    s[f] = c.f32();
  }
  s.ranges = c.f32seq();
  s.intensities = c.f32seq();
  s.consumed = c.at;
  return s;
}

// A killed run's .partial file: complete chunks, then a cut.
function checkPartial(args) {
  const bytes = fs.readFileSync(args.file);
  const stream = new McapStreamReader({ validateCrcs: true });
  stream.append(bytes);
  const topics = new Map();
  let messages = 0, ends = 0, rec;
  try {
    while ((rec = stream.nextRecord())) {
      if (rec.type === "Channel") topics.set(rec.id, rec.topic);
      if (rec.type !== "Message") continue;
      messages++;
      if (topics.get(rec.channelId) === "/navsafe/episode" &&
          JSON.parse(Buffer.from(rec.data).toString("utf8")).event === "end") {
        ends++;
      }
    }
  } catch (e) {
    check(false, `the stream reader fails: ${e}`);
  }
  check(!stream.done(), "a killed run's file has no footer");
  check(ends >= 1, `at least one finished episode (got ${ends})`);
  if (failures.length) {
    console.error(`FAIL ${args.file}:\n  ` + failures.join("\n  "));
    process.exit(1);
  }
  console.log(`ok ${args.file}: ${messages} messages, ${ends} finished episodes before the cut`);
}

async function main() {
  const args = parseArgs(process.argv);
  if (args.partial) return checkPartial(args);
  const r = args.robot;
  const bytes = fs.readFileSync(args.file);
  const readable = await fileReadable(args.file);
  // The indexed reader: footer, summary (its CRC), chunk and message indexes.
  const reader = await McapIndexedReader.Initialize({ readable });

  // Channels, their encodings and schemas.
  const want = {
    [`/${r}/scan`]: ["cdr", "ros2msg", "sensor_msgs/msg/LaserScan"],
    [`/${r}/odom`]: ["cdr", "ros2msg", "nav_msgs/msg/Odometry"],
    "/tf": ["cdr", "ros2msg", "tf2_msgs/msg/TFMessage"],
    [`/${r}/people`]: ["cdr", "ros2msg", "visualization_msgs/msg/MarkerArray"],
    "/world": ["cdr", "ros2msg", "visualization_msgs/msg/MarkerArray"],
    "/navsafe/record": ["protobuf", "protobuf", "navsafe.record.RecordEntry"],
    "/navsafe/episode": ["json", null, null],
  };
  const byTopic = new Map();
  for (const ch of reader.channelsById.values()) byTopic.set(ch.topic, ch);
  check(byTopic.size === Object.keys(want).length,
        `${Object.keys(want).length} channels (got ${[...byTopic.keys()].join(", ")})`);
  for (const [topic, [enc, schemaEnc, schemaName]] of Object.entries(want)) {
    const ch = byTopic.get(topic);
    if (!check(ch, `channel ${topic} exists`)) continue;
    check(ch.messageEncoding === enc, `${topic}: message encoding ${enc} (got ${ch.messageEncoding})`);
    if (schemaEnc === null) {
      check(ch.schemaId === 0, `${topic}: no schema`);
      continue;
    }
    const schema = reader.schemasById.get(ch.schemaId);
    if (!check(schema, `${topic}: schema ${ch.schemaId} in the summary`)) continue;
    check(schema.encoding === schemaEnc, `${topic}: schema encoding ${schemaEnc} (got ${schema.encoding})`);
    check(schema.name === schemaName, `${topic}: schema ${schemaName} (got ${schema.name})`);
    if (schemaEnc === "ros2msg") {
      check(ch.metadata.has("offered_qos_profiles"), `${topic}: offered_qos_profiles metadata`);
      const defs = checkRos2Schema(schema.name, Buffer.from(schema.data).toString("utf8"));
      if (schema.name === "sensor_msgs/msg/LaserScan") {
        check(defs.has("std_msgs/msg/Header") && defs.has("builtin_interfaces/msg/Time"),
              "LaserScan's schema defines Header and Time");
        check(/^std_msgs\/Header header\n/.test(defs.get(schema.name)),
              "LaserScan's definition starts with its header");
      }
    }
  }

  // Counts: the statistics against every message read (CRCs validated).
  const counts = new Map();
  let scan = null;
  let lastLog = -1n;
  let ordered = true;
  const episodes = [];
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const topic = reader.channelsById.get(m.channelId).topic;
    counts.set(topic, (counts.get(topic) || 0) + 1);
    if (m.logTime < lastLog) ordered = false;
    lastLog = m.logTime;
    if (topic === `/${r}/scan` && counts.get(topic) === 2) scan = m;
    if (topic === "/navsafe/episode") episodes.push(JSON.parse(Buffer.from(m.data).toString("utf8")));
  }
  check(ordered, "messages come in log-time order");
  const stats = reader.statistics;
  if (check(stats, "a Statistics record")) {
    let total = 0;
    for (const [id, n] of stats.channelMessageCounts) {
      const topic = reader.channelsById.get(id).topic;
      check(Number(n) === (counts.get(topic) || 0),
            `${topic}: statistics count ${n} = messages read ${counts.get(topic) || 0}`);
      total += Number(n);
    }
    check(Number(stats.messageCount) === total, `message_count ${stats.messageCount} = ${total}`);
  }
  // Per episode: a begin and an end event; scan, odom, tf, people once per
  // step (the reset state included); the record's header, steps and footer.
  const ends = episodes.filter((e) => e.event === "end");
  check(episodes.filter((e) => e.event === "begin").length === args.episodes,
        `${args.episodes} episode begin events`);
  check(ends.length === args.episodes, `${args.episodes} episode end events (got ${ends.length})`);
  const steps = ends.reduce((s, e) => s + e.steps + 1, 0);
  for (const t of [`/${r}/scan`, `/${r}/odom`, "/tf", `/${r}/people`]) {
    check(counts.get(t) === steps, `${t}: ${steps} messages, one per step (got ${counts.get(t)})`);
  }
  check(counts.get("/world") === args.episodes, `/world: one per episode (got ${counts.get("/world")})`);
  check(counts.get("/navsafe/record") === steps + 2 * args.episodes,
        `/navsafe/record: header, steps, footer (${steps + 2 * args.episodes}, got ${counts.get("/navsafe/record")})`);
  for (const e of ends) {
    check(["success", "collision", "timeout", "error", "aborted"].includes(e.outcome),
          `episode ${e.episode_id}: outcome '${e.outcome}'`);
  }

  // One scan decoded from its CDR bytes.
  if (check(scan, "a second scan to decode")) {
    const s = decodeLaserScan(scan.data);
    check(s.frame_id === `${r}/base_link`, `scan frame_id ${r}/base_link (got '${s.frame_id}')`);
    const stampNs = BigInt(s.sec) * 1000000000n + BigInt(s.nanosec);
    check(stampNs === scan.logTime, `scan stamp ${stampNs} = log time ${scan.logTime}`);
    check(s.ranges.length === args.beams, `scan has ${args.beams} ranges (got ${s.ranges.length})`);
    check(s.intensities.length === 0, "no intensities");
    check(Math.abs(s.angle_increment - (2 * Math.PI) / args.beams) < 1e-6,
          `angle_increment 2π/${args.beams} (got ${s.angle_increment})`);
    check(Math.abs(s.angle_max - (s.angle_min + (args.beams - 1) * s.angle_increment)) < 1e-4,
          "angle_max = angle_min + (n-1)·increment");
    check(s.range_max > 0 && s.scan_time > 0, "range_max and scan_time set");
    // A return lies in [range_min, range_max); no return is +inf (REP 117).
    let inRange = true, hits = 0;
    for (const v of s.ranges) {
      if (v === Infinity) continue;
      if (!(v >= s.range_min && v < s.range_max)) inRange = false;
      hits++;
    }
    check(inRange, "every range in [range_min, range_max) or +inf");
    check(hits > 0, "the scan sees something (walls)");
    check(s.consumed === scan.data.byteLength, `the CDR is consumed whole (${s.consumed} of ${scan.data.byteLength})`);
  }

  // The stream reader (chunk CRCs) over the whole file; then a flipped byte
  // inside a chunk must be caught.
  const stream = new McapStreamReader({ validateCrcs: true });
  stream.append(bytes);
  let n = 0, rec, chunkAt = -1;
  while ((rec = stream.nextRecord())) if (rec.type === "Message") n++;
  check(stream.done(), "the stream reader reaches the footer");
  check(n === Number(stats ? stats.messageCount : n), `stream reader reads every message (${n})`);
  for (const ci of reader.chunkIndexes) { chunkAt = Number(ci.chunkStartOffset); break; }
  if (check(chunkAt > 0, "a chunk index")) {
    const bad = Buffer.from(bytes);
    bad[chunkAt + 1 + 8 + 8 + 8 + 8 + 4 + 4 + 8 + 40] ^= 0x01;  // inside the first chunk's records
    let caught = false;
    try {
      const s2 = new McapStreamReader({ validateCrcs: true });
      s2.append(bad);
      while (s2.nextRecord()) {}
    } catch (e) {
      caught = /CRC/.test(String(e));
    }
    check(caught, "a flipped byte in a chunk fails its CRC");
  }
  await readable.fd.close();

  if (failures.length) {
    console.error(`FAIL ${args.file}:\n  ` + failures.join("\n  "));
    process.exit(1);
  }
  console.log(`ok ${args.file}: ${byTopic.size} channels, ${n} messages, ${args.episodes} episodes, ` +
              `${steps} steps, scan of ${args.beams} beams decoded`);
}

main().catch((e) => {
  console.error("FAIL", e);
  process.exit(1);
});
