// Independent check of a slung run log (format 3) with the official TypeScript MCAP readers and
// protobufjs, knowing nothing of slung but what the log itself holds.
//
//   node check.mjs run.mcap
//
// 1. McapIndexedReader (footer, summary, chunk indexes; zstd via @mcap/support) reads every
//    message. Each channel's schema must be protobuf, a binary google.protobuf.FileDescriptorSet;
//    protobufjs builds its types from that set alone (no .proto shipped beside this file) and
//    decodes every message as the schema's fully qualified name. Checks: every field on the wire
//    is in the schema with its wire type (protobufjs would skip an unknown one), every
//    google.protobuf.Timestamp in a message equals its log time, publish time = log time, log
//    times never decrease within a topic and sequences count 0, 1, 2, ... per channel.
// 2. McapStreamReader parses every record of the file in order (chunk CRCs checked) and checks
//    that log times never decrease across the whole file.
// Prints one JSON object: counts per topic, ..., `sample`: every number and bool of every /sample
// message as columns named by message path ("load.position.x", "motors.speed_radps[0]",
// "reference.phase" the enum's value name), and `sample_log_time_ns`: their log times
// (strings). JSON.stringify of a double round-trips it exactly; the few it cannot write are
// strings: "-0", "NaN", "Infinity", "-Infinity". int64 fields (only the timestamps' seconds)
// are compared as BigInt, never as doubles.
// Exits 1 with a message on any failure.
import { readFile, open } from "node:fs/promises";
import { createRequire } from "node:module";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";

const require = createRequire(import.meta.url);
const protobuf = require("protobufjs");
require("protobufjs/ext/descriptor"); // adds Root.fromDescriptor
const { FileDescriptorSet } = require("protobufjs/ext/descriptor");

const path = process.argv[2];
if (!path) {
  console.error("usage: node check.mjs FILE.mcap");
  process.exit(2);
}

const fail = (message) => {
  console.error(`check.mjs: ${message}`);
  process.exit(1);
};

const decompressHandlers = await loadDecompressHandlers();
const handle = await open(path, "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle),
  decompressHandlers,
});

// schema id -> protobufjs Type, from the schema's own FileDescriptorSet
const types = new Map();
const typeOf = (channel) => {
  if (types.has(channel.schemaId)) return types.get(channel.schemaId);
  const schema = reader.schemasById.get(channel.schemaId);
  if (!schema) fail(`${channel.topic}: no schema ${channel.schemaId}`);
  if (channel.messageEncoding !== "protobuf" || schema.encoding !== "protobuf") {
    fail(`${channel.topic}: encoding ${channel.messageEncoding} / ${schema.encoding}, not protobuf`);
  }
  let type;
  try {
    const root = protobuf.Root.fromDescriptor(FileDescriptorSet.decode(schema.data));
    type = root.lookupType(schema.name);
  } catch (error) {
    fail(`${channel.topic}: schema ${schema.name}: ${error.message}`);
  }
  types.set(channel.schemaId, type);
  return type;
};

const TIMESTAMP = "google.protobuf.Timestamp";
const fullName = (type) => type.fullName.replace(/^\./, "");
const bigint = (value) => BigInt(value.toString()); // a number, or a protobufjs Long

// protobufjs skips fields its type does not know: walk the wire format, and name the first
// field whose number is not in the schema or whose wire type is not its type's
function unknownField(type, bytes) {
  const reader = protobuf.Reader.create(bytes);
  while (reader.pos < reader.len) {
    const tag = reader.uint32();
    const number = tag >>> 3;
    const wire = tag & 7;
    const field = type.fieldsById[number];
    if (!field) return `field ${number} is not in ${fullName(type)}`;
    const nested = field.resolvedType instanceof protobuf.Type;
    const scalar = field.resolvedType instanceof protobuf.Enum ? 0 : protobuf.types.basic[field.type];
    const expected = nested ? 2 : scalar;
    if (wire !== expected && !(field.repeated && wire === 2 && !nested)) {
      return `${fullName(type)}.${field.name} has wire type ${wire}, not ${expected}`;
    }
    if (nested) {
      const end = reader.uint32() + reader.pos;
      const inner = unknownField(field.resolvedType, bytes.subarray(reader.pos, end));
      if (inner) return inner;
      reader.pos = end;
    } else {
      reader.skipType(wire);
    }
  }
  return null;
}

// every Timestamp anywhere in a decoded message
function* timestamps(type, message) {
  if (fullName(type) === TIMESTAMP) {
    yield bigint(message.seconds ?? 0) * 1_000_000_000n + BigInt(message.nanos ?? 0);
    return;
  }
  for (const field of type.fieldsArray) {
    if (!field.resolvedType || !(field.resolvedType instanceof protobuf.Type)) continue;
    const value = message[field.name];
    if (value == null) continue;
    for (const item of field.repeated ? value : [value]) yield* timestamps(field.resolvedType, item);
  }
}

