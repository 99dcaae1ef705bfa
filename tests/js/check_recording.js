#!/usr/bin/env node
// Independent check of a dofc testbed recording with the official MCAP TypeScript library
// (@mcap/core, decompression from @mcap/support) and protobufjs decoding from the file's own
// FileDescriptorSet: nothing here shares code with dofc's C++ reader.
//
//   node check_recording.js RUN_DIR            complete file: indexed (summary) and stream reads;
//                                              schemas, counts and values vs the nodes' outputs
//   node check_recording.js --truncated FILE   a crashed recorder's file: stream read up to the
//                                              last complete chunk; consecutive plant steps
// Exit 0 when every check passes; 1 with one line per failed check; 2 when the npm packages are
// missing (run `npm ci` in tests/js; deploy/install-deps does).
"use strict";

let mcap, support, nodejs, protobuf, descriptor;
try {
  mcap = require("@mcap/core");
  support = require("@mcap/support");
  nodejs = require("@mcap/nodejs");
  protobuf = require("protobufjs");
  descriptor = require("protobufjs/ext/descriptor");
} catch (e) {
  console.error(`check_recording: FAIL: npm packages missing (${e.message.split("\n")[0]}); ` +
                `run 'npm ci' in ${__dirname} (deploy/install-deps does it)`);
  process.exit(2);
}
const fs = require("fs");
const path = require("path");

const failures = [];
function check(ok, what) {
  if (!ok) failures.push(what);
  return ok;
}

const kTypes = {
  "dofc/sensor": "dofc.recording.SensorSample",
  "dofc/measurement": "dofc.recording.Measurement",
  "dofc/command": "dofc.recording.Command",
  "dofc/gain": "dofc.recording.GainRow",
  "dofc/status": "dofc.recording.NodeStatus",
  "dofc/plant_state": "dofc.recording.PlantState",
};

// One protobufjs type per schema, built from the schema's own FileDescriptorSet.
function makeDecoders(schemasById, channelsById) {
  const decoders = new Map();
  for (const [id, ch] of channelsById) {
    const schema = schemasById.get(ch.schemaId);
    check(ch.messageEncoding === "protobuf", `${ch.topic}: message encoding ${ch.messageEncoding}`);
    check(schema && schema.encoding === "protobuf", `${ch.topic}: schema encoding not protobuf`);
    check(schema && schema.name === kTypes[ch.topic],
          `${ch.topic}: schema ${schema && schema.name}, expected ${kTypes[ch.topic]}`);
    const set = descriptor.FileDescriptorSet.decode(schema.data);
    const root = protobuf.Root.fromDescriptor(set);
    const type = root.lookupType(schema.name);
    decoders.set(id, {topic: ch.topic, decode: (data) => type.toObject(type.decode(data), {
      longs: String, enums: String, defaults: true, arrays: true})});
  }
  return decoders;
}

function readCsv(file) {
  const lines = fs.readFileSync(file, "utf8").trim().split("\n");
  const header = lines[0].split(",");
  return {header, rows: lines.slice(1).map((l) => l.split(",").map(Number))};
}

async function readIndexed(file) {
  const handle = await fs.promises.open(file, "r");
  try {
    const reader = await mcap.McapIndexedReader.Initialize({
      readable: new nodejs.FileHandleReadable(handle),
      decompressHandlers: await support.loadDecompressHandlers(),
    });
    const messages = [];
    for await (const m of reader.readMessages()) messages.push(m);
    return {reader, messages};
  } finally {
    await handle.close();
  }
}

async function readStream(file) {
  const reader = new mcap.McapStreamReader({
    decompressHandlers: await support.loadDecompressHandlers(), validateCrcs: true});
  reader.append(fs.readFileSync(file));
  const schemas = new Map(), channels = new Map(), messages = [];
  for (let r; (r = reader.nextRecord()) !== undefined;) {
    if (r.type === "Schema") schemas.set(r.id, r);
    if (r.type === "Channel") channels.set(r.id, r);
    if (r.type === "Message") messages.push(r);
  }
  return {schemas, channels, messages, done: reader.done()};
}

