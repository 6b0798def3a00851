// Reads an MCAP file with @mcap/core (an implementation independent of the Python writer)
// and prints, as JSON, the message count per topic, the schema encodings, the metadata
// names and whether log times are non-decreasing.
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { decompress } from "fzstd";

const path = process.argv[2];
const handle = await open(path, "r");
const size = (await handle.stat()).size;
const readable = {
  size: async () => BigInt(size),
  read: async (offset, length) => {
    const buf = new Uint8Array(Number(length));
    await handle.read(buf, 0, Number(length), Number(offset));
    return buf;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
});
const counts = {};
const topicOf = new Map([...reader.channelsById].map(([id, ch]) => [id, ch.topic]));
let last = -1n;
let ordered = true;
let firstValue = {};
for await (const msg of reader.readMessages()) {
  const topic = topicOf.get(msg.channelId);
  counts[topic] = (counts[topic] ?? 0) + 1;
  if (msg.logTime < last) ordered = false;
  last = msg.logTime;
  if (!(topic in firstValue)) firstValue[topic] = JSON.parse(new TextDecoder().decode(msg.data));
}
const schemas = [...reader.schemasById.values()].map((s) => s.encoding);
const metadata = [];
for (const [name] of reader.metadataIndexes.map((m) => [m.name])) metadata.push(name);
console.log(JSON.stringify({ counts, ordered, schemas: [...new Set(schemas)], metadata, firstValue }));
await handle.close();