// (message path, number) of every number and bool of a decoded /sample message; the timestamp,
// compared with the log time, is not a column
function* numbers(type, message, prefix) {
  for (const field of type.fieldsArray) {
    const name = prefix ? `${prefix}.${field.name}` : field.name;
    const value = message[field.name];
    if (field.resolvedType instanceof protobuf.Type) {
      if (fullName(field.resolvedType) === TIMESTAMP) continue;
      if (field.repeated) fail(`${name}: a repeated message in /sample`);
      if (value == null) fail(`${name}: missing`); // slung writes every field of every message
      yield* numbers(field.resolvedType, value, name);
    } else if (field.resolvedType instanceof protobuf.Enum) {
      const label = field.resolvedType.valuesById[value];
      if (label === undefined) fail(`${name}: ${value} is not a value of its enum`);
      yield [name, label];
    } else if (field.repeated) {
      for (let k = 0; k < value.length; k++) yield [`${name}[${k}]`, value[k]];
    } else {
      if (field.long) fail(`${name}: an int64 in /sample`);
      yield [name, value];
    }
  }
}

const exact = (v) => {
  if (typeof v !== "number") return v;
  if (Object.is(v, -0)) return "-0";
  if (!Number.isFinite(v)) return String(v);
  return v;
};

const topics = {};
const nextSequence = new Map();
const lastTime = new Map();
const sample = {};
const sampleLogTimes = [];
let sampleLength = null;
for await (const message of reader.readMessages()) {
  const channel = reader.channelsById.get(message.channelId);
  const topic = channel.topic;
  const where = `${topic} message ${message.sequence}`;
  const type = typeOf(channel);
  let decoded;
  try {
    decoded = type.decode(message.data);
  } catch (error) {
    fail(`${where}: ${error.message}`);
  }
  const unknown = unknownField(type, message.data);
  if (unknown) fail(`${where}: ${unknown}`);
  let stamped = 0;
  for (const t of timestamps(type, decoded)) {
    if (t !== message.logTime) fail(`${where}: timestamp ${t} is not its log time ${message.logTime}`);
    stamped += 1;
  }
  if (message.publishTime !== message.logTime) fail(`${where}: publish time is not log time`);
  if (topic === "/sample") {
    if (stamped !== 1) fail(`${where}: ${stamped} timestamps`);
    sampleLogTimes.push(message.logTime.toString());
    const row = [...numbers(type, decoded, "")];
    if (sampleLength === null) {
      sampleLength = row.length;
      for (const [name] of row) sample[name] = [];
    }
    if (row.length !== sampleLength) fail(`${where}: ${row.length} numbers, the first had ${sampleLength}`);
    for (const [name, value] of row) {
      if (!(name in sample)) fail(`${where}: ${name} is not in the first message`);
      sample[name].push(exact(value));
    }
  }
  const expected = nextSequence.get(topic) ?? 0;
  if (message.sequence !== expected) fail(`${topic}: sequence ${message.sequence}, expected ${expected}`);
  nextSequence.set(topic, expected + 1);
  if (lastTime.has(topic) && message.logTime < lastTime.get(topic)) fail(`${topic}: log time decreases`);
  lastTime.set(topic, message.logTime);
  topics[topic] = (topics[topic] ?? 0) + 1;
}
const metadata = [];
for await (const record of reader.readMetadata()) metadata.push(record.name);
const attachments = [];
for await (const record of reader.readAttachments()) attachments.push(record.name);
await handle.close();

// The whole file, record by record, in file order.
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(new Uint8Array(await readFile(path)));
let streamed = 0;
let previous = -1n;
let sawFooter = false;
for (let record; (record = stream.nextRecord()); ) {
  if (record.type === "Message") {
    if (record.logTime < previous) fail("log time decreases in file order");
    previous = record.logTime;
    streamed += 1;
  } else if (record.type === "Footer") {
    sawFooter = true;
  }
}
if (!stream.done() || !sawFooter) fail("the stream reader did not reach the footer");

const schemas = [...reader.schemasById.values()].map((s) => s.name);
const messages = Object.values(topics).reduce((a, b) => a + b, 0);
if (streamed !== messages) fail(`stream reader saw ${streamed} messages, indexed reader ${messages}`);
const statistics = reader.statistics;
if (statistics && statistics.messageCount !== BigInt(messages)) {
  fail(`statistics say ${statistics.messageCount} messages, read ${messages}`);
}
console.log(
  JSON.stringify({
    topics,
    messages,
    chunks: reader.chunkIndexes.length,
    schemas,
    metadata,
    attachments,
    sample,
    sample_log_time_ns: sampleLogTimes,
  }),
);
