#!/usr/bin/env node
// MCAP reader conformance: a corpus written by the reference TypeScript library (@mcap/core,
// pinned in package-lock.json) covering the spec's optional features, each file read back by
// the reference stream reader (what it "sees" is written beside the file as <name>.expected.json)
// and by `dofc bag info --json` and `dofc bag export --json`, which must agree with it.
//
//   node conformance.js --dofc PATH/TO/dofc --out DIR [--keep]
//
// Features (as in the spec's conformance corpus): unchunked / chunked (uncompressed, zstd),
// message indexes, chunk indexes, statistics, summary offsets, repeated schemas, repeated
// channels, attachment and metadata indexes, record padding, records of an unknown opcode,
// messages outside and inside chunks in one file; inputs: no messages, one message, ten
// messages on several channels, a schemaless channel, one attachment, one metadata record, a
// foreign (ros2msg/cdr) channel. Exit 0 when every file agrees; 1 with one line per
// disagreement; 2 for bad arguments or missing npm packages (run `npm ci` in tests/js).
"use strict";

let mcap, support, protobuf, zstd;
try {
  mcap = require("@mcap/core");
  support = require("@mcap/support");
  protobuf = require("protobufjs");
  zstd = require("@foxglove/wasm-zstd");
} catch (e) {
  console.error(`conformance: FAIL: npm packages missing (${e.message.split("\n")[0]}); ` +
                `run 'npm ci' in ${__dirname} (deploy/install-deps does it)`);
  process.exit(2);
}
const fs = require("fs");
const path = require("path");
const {execFileSync} = require("child_process");

function usage(why) {
  console.error(`conformance: ${why}\nusage: node conformance.js --dofc PATH --out DIR`);
  process.exit(2);
}
const args = process.argv.slice(2);
const opt = {};
for (let i = 0; i < args.length; ++i) {
  if (args[i] === "--dofc" || args[i] === "--out") opt[args[i].slice(2)] = args[++i];
  else if (args[i] === "--keep") opt.keep = true;
  else usage(`unknown argument '${args[i]}'`);
}
if (!opt.dofc || !opt.out) usage("--dofc and --out are required");
if (!fs.existsSync(opt.dofc)) usage(`--dofc ${opt.dofc}: no such file`);

// The protobuf type of the decodable channels, as a FileDescriptorSet built by protobufjs.
const root = protobuf.Root.fromJSON({nested: {conformance: {nested: {Sample: {fields: {
  n: {type: "int64", id: 1}, x: {type: "double", id: 2}, s: {type: "string", id: 3},
  v: {rule: "repeated", type: "double", id: 4}}}}}}});
const Sample = root.lookupType("conformance.Sample");
const sampleSchema = {name: "conformance.Sample", encoding: "protobuf",
                      data: require("protobufjs/ext/descriptor").FileDescriptorSet
                                .encode(root.toDescriptor("proto3")).finish()};
const kT0 = 1700000000123456789n;  // log times near today's: beyond 2^53, compared exactly

function sample(i) {
  return Sample.encode(Sample.create({n: i * 1000 + 7, x: i / 8 - 0.5, s: `m${i}`,
                                      v: Array.from({length: i % 3}, (_, k) => k + i / 4)})).finish();
}

