// Reads an MCAP file with the independent @mcap/core reader (indexed reader:
// summary, chunk indexes, message indexes; stream reader: every record with
// CRC validation) and prints one JSON object per line:
//   {"schema": id, "name", "encoding", "data_hex"}
//   {"channel": id, "topic", "schema_id", "message_encoding", "metadata"}
//   {"message": n, "topic", "channel_id", "sequence", "log_time", "publish_time", "data_hex"}
//   {"summary": {"messages", "stream_messages", "chunks", "statistics_messages", "complete"}}
// Exit status 1 (with the error on stderr) if either reader rejects the file.
// Usage: NODE_PATH=.deps/npm/node_modules node mcap_dump.js FILE
"use strict";
const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");

async function main() {
  const path = process.argv[2];
  const bytes = fs.readFileSync(path);
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) =>
      new Uint8Array(bytes.buffer, bytes.byteOffset + Number(offset), Number(size)),
  };
  const reader = await McapIndexedReader.Initialize({ readable });
  const out = [];
  for (const [id, s] of reader.schemasById) {
    out.push({ schema: id, name: s.name, encoding: s.encoding,
               data_hex: Buffer.from(s.data).toString("hex") });
  }
  for (const [id, c] of reader.channelsById) {
    out.push({ channel: id, topic: c.topic, schema_id: c.schemaId,
               message_encoding: c.messageEncoding, metadata: Object.fromEntries(c.metadata) });
  }
  let n = 0;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    out.push({ message: n++, topic: reader.channelsById.get(m.channelId).topic,
               channel_id: m.channelId, sequence: m.sequence, log_time: m.logTime.toString(),
               publish_time: m.publishTime.toString(),
               data_hex: Buffer.from(m.data).toString("hex") });
  }
  // Every record again, in file order, with CRCs validated.
  const stream = new McapStreamReader({ validateCrcs: true });
  stream.append(new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.length));
  let streamMessages = 0;
  for (let r; (r = stream.nextRecord()) !== undefined;) {
    if (r.type === "Message") streamMessages++;
  }
  out.push({ summary: { messages: n, stream_messages: streamMessages,
                        chunks: reader.chunkIndexes.length,
                        statistics_messages: reader.statistics
                            ? reader.statistics.messageCount.toString() : "none",
                        complete: stream.done() } });
  for (const o of out) process.stdout.write(JSON.stringify(o) + "\n");
}

main().catch((e) => {
  process.stderr.write("mcap_dump: " + (e && e.stack ? e.stack : e) + "\n");
  process.exit(1);
});
