// Decode every message of a loc-twin trace (an MCAP file, or a rosbag2 directory's MCAP
// files) with Foxglove's own decoders, as Foxglove's app does for a ROS 2 MCAP:
// @mcap/core reads the records (CRCs checked, zstd / lz4 chunks), @foxglove/rosmsg parses
// each channel's ros2msg schema, @foxglove/rosmsg2-serialization's MessageReader
// deserialises each message's CDR bytes.
//
//   node decode.mjs TRACE [--probe TOPIC=PATH ...] [--layout LAYOUT.json]
//
// Prints one JSON object: per topic its schema name, count, decoded, failures (index, log
// time, reason; also a message whose CDR had bytes the definition did not account for),
// the first message with arrays cut to 3 items, and for each --probe the value of PATH in
// every message. PATH is dot-separated field names; `name[]` maps the rest of the path over
// the array `name`; `.length` of an array is its length. Non-finite floats are written as
// the strings "NaN", "Infinity", "-Infinity"; 64-bit integers as numbers when exact, else
// strings. With --layout, each of the layout's user scripts (`userNodes`, TypeScript) is
// type-checked against the trace's message definitions and run on the decoded messages of
// its inputs, as Foxglove runs it (user_scripts.mjs); its output topic is listed like a
// recorded one (schema "user script", type errors among its failures), so --probe works on
// it too.
// Exit 0 when everything decoded, 1 when a message or a script failed, 2 on bad input.
import { readFileSync, readdirSync, statSync } from "node:fs";
import { join } from "node:path";

import { McapStreamReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import * as zstd from "@foxglove/wasm-zstd";
import lz4 from "@foxglove/wasm-lz4";

import { loadUserScripts, typeCheck } from "./user_scripts.mjs";

function usage(message) {
  process.stderr.write(`decode.mjs: ${message}\nusage: node decode.mjs TRACE [--probe TOPIC=PATH ...] [--layout LAYOUT.json]\n`);
  process.exit(2);
}

function parseArgs(argv) {
  const probes = {};
  let trace, layout;
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === "--layout") {
      layout = argv[++i] ?? usage("--layout needs a file");
    } else if (argv[i] === "--probe") {
      const spec = argv[++i] ?? usage("--probe needs TOPIC=PATH");
      const eq = spec.indexOf("=");
      if (eq <= 0 || eq === spec.length - 1) usage(`--probe ${spec}: expected TOPIC=PATH`);
      (probes[spec.slice(0, eq)] ??= []).push(spec.slice(eq + 1));
    } else if (trace === undefined) {
      trace = argv[i];
    } else {
      usage(`unexpected argument ${argv[i]}`);
    }
  }
  if (trace === undefined) usage("give a trace");
  return { trace, probes, layout };
}

function mcapFiles(trace) {
  let stat;
  try {
    stat = statSync(trace);
  } catch (err) {
    usage(`${trace}: ${err.code ?? err.message}`);
  }
  if (!stat.isDirectory()) return [trace];
  const files = readdirSync(trace).filter((name) => name.endsWith(".mcap")).sort();
  if (files.length === 0) usage(`${trace}: a directory with no .mcap file`);
  return files.map((name) => join(trace, name));
}

function newSummary(schema, paths = []) {
  return { schema, count: 0, decoded: 0, failures: [], first: null,
           probes: Object.fromEntries(paths.map((path) => [path, []])) };
}

function fromNanos(nanos) {
  return { sec: Number(nanos / 1000000000n), nsec: Number(nanos % 1000000000n) };
}

function jsonValue(value) {
  if (typeof value === "number") return Number.isFinite(value) ? value : String(value);
  if (typeof value === "bigint") return Number.isSafeInteger(Number(value)) ? Number(value) : String(value);
  if (ArrayBuffer.isView(value)) return Array.from(value, jsonValue);
  if (Array.isArray(value)) return value.map(jsonValue);
  if (value !== null && typeof value === "object") {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, jsonValue(v)]));
  }
  return value;
}

function shortened(value) {
  if (ArrayBuffer.isView(value) || Array.isArray(value)) {
    const items = Array.from(value).slice(0, 3).map(shortened);
    return value.length > 3 ? [...items, `... ${value.length} items`] : items;
  }
  if (value !== null && typeof value === "object") {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, shortened(v)]));
  }
  return jsonValue(value);
}

function probe(value, segments) {
  if (segments.length === 0) return jsonValue(value);
  const [head, ...rest] = segments;
  const mapped = head.endsWith("[]");
  const name = mapped ? head.slice(0, -2) : head;
  if (value === null || typeof value !== "object" || !(name in value)) {
    throw new Error(`no field ${name}`);
  }
  const next = value[name];
  if (!mapped) return probe(next, rest);
  if (!(Array.isArray(next) || ArrayBuffer.isView(next))) throw new Error(`${name} is no array`);
  return Array.from(next, (item) => probe(item, rest));
}