// Inputs: what a file holds. Each returns a list of writer operations.
const inputs = {
  no_messages: () => [],
  one_message: () => [
    {schema: "pb", channel: "a", topic: "/conf/a", encoding: "protobuf"},
    {message: "a", i: 0}],
  ten_messages: () => {
    const ops = [{schema: "pb", channel: "a", topic: "/conf/a", encoding: "protobuf"},
                 {channel: "b", topic: "/conf/b", encoding: "protobuf", schemaRef: "pb"},
                 {channel: "j", topic: "/conf/json", encoding: "json", schemaless: true}];
    for (let i = 0; i < 10; ++i) ops.push({message: ["a", "b", "j"][i % 3], i});
    return ops;
  },
  schemaless: () => [
    {channel: "j", topic: "/conf/json", encoding: "json", schemaless: true},
    {message: "j", i: 0}, {message: "j", i: 1}, {message: "j", i: 2}],
  attachment: () => [
    {schema: "pb", channel: "a", topic: "/conf/a", encoding: "protobuf"},
    {message: "a", i: 3},
    {attachment: {name: "calibration.txt", mediaType: "text/plain", data: "k = 10 N/m\n"}}],
  metadata: () => [
    {schema: "pb", channel: "a", topic: "/conf/a", encoding: "protobuf"},
    {message: "a", i: 4},
    {metadata: {name: "run", metadata: new Map([["scenario", "ex21"], ["rate_hz", "100"]])}}],
  foreign: () => [
    {schema: "ros", channel: "r", topic: "/rosout", encoding: "cdr"},
    {message: "r", i: 0}, {message: "r", i: 1}, {message: "r", i: 2}, {message: "r", i: 3}],
};
const schemas = {
  pb: sampleSchema,
  ros: {name: "rcl_interfaces/msg/Log", encoding: "ros2msg",
        data: new TextEncoder().encode("int32 level\nstring msg\n")},
};
function payload(op, channel) {
  if (channel.encoding === "protobuf") return sample(op.i);
  if (channel.encoding === "json") return new TextEncoder().encode(JSON.stringify({i: op.i}));
  return new Uint8Array([0, 1, 0, 0, op.i, 0, 0, 0]);  // CDR-ish bytes: not decoded by anyone
}

// Layouts of the data section and summary variants (McapWriter options).
const layouts = {
  unchunked: {useChunks: false, useMessageIndex: false, useChunkIndex: false},
  chunked: {useChunks: true, useMessageIndex: false, useChunkIndex: false},
  chunked_mx: {useChunks: true, useMessageIndex: true, useChunkIndex: false, zstd: true},
  chunked_chx: {useChunks: true, useMessageIndex: false, useChunkIndex: true},
  chunked_mx_chx: {useChunks: true, useMessageIndex: true, useChunkIndex: true, zstd: true},
};
const all = {useStatistics: true, useSummaryOffsets: true, repeatSchemas: true,
             repeatChannels: true, useAttachmentIndex: true, useMetadataIndex: true};
const none = Object.fromEntries(Object.keys(all).map((k) => [k, false]));
const summaries = {
  no_summary: none,
  st: {...none, useStatistics: true},
  st_rch: {...none, useStatistics: true, repeatChannels: true},
  st_rsh_rch: {...none, useStatistics: true, repeatSchemas: true, repeatChannels: true},
  rsh_rch: {...none, repeatSchemas: true, repeatChannels: true},
  ax_mdx_sumoff: {...none, useAttachmentIndex: true, useMetadataIndex: true,
                  useSummaryOffsets: true},
  all_but_st: {...all, useStatistics: false},
  all: all,
};

class Sink {
  constructor() { this.chunks = []; this.size = 0n; }
  position() { return this.size; }
  async write(b) { this.chunks.push(Buffer.from(b)); this.size += BigInt(b.byteLength); }
  bytes() { return Buffer.concat(this.chunks); }
}

async function writeWithLibrary(ops, layout, summary) {
  const sink = new Sink();
  const w = new mcap.McapWriter({
    writable: sink, ...layout, ...summary, chunkSize: 64,  // several chunks for ten messages
    compressChunk: layout.zstd ? (d) => ({compression: "zstd", compressedData: zstd.compress(d)})
                               : undefined});
  await w.start({profile: "", library: "conformance @mcap/core"});
  const schemaIds = {};
  const channels = {};
  for (const op of ops) {
    if (op.schema && !(op.schema in schemaIds)) {
      schemaIds[op.schema] = await w.registerSchema(schemas[op.schema]);
    }
    if (op.channel) {
      const schemaId = op.schemaless ? 0 : schemaIds[op.schema || op.schemaRef];
      const id = await w.registerChannel({topic: op.topic, messageEncoding: op.encoding, schemaId,
                                          metadata: new Map([["origin", "conformance"]])});
      channels[op.channel] = {id, encoding: op.encoding};
    }
    if (op.message) {
      const ch = channels[op.message];
      await w.addMessage({channelId: ch.id, sequence: op.i, logTime: kT0 + BigInt(op.i) * 10000000n,
                          publishTime: kT0 + BigInt(op.i) * 10000000n - 1000n,
                          data: payload(op, ch)});
    }
    if (op.attachment) {
      await w.addAttachment({...op.attachment, logTime: kT0, createTime: kT0 - 5n,
                             data: new TextEncoder().encode(op.attachment.data)});
    }
    if (op.metadata) await w.addMetadata(op.metadata);
  }
  await w.end();
  return sink.bytes();
}

