// Independent reader for the log tests: reads MCAP files with the TypeScript libraries
// (@mcap/core stream and indexed readers, @mcap/support for zstd/lz4, @foxglove/rosmsg and
// @foxglove/rosmsg2-serialization for CDR), decodes every message, and prints per-topic
// counts, the Statistics record and the first and last decoded message of each topic as JSON.
//   node check.js FILE.mcap [...]
"use strict";
const fs = require("fs");
const { McapStreamReader, McapIndexedReader } = require("@mcap/core");
const { loadDecompressHandlers } = require("@mcap/support");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");

function decoderFor(schema, channel) {
  if (channel.messageEncoding === "cdr" && schema && schema.encoding === "ros2msg") {
    const defs = parse(new TextDecoder().decode(schema.data), { ros2: true });
    const reader = new MessageReader(defs);
    return (data) => reader.readMessage(data);
  }
  if (channel.messageEncoding === "json") {
    return (data) => JSON.parse(new TextDecoder().decode(data));
  }
  throw new Error(`cannot decode ${channel.topic} (${channel.messageEncoding})`);
}

const plain = (_k, v) => (typeof v === "bigint" ? Number(v) : ArrayBuffer.isView(v) ? Array.from(v) : v);

async function check(path, handlers) {
  const buf = fs.readFileSync(path);
  // 1. stream reader: every record in file order, CRCs validated
  const stream = new McapStreamReader({ decompressHandlers: handlers, validateCrcs: true });
  stream.append(new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength));
  const schemas = new Map(), channels = new Map(), decoders = new Map();
  const counts = {}, first = {}, last = {};
  let statistics = null, header = null, metadata = [];
  for (let rec; (rec = stream.nextRecord()); ) {
    if (rec.type === "Header") header = { profile: rec.profile, library: rec.library };
    else if (rec.type === "Schema") schemas.set(rec.id, rec);
    else if (rec.type === "Channel") channels.set(rec.id, rec);
    else if (rec.type === "Statistics") statistics = rec;
    else if (rec.type === "Metadata") metadata.push(rec.name);
    else if (rec.type === "Message") {
      const ch = channels.get(rec.channelId);
      if (!decoders.has(ch.id)) decoders.set(ch.id, decoderFor(schemas.get(ch.schemaId), ch));
      const msg = decoders.get(ch.id)(rec.data);
      counts[ch.topic] = (counts[ch.topic] || 0) + 1;
      if (!(ch.topic in first)) first[ch.topic] = msg;
      last[ch.topic] = msg;
    }
  }
  if (!stream.done()) throw new Error("stream reader did not reach the end of the file");
  const stats = {};
  if (statistics) {
    for (const [id, n] of statistics.channelMessageCounts) stats[channels.get(id).topic] = Number(n);
  }
  // 2. indexed reader: summary, chunk and message indexes
  const readable = {
    size: async () => BigInt(buf.byteLength),
    read: async (offset, size) => new Uint8Array(buf.buffer, buf.byteOffset + Number(offset), Number(size)),
  };
  const indexed = await McapIndexedReader.Initialize({ readable, decompressHandlers: handlers });
  const indexedCounts = {};
  let lastTime = -1n, ordered = true;
  for await (const m of indexed.readMessages()) {
    const topic = indexed.channelsById.get(m.channelId).topic;
    indexedCounts[topic] = (indexedCounts[topic] || 0) + 1;
    if (m.logTime < lastTime) ordered = false;
    lastTime = m.logTime;
  }
  return { path, header, counts, statistics: stats, indexedCounts, indexedOrdered: ordered, metadata, first, last };
}

(async () => {
  const handlers = await loadDecompressHandlers();
  const out = [];
  for (const p of process.argv.slice(2)) out.push(await check(p, handlers));
  process.stdout.write(JSON.stringify(out, plain));
})().catch((e) => {
  process.stderr.write(String(e && e.stack ? e.stack : e) + "\n");
  process.exit(1);
});
