// Independent check of a teleop-inc3d session log with the official MCAP TypeScript reader.
//
//   node check.mjs LOG.mcap      -> prints a JSON report, exit code 0 when every CRC is valid
//
// Reads every record with McapStreamReader (chunk CRCs validated by @mcap/core), decompresses
// zstd chunks with fzstd, and checks the data-section CRC (DataEnd) and the summary CRC (Footer)
// itself with @foxglove/crc. Reports the header profile, and per channel its topic, schema name,
// schema encoding, message encoding and message count; every message is parsed as JSON.
import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";
import { crc32 } from "@foxglove/crc";
import { decompress } from "fzstd";

const path = process.argv[2];
if (!path) {
  console.error("usage: node check.mjs LOG.mcap");
  process.exit(2);
}
const bytes = new Uint8Array(readFileSync(path));
const report = { path, bytes: bytes.length, profile: null, library: null, channels: [], metadata: [],
  chunks: 0, messages: 0, json_errors: 0, chunk_crc_ok: null, data_crc_ok: null, summary_crc_ok: null,
  crc_ok: false, errors: [] };

const reader = new McapStreamReader({
  validateCrcs: true,
  includeChunks: true,
  decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
});
const schemas = new Map();
const channels = new Map();
const counts = new Map();
let footer = null;
let dataEnd = null;
const decoder = new TextDecoder();
try {
  reader.append(bytes);
  for (let rec; (rec = reader.nextRecord()); ) {
    switch (rec.type) {
      case "Header": report.profile = rec.profile; report.library = rec.library; break;
      case "Schema": schemas.set(rec.id, rec); break;
      case "Channel": channels.set(rec.id, rec); break;
      case "Metadata": report.metadata.push({ name: rec.name, keys: [...rec.metadata.keys()].sort() }); break;
      case "Message":
        report.messages += 1;
        counts.set(rec.channelId, (counts.get(rec.channelId) ?? 0) + 1);
        try { JSON.parse(decoder.decode(rec.data)); } catch { report.json_errors += 1; }
        break;
      case "Chunk": report.chunks += 1; break;
      case "DataEnd": dataEnd = rec; break;
      case "Footer": footer = rec; break;
      default: break;
    }
  }
  report.chunk_crc_ok = true; // McapStreamReader throws on a bad chunk CRC
  if (!reader.done()) report.errors.push("file ended before its footer");
} catch (e) {
  report.chunk_crc_ok = false;
  report.errors.push(String(e && e.message ? e.message : e));
}

// Data section CRC: bytes from the start of the file up to the DataEnd record (13 bytes long:
// opcode 0x0f, u64 length 4, u32 crc), which sits right before the summary (or the footer).
if (footer && dataEnd) {
  const footerStart = bytes.length - 8 - 29;
  const summaryStart = Number(footer.summaryStart);
  const dataEndStart = (summaryStart !== 0 ? summaryStart : footerStart) - 13;
  if (bytes[dataEndStart] !== 0x0f) {
    report.errors.push(`no DataEnd record at offset ${dataEndStart}`);
    report.data_crc_ok = false;
  } else if (dataEnd.dataSectionCrc === 0) {
    report.data_crc_ok = null; // not written
  } else {
    report.data_crc_ok = crc32(bytes.subarray(0, dataEndStart)) === dataEnd.dataSectionCrc;
  }
  // Summary CRC: summary start through the footer's summary_offset_start field.
  if (footer.summaryCrc !== 0 && summaryStart !== 0) {
    const end = footerStart + 1 + 8 + 8 + 8; // opcode, length, summary_start, summary_offset_start
    report.summary_crc_ok = crc32(bytes.subarray(summaryStart, end)) === footer.summaryCrc;
  }
}

for (const [id, ch] of [...channels.entries()].sort((a, b) => a[0] - b[0])) {
  const s = schemas.get(ch.schemaId);
  report.channels.push({ id, topic: ch.topic, schema_name: s ? s.name : null, schema_encoding: s ? s.encoding : null,
    message_encoding: ch.messageEncoding, messages: counts.get(id) ?? 0 });
}
report.crc_ok = report.chunk_crc_ok === true && report.data_crc_ok !== false && report.summary_crc_ok !== false
  && report.errors.length === 0;
console.log(JSON.stringify(report, null, 1));
process.exit(report.crc_ok && report.json_errors === 0 ? 0 : 1);