// A file assembled record by record with McapRecordBuilder: padded records, a record of a
// private opcode, messages outside and inside a chunk, no summary.
function writeByHand(ops, {pad, mixed}) {
  const b = new mcap.McapRecordBuilder({padRecords: pad});
  b.writeMagic();
  b.writeHeader({profile: "", library: "conformance by hand"});
  const chunk = new mcap.McapRecordBuilder({padRecords: pad});
  const schemaIds = {};
  const channels = {};
  let n = 0;
  let chunkStart = null;
  let chunkEnd = 0n;
  for (const op of ops) {
    if (op.schema && !(op.schema in schemaIds)) {
      schemaIds[op.schema] = Object.keys(schemaIds).length + 1;
      b.writeSchema({id: schemaIds[op.schema], ...schemas[op.schema]});
    }
    if (op.channel) {
      const id = Object.keys(channels).length;
      channels[op.channel] = {id, encoding: op.encoding};
      b.writeChannel({id, schemaId: op.schemaless ? 0 : schemaIds[op.schema || op.schemaRef],
                      topic: op.topic, messageEncoding: op.encoding,
                      metadata: new Map([["origin", "conformance"]])});
    }
    if (op.message) {
      const ch = channels[op.message];
      const m = {channelId: ch.id, sequence: op.i, logTime: kT0 + BigInt(op.i) * 10000000n,
                 publishTime: kT0 + BigInt(op.i) * 10000000n - 1000n, data: payload(op, ch)};
      if (mixed && n++ % 2 === 1) {
        chunk.writeMessage(m);
        if (chunkStart === null) chunkStart = m.logTime;
        chunkEnd = m.logTime;
      } else {
        b.writeMessage(m);
      }
    }
    if (op.attachment) {
      b.writeAttachment({...op.attachment, logTime: kT0, createTime: kT0 - 5n,
                         data: new TextEncoder().encode(op.attachment.data)});
    }
    if (op.metadata) b.writeMetadata(op.metadata);
  }
  // A record of a private opcode (0x80): readers must skip it.
  const unknown = Buffer.alloc(9 + 5);
  unknown[0] = 0x80;
  unknown.writeBigUInt64LE(5n, 1);
  unknown.write("skip!", 9);
  if (chunk.length > 0) {
    const records = chunk.buffer;
    b.writeChunk({messageStartTime: chunkStart, messageEndTime: chunkEnd,
                  uncompressedSize: BigInt(records.byteLength), uncompressedCrc: 0,
                  compression: "", records});
  }
  const head = Buffer.from(b.buffer);
  const tail = new mcap.McapRecordBuilder({padRecords: pad});
  tail.writeDataEnd({dataSectionCrc: 0});
  tail.writeFooter({summaryStart: 0n, summaryOffsetStart: 0n, summaryCrc: 0});
  tail.writeMagic();
  return Buffer.concat([head, unknown, Buffer.from(tail.buffer)]);
}

// What the reference stream reader sees in a file.
function referenceView(bytes, decompressHandlers) {
  const r = new mcap.McapStreamReader({decompressHandlers, validateCrcs: true});
  r.append(bytes);
  const view = {schemas: {}, channels: {}, messages: [], attachments: [], metadata: [],
                records: {}};
  for (let rec; (rec = r.nextRecord());) {
    view.records[rec.type] = (view.records[rec.type] || 0) + 1;
    if (rec.type === "Schema") view.schemas[rec.id] = {name: rec.name, encoding: rec.encoding};
    if (rec.type === "Channel") {
      view.channels[rec.id] = {topic: rec.topic, messageEncoding: rec.messageEncoding,
                               schemaId: rec.schemaId};
    }
    if (rec.type === "Message") {
      view.messages.push({channelId: rec.channelId, sequence: rec.sequence,
                          logTime: rec.logTime.toString(), publishTime: rec.publishTime.toString(),
                          data: Buffer.from(rec.data)});
    }
    if (rec.type === "Attachment") {
      view.attachments.push({name: rec.name, mediaType: rec.mediaType, bytes: rec.data.byteLength,
                             logTime: rec.logTime.toString()});
    }
    if (rec.type === "Metadata") {
      view.metadata.push({name: rec.name, metadata: Object.fromEntries(rec.metadata)});
    }
  }
  if (!r.done()) throw new Error("the reference reader did not reach the footer");
  return view;
}