function byTopic(messages, decoders) {
  const out = {};
  for (const t of Object.keys(kTypes)) out[t] = [];
  for (const m of messages) {
    const d = decoders.get(m.channelId);
    out[d.topic].push({msg: d.decode(m.data), logTime: m.logTime, publishTime: m.publishTime});
  }
  return out;
}

async function checkComplete(dir) {
  const file = path.join(dir, "recording.mcap");
  const {reader, messages} = await readIndexed(file);
  const decoders = makeDecoders(reader.schemasById, reader.channelsById);
  check(reader.channelsById.size === 6, `${reader.channelsById.size} channels, expected 6`);
  const stats = reader.statistics;
  check(stats && Number(stats.messageCount) === messages.length,
        `statistics say ${stats && stats.messageCount} messages, read ${messages.length}`);
  // The linear (stream) read agrees with the indexed one.
  const stream = await readStream(file);
  check(stream.done, "stream reader did not reach the end magic");
  check(stream.messages.length === messages.length,
        `stream read ${stream.messages.length} messages, indexed ${messages.length}`);

  const t = byTopic(messages, decoders);
  const plant = JSON.parse(fs.readFileSync(path.join(dir, "plant.json"), "utf8"));
  const report = JSON.parse(fs.readFileSync(path.join(dir, "report.json"), "utf8"));
  const stations = report.stations;
  const n = stations.length, steps = plant.steps;
  let commands = 0;
  for (const s of stations) {
    commands += JSON.parse(fs.readFileSync(path.join(dir, `sa-${s}.json`), "utf8")).commands;
  }
  const want = {"dofc/sensor": n * steps, "dofc/measurement": n * steps,
                "dofc/command": commands, "dofc/plant_state": steps + 1, "dofc/gain": n};
  for (const [topic, count] of Object.entries(want)) {
    check(t[topic].length === count, `${topic}: ${t[topic].length} messages, published ${count}`);
  }
  check(commands === n * steps, `pairs published ${commands} commands, expected ${n * steps}`);
  // Values: plant_state and commands against trajectory.csv, field for field, bit for bit.
  const traj = readCsv(path.join(dir, "trajectory.csv"));
  const col = (name) => traj.header.indexOf(name);
  const modes = traj.header.filter((h) => /^x\d+_m_sqrt_kg$/.test(h)).length;
  check(traj.rows.length === steps + 1, `trajectory has ${traj.rows.length} rows`);
  let compared = 0;
  for (const {msg} of t["dofc/plant_state"]) {
    const k = Number(msg.step);
    const row = traj.rows[k];
    if (!check(row !== undefined, `plant_state step ${k} not in trajectory.csv`)) continue;
    check(
        msg.energy === row[col('energy_J')],
        `plant_state ${k}: energy ${msg.energy} vs ${row[col('energy_J')]}`);
    check(msg.time_s === row[col("time_s")], `plant_state ${k}: time_s`);
    check(msg.modal_displacement.length === modes, `plant_state ${k}: ${msg.modal_displacement.length} modes`);
    for (let i = 0; i < modes; ++i) {
      check(
          msg.modal_displacement[i] === row[col(`x${i + 1}_m_sqrt_kg`)],
          `plant_state ${k}: x${i + 1}`);
      check(
          msg.modal_velocity[i] === row[col(`v${i + 1}_m_sqrt_kg_per_s`)],
          `plant_state ${k}: v${i + 1}`);
    }
    for (let i = 0; i < n; ++i)
      check(msg.force[i] === row[col(`u${i + 1}_N`)], `plant_state ${k}: u${i + 1}`);
    ++compared;
  }
  for (const {msg} of t["dofc/command"]) {
    const i = stations.indexOf(msg.station);
    const row = traj.rows[Number(msg.step)];
    if (!check(i >= 0 && row !== undefined, `command of station ${msg.station} step ${msg.step}`)) continue;
    check(
        msg.force === row[col(`u${i + 1}_N`)],
        `command station ${msg.station} step ${msg.step}: force ${msg.force} vs applied ${
            row[col(`u${i + 1}_N`)]}`);
    ++compared;
  }
  // Every station's sensor steps 0..steps-1, each once.
  for (const s of stations) {
    const got = t["dofc/sensor"].filter((x) => x.msg.station === s).map((x) => Number(x.msg.step));
    check(got.length === steps && got.every((k, j) => k === j), `sensor of station ${s}: steps not 0..${steps - 1}`);
  }
  // Time: receive time >= source time on one host and clock; the file starts at the run's time.
  const runStartMs = fs.statSync(path.join(dir, "run.json")).mtimeMs;
  const startMs = Number(stats.messageStartTime / 1000000n);
  check(Math.abs(startMs - runStartMs) < 120000,
        `file starts at ${new Date(startMs).toISOString()}, run.json written ${new Date(runStartMs).toISOString()}`);
  let badTimes = 0;
  for (const m of messages) if (m.logTime < m.publishTime || m.logTime - m.publishTime > 10000000000n) ++badTimes;
  check(badTimes === 0, `${badTimes} messages with log_time < publish_time or > 10 s after it`);
  // The plant's last status says DONE.
  const plantDone = t["dofc/status"].some((x) => x.msg.name === "plant" && x.msg.state === "NODE_DONE");
  check(plantDone, "no NODE_DONE status of the plant in the recording");
  // The plant's loop statuses carry its live figures, typed (NodeStatus.progress).
  const live = t["dofc/status"].filter(
      (x) => x.msg.name === "plant" && x.msg.progress && Number(x.msg.progress.steps) > 0);
  check(live.length > 0, "no plant status with progress (NodeStatus.progress.steps > 0)");
  for (const {msg} of live) {
    const p = msg.progress;
    check(Number(p.steps) === steps, `plant status step ${msg.step}: progress.steps ${p.steps}, expected ${steps}`);
    check(Number.isFinite(p.energy) && p.energy > 0, `plant status step ${msg.step}: progress.energy ${p.energy}`);
    check(Number(p.late) + Number(p.missing) <= n * (Number(msg.step) + 1),
          `plant status step ${msg.step}: late ${p.late} + missing ${p.missing} above n (k + 1)`);
  }
  return {file, messages: messages.length, chunks: reader.chunkIndexes.length, compared,
          counts: Object.fromEntries(Object.entries(t).map(([k, v]) => [k, v.length]))};
}

async function checkTruncated(file) {
  const s = await readStream(file);
  check(!s.done, "expected a truncated file, but the stream reader found the end");
  const decoders = makeDecoders(s.schemas, s.channels);
  const t = byTopic(s.messages, decoders);
  const steps = t["dofc/plant_state"].map((x) => Number(x.msg.step));
  check(steps.length > 0, "no plant_state message readable from the truncated file");
  check(steps.every((k, j) => k === j), "plant_state steps in the readable part are not 0, 1, 2, …");
  return {file, messages: s.messages.length, plant_steps: steps.length,
          counts: Object.fromEntries(Object.entries(t).map(([k, v]) => [k, v.length]))};
}

(async () => {
  const args = process.argv.slice(2);
  let result;
  try {
    result = args[0] === "--truncated" ? await checkTruncated(args[1]) : await checkComplete(args[0]);
  } catch (e) {
    failures.push(`exception: ${e.stack || e}`);
  }
  if (failures.length > 0) {
    for (const f of failures.slice(0, 50)) console.error(`check_recording: FAIL: ${f}`);
    console.error(`check_recording: ${failures.length} failed checks`);
    process.exit(1);
  }
  console.log(JSON.stringify(result));
})();
