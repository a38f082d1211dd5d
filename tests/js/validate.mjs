// Checks an apf-mj recording with Foxglove's own JS stack.
//
//   node validate.mjs FILE.mcap
//
// @mcap/core reads the file (every chunk, its CRC); every message on a foxglove.* protobuf
// channel is decoded twice, with the official schema that @foxglove/schemas generates and with
// the descriptor the file carries, and the two must agree. Decoded messages are checked for the
// mistakes the Python SDK lets through: a Quaternion left at its protobuf default (w = 0, not a
// rotation) and a Color left at alpha 0 (invisible). JSON channels are parsed and checked against
// the JSON schema they carry (types of the properties it lists). Prints one JSON object:
// {"topics": {topic: {"schema", "count"}}, "errors": [...]}; exits 1 if there is an error.

import { readFile } from "node:fs/promises";

import { foxgloveEnumSchemas, foxgloveMessageSchemas, generateProto } from "@foxglove/schemas/internal.js";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers, protobufFromBinaryDescriptor } from "@mcap/support";
import protobuf from "protobufjs";

const WELL_KNOWN = `syntax = "proto3";
package google.protobuf;
message Timestamp { int64 seconds = 1; int32 nanos = 2; }
message Duration { int64 seconds = 1; int32 nanos = 2; }
`;
const MAX_ERRORS = 50;

/** Every official Foxglove message type, parsed from the .proto text @foxglove/schemas makes. */
function officialRoot() {
  const root = new protobuf.Root();
  protobuf.parse(WELL_KNOWN, root, { keepCase: true });
  const enums = Object.values(foxgloveEnumSchemas);
  for (const schema of Object.values(foxgloveMessageSchemas)) {
    const nested = enums.filter((e) => e.parentSchemaName === schema.name);
    const text = generateProto(schema, nested).replace(/^import .*$/gm, "");
    protobuf.parse(text, root, { keepCase: true });
  }
  root.resolveAll();
  return root;
}

const TO_OBJECT = { longs: Number, enums: Number, bytes: Array, defaults: true, arrays: true };

function isQuaternion(value) {
  return value && typeof value === "object" && ["x", "y", "z", "w"].every((k) => k in value)
    && Object.keys(value).length === 4;
}

/** The Python SDK's silent defaults: a zero quaternion, a transparent colour. */
function checkValues(value, path, errors) {
  if (Array.isArray(value)) {
    value.forEach((item, i) => checkValues(item, `${path}[${i}]`, errors));
    return;
  }
  if (!value || typeof value !== "object") {
    return;
  }
  if (isQuaternion(value)) {
    const norm = Math.hypot(value.x, value.y, value.z, value.w);
    if (Math.abs(norm - 1) > 1e-6) {
      errors.push(`${path}: quaternion of norm ${norm} (w = ${value.w})`);
    }
  }
  for (const [key, item] of Object.entries(value)) {
    if (key === "color" && item && typeof item === "object" && !(item.a > 0)) {
      errors.push(`${path}.color: alpha ${item.a}, invisible`);
    }
    checkValues(item, `${path}.${key}`, errors);
  }
}

function sameJson(a, b) {
  return JSON.stringify(a) === JSON.stringify(b);
}

const JSON_TYPES = {
  number: (v) => typeof v === "number",
  integer: (v) => Number.isInteger(v),
  string: (v) => typeof v === "string",
  boolean: (v) => typeof v === "boolean",
  object: (v) => v !== null && typeof v === "object" && !Array.isArray(v),
  array: (v) => Array.isArray(v),
  null: (v) => v === null,
};

function checkJson(value, schema, path, errors) {
  const types = schema.type === undefined ? [] : [].concat(schema.type);
  if (types.length && !types.some((t) => JSON_TYPES[t]?.(value))) {
    errors.push(`${path}: ${JSON.stringify(value)} is not ${types.join(" or ")}`);
    return;
  }
  if (JSON_TYPES.object(value) && schema.properties) {
    for (const [key, sub] of Object.entries(schema.properties)) {
      if (!(key in value)) {
        errors.push(`${path}.${key}: missing`);
      } else {
        checkJson(value[key], sub, `${path}.${key}`, errors);
      }
    }
  }
}

async function main(path) {
  const bytes = new Uint8Array(await readFile(path));
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
  };
  const reader = await McapIndexedReader.Initialize({
    readable,
    decompressHandlers: await loadDecompressHandlers(),
  });
  const official = officialRoot();
  const errors = [];
  const topics = {};
  const decoders = new Map();
  for (const [id, channel] of reader.channelsById) {
    const schema = reader.schemasById.get(channel.schemaId);
    topics[channel.topic] = { schema: schema?.name ?? "", count: 0 };
    if (channel.messageEncoding === "protobuf") {
      if (!schema.name.startsWith("foxglove.") || !(schema.name.slice(9) in foxgloveMessageSchemas)) {
        errors.push(`${channel.topic}: ${schema.name} is not an official Foxglove schema`);
        continue;
      }
      decoders.set(id, {
        kind: "protobuf",
        official: official.lookupType(schema.name),
        embedded: protobufFromBinaryDescriptor(schema.data).lookupType(schema.name),
      });
    } else if (channel.messageEncoding === "json") {
      const jsonSchema = JSON.parse(new TextDecoder().decode(schema.data));
      decoders.set(id, { kind: "json", schema: jsonSchema });
    } else {
      errors.push(`${channel.topic}: unexpected message encoding ${channel.messageEncoding}`);
    }
  }
  for await (const message of reader.readMessages()) {
    const channel = reader.channelsById.get(message.channelId);
    const decoder = decoders.get(message.channelId);
    topics[channel.topic].count += 1;
    if (!decoder || errors.length >= MAX_ERRORS) {
      continue;
    }
    const where = `${channel.topic} @ ${message.logTime}`;
    try {
      if (decoder.kind === "protobuf") {
        const mine = decoder.official.toObject(decoder.official.decode(message.data), TO_OBJECT);
        const theirs = decoder.embedded.toObject(decoder.embedded.decode(message.data), TO_OBJECT);
        if (!sameJson(mine, theirs)) {
          errors.push(`${where}: decodes differently with the official schema`);
        }
        checkValues(mine, where, errors);
      } else {
        checkJson(JSON.parse(new TextDecoder().decode(message.data)), decoder.schema, where,
          errors);
      }
    } catch (error) {
      errors.push(`${where}: ${error.message}`);
    }
  }
  console.log(JSON.stringify({ topics, errors }));
  return errors.length ? 1 : 0;
}

if (process.argv.length !== 3) {
  console.error("usage: node validate.mjs FILE.mcap");
  process.exit(2);
}
process.exit(await main(process.argv[2]));