// JSON with every integer of 16+ digits kept as a string (log times exceed 2^53).
function parseJsonExact(text) {
  return JSON.parse(text.replace(/([:\[,]\s*)(-?\d{16,})(?=\s*[,\]}])/g, '$1"$2"'));
}

function dofc(argv) {
  try {
    return {code: 0, out: execFileSync(opt.dofc, argv, {encoding: "utf8", stdio: "pipe",
                                                        timeout: 30000})};
  } catch (e) {
    return {code: e.status === null ? -1 : e.status, out: `${e.stdout}`, err: `${e.stderr}`};
  }
}

const failures = [];
function check(ok, what) {
  if (!ok) failures.push(what);
  return ok;
}

function compare(name, file, view) {
  const info = dofc(["bag", "info", file, "--json"]);
  if (!check(info.code === 0, `${name}: bag info exit ${info.code}: ${info.err}`)) return;
  const j = parseJsonExact(info.out);
  check(Number(j.messages) === view.messages.length,
        `${name}: bag info messages ${j.messages}, reference ${view.messages.length}`);
  check(j.complete === true && j.truncated === false, `${name}: bag info says incomplete`);
  const counts = {};
  for (const m of view.messages) counts[m.channelId] = (counts[m.channelId] || 0) + 1;
  const refChannels = Object.entries(view.channels).map(([id, c]) => ({
    id: Number(id), topic: c.topic, message_encoding: c.messageEncoding,
    schema: c.schemaId === 0 ? "" : view.schemas[c.schemaId].name,
    schema_encoding: c.schemaId === 0 ? "" : view.schemas[c.schemaId].encoding,
    messages: counts[id] || 0}));
  const got = j.channels.map((c) => ({id: c.id, topic: c.topic,
                                      message_encoding: c.message_encoding, schema: c.schema,
                                      schema_encoding: c.schema_encoding,
                                      messages: Number(c.messages)}));
  check(JSON.stringify(got) === JSON.stringify(refChannels),
        `${name}: channels ${JSON.stringify(got)}, reference ${JSON.stringify(refChannels)}`);
  const refSchemas = Object.entries(view.schemas).map(([id, s]) => ({id: Number(id), ...s}));
  const gotSchemas = j.schemas.map((s) => ({id: s.id, name: s.name, encoding: s.encoding}));
  check(JSON.stringify(gotSchemas) === JSON.stringify(refSchemas),
        `${name}: schemas ${JSON.stringify(gotSchemas)}, reference ${JSON.stringify(refSchemas)}`);
  const gotAtt = j.attachments.map((a) => ({name: a.name, mediaType: a.media_type,
                                            bytes: Number(a.bytes), logTime: `${a.log_time_ns}`}));
  check(JSON.stringify(gotAtt) === JSON.stringify(view.attachments),
        `${name}: attachments ${JSON.stringify(gotAtt)}, reference ` +
        JSON.stringify(view.attachments));
  const sorted = (list) => list.map((m) => ({
    name: m.name, metadata: Object.fromEntries(Object.entries(m.metadata).sort())}));
  const gotMeta = JSON.stringify(sorted(j.metadata));
  const refMeta = JSON.stringify(sorted(view.metadata));
  check(gotMeta === refMeta, `${name}: metadata ${gotMeta}, reference ${refMeta}`);
  if (view.messages.length > 0) {
    const first = view.messages.reduce((a, m) => (BigInt(m.logTime) < BigInt(a) ? m.logTime : a),
                                       view.messages[0].logTime);
    check(`${j.start_time_ns}` === first, `${name}: start_time_ns ${j.start_time_ns}, ` +
          `reference ${first}`);
  }
  // bag export of every channel: protobuf rows equal the reference decode; others refused.
  for (const c of refChannels) {
    const ex = dofc(["bag", "export", file, "--topic", c.topic, "--json"]);
    const ref = view.messages.filter((m) => m.channelId === c.id);
    if (c.message_encoding !== "protobuf") {
      check(ex.code === 2 && /does not decode/.test(ex.err),
            `${name}: export ${c.topic} (${c.message_encoding}): exit ${ex.code}, expected 2 ` +
            `saying it does not decode: ${ex.err}`);
      continue;
    }
    if (!check(ex.code === 0, `${name}: export ${c.topic}: exit ${ex.code}: ${ex.err}`)) continue;
    const rows = parseJsonExact(ex.out);
    if (!check(rows.length === ref.length,
               `${name}: export ${c.topic}: ${rows.length} rows, reference ${ref.length}`)) {
      continue;
    }
    rows.forEach((row, k) => {
      const m = Sample.toObject(Sample.decode(ref[k].data), {longs: String, defaults: true,
                                                             arrays: true});
      const same = `${row.log_time_ns}` === ref[k].logTime &&
                   `${row.publish_time_ns}` === ref[k].publishTime && `${row.n}` === m.n &&
                   row.x === m.x && row.s === m.s && JSON.stringify(row.v) === JSON.stringify(m.v);
      check(same, `${name}: export ${c.topic} row ${k}: ${JSON.stringify(row)}, reference ` +
            `${JSON.stringify({...m, logTime: ref[k].logTime})}`);
    });
  }
}

