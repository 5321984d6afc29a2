// Independent check of a slung run log with the official TypeScript MCAP readers.
//
//   node check.mjs run.mcap
//
// 1. McapIndexedReader (footer, summary, chunk indexes; zstd via @mcap/support): reads every
//    message, checks each JSON-parses (JSON.parse rejects NaN and Infinity) and that log times
//    never decrease within a topic and sequences count 0, 1, 2, ... per channel.
// 2. McapStreamReader: parses every record of the file in order (chunk CRCs checked) and checks
//    that log times never decrease across the whole file.
// Prints one JSON object (counts per topic, ...) and exits 1 with a message on any failure.
import { readFile, open } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";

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

const topics = {};
const nextSequence = new Map();
const lastTime = new Map();
const decoder = new TextDecoder();
for await (const message of reader.readMessages()) {
  const channel = reader.channelsById.get(message.channelId);
  const topic = channel.topic;
  try {
    JSON.parse(decoder.decode(message.data));
  } catch (error) {
    fail(`${topic} message ${message.sequence}: ${error.message}`);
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
  }),
);