async function main() {
  const { trace, probes, layout } = parseArgs(process.argv.slice(2));
  const ts = layout === undefined ? undefined : (await import("typescript")).default; // takes a second: only for --layout
  let scripts = [];
  if (layout !== undefined) {
    try {
      scripts = loadUserScripts(ts, layout);
    } catch (err) {
      usage(`--layout ${layout}: ${err.message}`);
    }
  }
  const definitions = {}; // topic -> {schemaName, definitions}, for the scripts' type check
  await zstd.isLoaded;
  await lz4.isLoaded;
  const decompressHandlers = {
    zstd: (buffer, size) => zstd.decompress(buffer, Number(size)),
    lz4: (buffer, size) => lz4(buffer, Number(size)),
  };
  const schemas = new Map();
  const channels = new Map(); // channel id -> {topic, schemaName, decoder | error}
  const topics = {};
  for (const script of scripts) topics[script.output] = newSummary("user script", probes[script.output]);
  let failed = 0;
  const keep = (summary, message) => {
    summary.decoded++;
    summary.first ??= shortened(message);
    for (const [path, values] of Object.entries(summary.probes)) {
      try {
        values.push(probe(message, path.split(".")));
      } catch (err) {
        failed++;
        summary.failures.push({ index: summary.count - 1, reason: `probe ${path}: ${err.message}` });
      }
    }
  };
  for (const file of mcapFiles(trace)) {
    const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
    reader.append(readFileSync(file));
    for (let record; (record = reader.nextRecord()) !== undefined; ) {
      if (record.type === "Schema") {
        schemas.set(record.id, record);
      } else if (record.type === "Channel") {
        const schema = schemas.get(record.schemaId);
        const entry = { topic: record.topic, schemaName: schema?.name, decoder: undefined, error: undefined };
        try {
          if (schema === undefined) throw new Error(`no schema ${record.schemaId}`);
          if (schema.encoding !== "ros2msg") throw new Error(`schema encoding ${schema.encoding}, not ros2msg`);
          if (record.messageEncoding !== "cdr") throw new Error(`message encoding ${record.messageEncoding}, not cdr`);
          const text = new TextDecoder().decode(schema.data);
          const parsed = parse(text, { ros2: true });
          entry.decoder = new MessageReader(parsed);
          definitions[record.topic] = { schemaName: schema.name, definitions: parsed };
        } catch (err) {
          entry.error = `schema: ${err.message}`;
        }
        channels.set(record.id, entry);
        topics[record.topic] ??= newSummary(schema?.name ?? null, probes[record.topic]);
      } else if (record.type === "Message") {
        const channel = channels.get(record.channelId);
        if (channel === undefined) throw new Error(`${file}: a message on unknown channel ${record.channelId}`);
        const summary = topics[channel.topic];
        const index = summary.count++;
        const fail = (reason) => {
          failed++;
          if (summary.failures.length < 10) summary.failures.push({ index, log_time: String(record.logTime), reason });
        };
        if (channel.decoder === undefined) {
          fail(channel.error);
          continue;
        }
        let message;
        try {
          message = channel.decoder.readMessage(record.data);
        } catch (err) {
          fail(`decode: ${err.message}`);
          continue;
        }
        if (channel.decoder.lastReadHadTrailingBytes()) {
          fail(`decode: ${record.data.byteLength - channel.decoder.lastReadByteLength()} bytes left over`);
          continue;
        }
        keep(summary, message);
        for (const script of scripts) {
          if (!script.inputs.includes(channel.topic)) continue;
          const out = topics[script.output];
          out.count++;
          let result;
          try {
            result = script.run({ topic: channel.topic, receiveTime: fromNanos(record.logTime), message });
          } catch (err) {
            failed++;
            if (out.failures.length < 10) out.failures.push({ index: out.count - 1, reason: `script: ${err.message}` });
            continue;
          }
          if (result === undefined) out.count--; // a script may publish nothing for a message
          else keep(out, result);
        }
      }
    }
    if (!reader.done()) throw new Error(`${file}: the MCAP ends inside a record`);
  }
  if (scripts.length) {
    const errors = typeCheck(ts, scripts, definitions);
    for (const script of scripts) {
      for (const message of errors[script.id]) {
        failed++;
        topics[script.output].failures.push({ index: null, reason: `type check: ${message}` });
      }
    }
  }
  for (const [topic, paths] of Object.entries(probes)) {
    if (!(topic in topics)) usage(`--probe ${topic}=${paths[0]}: the trace has no topic ${topic}`);
  }
  // exitCode, not exit(): exit() would cut a large output still queued for a pipe
  process.stdout.write(JSON.stringify({ trace, topics }) + "\n");
  process.exitCode = failed ? 1 : 0;
}

main().catch((err) => {
  process.stderr.write(`decode.mjs: ${err.stack ?? err}\n`);
  process.exit(2);
});