(async () => {
  await zstd.isLoaded;
  const decompressHandlers = await support.loadDecompressHandlers();
  fs.mkdirSync(opt.out, {recursive: true});
  const files = [];
  // Every layout x summary variant for the inputs with messages on several channels; the
  // others over the extremes (unchunked / fully indexed chunks x none / statistics only / all
  // but statistics / all), which keeps the run short (each file costs two or three dofc runs).
  const full = new Set(["one_message", "ten_messages"]);
  const fewLayouts = new Set(["unchunked", "chunked_mx_chx"]);
  const fewSummaries = new Set(["no_summary", "st", "all_but_st", "all"]);
  for (const [inputName, input] of Object.entries(inputs)) {
    for (const [layoutName, layout] of Object.entries(layouts)) {
      if (!full.has(inputName) && !fewLayouts.has(layoutName)) continue;
      for (const [summaryName, summary] of Object.entries(summaries)) {
        if (!full.has(inputName) && !fewSummaries.has(summaryName)) continue;
        files.push({name: `${inputName}-${layoutName}-${summaryName}`,
                    bytes: await writeWithLibrary(input(), layout, summary)});
      }
    }
    for (const [variant, how] of Object.entries({padded: {pad: true, mixed: false},
                                                 mixed: {pad: false, mixed: true},
                                                 padded_mixed: {pad: true, mixed: true}})) {
      files.push({name: `${inputName}-byhand-${variant}`, bytes: writeByHand(input(), how)});
    }
  }
  for (const f of files) {
    const file = path.join(opt.out, `${f.name}.mcap`);
    fs.writeFileSync(file, f.bytes);
    const view = referenceView(f.bytes, decompressHandlers);
    const {messages, ...rest} = view;
    fs.writeFileSync(path.join(opt.out, `${f.name}.expected.json`), JSON.stringify({
      ...rest, messages: messages.map(({data, ...m}) => ({...m, bytes: data.length}))}, null, 1));
    compare(f.name, file, view);
  }
  for (const f of failures) console.log(`FAIL: ${f}`);
  console.log(JSON.stringify({files: files.length, failures: failures.length}));
  if (failures.length === 0 && !opt.keep) fs.rmSync(opt.out, {recursive: true, force: true});
  process.exit(failures.length === 0 ? 0 : 1);
})().catch((e) => {
  console.error(`conformance: FAIL: ${e.stack}`);
  process.exit(1);
});
