// A Foxglove layout's user scripts (`userNodes`, TypeScript) outside Foxglove: each loaded
// to run on decoded messages, and type-checked as Foxglove's script editor does, against a
// `./types` module made from the trace's own message definitions the way Foxglove makes
// its: Input<"/topic"> (topic, receiveTime, the topic's message), Message<"pkg/msg/Type">,
// time as {sec, nsec}, numeric arrays as typed arrays, 64-bit integers as bigint, and the
// foxglove.* schemas the scripts may return (PoseInFrame, PosesInFrame).
import { readFileSync } from "node:fs";

const NUMBER = new Set(["int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64", "byte", "char"]);
const TYPED_ARRAY = {
  int8: "Int8Array", uint8: "Uint8Array", byte: "Uint8Array", char: "Uint8Array", int16: "Int16Array",
  uint16: "Uint16Array", int32: "Int32Array", uint32: "Uint32Array", int64: "BigInt64Array",
  uint64: "BigUint64Array", float32: "Float32Array", float64: "Float64Array",
};
const FOXGLOVE_TYPES = `
export interface foxglove__Vector3 { x: number; y: number; z: number }
export interface foxglove__Quaternion { x: number; y: number; z: number; w: number }
export interface foxglove__Pose { position: foxglove__Vector3; orientation: foxglove__Quaternion }
export interface foxglove__PoseInFrame { timestamp: Time; frame_id: string; pose: foxglove__Pose }
export interface foxglove__PosesInFrame { timestamp: Time; frame_id: string; poses: foxglove__Pose[] }
`;
const FOXGLOVE_MESSAGES = ["Vector3", "Quaternion", "Pose", "PoseInFrame", "PosesInFrame"];

/** Load the layout's user scripts: [{id, name, source, inputs, output, run}]; throws on a bad one. */
export function loadUserScripts(ts, layoutPath) {
  const layout = JSON.parse(readFileSync(layoutPath, "utf8"));
  return Object.entries(layout.userNodes ?? {}).map(([id, node]) => {
    const { outputText, diagnostics } = ts.transpileModule(node.sourceCode, {
      compilerOptions: { module: ts.ModuleKind.CommonJS, target: ts.ScriptTarget.ES2020 },
      reportDiagnostics: true,
    });
    if (diagnostics.length) {
      throw new Error(`user script ${id}: ${ts.flattenDiagnosticMessageText(diagnostics[0].messageText, " ")}`);
    }
    const module = { exports: {} };
    const require = (name) => {
      if (name === "./types") return {}; // type-only imports
      throw new Error(`user script ${id} requires ${name}`);
    };
    new Function("module", "exports", "require", outputText)(module, module.exports, require);
    const { inputs, output, default: run } = module.exports;
    if (!Array.isArray(inputs) || typeof output !== "string" || typeof run !== "function") {
      throw new Error(`user script ${id} must export inputs, output and a default function`);
    }
    return { id, name: node.name, source: node.sourceCode, inputs, output, run };
  });
}

const ident = (type) => type.replace(/\/msg\//, "/").replace(/[^A-Za-z0-9]/g, "__");

function fieldType(field) {
  let base;
  if (field.isComplex) base = ident(field.type);
  else if (field.type === "time" || field.type === "duration") base = "Time";
  else if (field.type === "bool") base = "boolean";
  else if (field.type === "string" || field.type === "wstring") base = "string";
  else if (field.type === "int64" || field.type === "uint64") base = "bigint";
  else if (NUMBER.has(field.type)) base = "number";
  else throw new Error(`no TypeScript type for ${field.type}`);
  if (!field.isArray) return base;
  return !field.isComplex && TYPED_ARRAY[field.type] ? TYPED_ARRAY[field.type] : `${base}[]`;
}

/** The `./types` module for a trace: topics = {topic: {schemaName, definitions}} (rosmsg's parse). */
export function typesModule(topics) {
  const interfaces = new Map();
  const messages = new Map();
  for (const { schemaName, definitions } of Object.values(topics)) {
    definitions.forEach((definition, i) => {
      const name = i === 0 ? schemaName : definition.name;
      const fields = definition.definitions.filter((f) => !f.isConstant)
        .map((f) => `  ${f.name}: ${fieldType(f)};`).join("\n");
      interfaces.set(ident(name), `export interface ${ident(name)} {\n${fields}\n}`);
      for (const alias of [name, name.replace(/\/msg\//, "/"), name.replace(/^([^/]+)\/([^/]+)$/, "$1/msg/$2")]) {
        messages.set(alias, ident(name));
      }
    });
  }
  for (const name of FOXGLOVE_MESSAGES) messages.set(`foxglove.${name}`, `foxglove__${name}`);
  const entries = (map) => [...map].map(([k, v]) => `  ${JSON.stringify(k)}: ${v};`).join("\n");
  const topicTypes = new Map(Object.entries(topics).map(([t, { schemaName }]) => [t, JSON.stringify(schemaName)]));
  return [
    "export type Time = { sec: number; nsec: number };",
    ...interfaces.values(),
    FOXGLOVE_TYPES,
    `export interface Messages {\n${entries(messages)}\n}`,
    `export interface TopicsToMessageDefinition {\n${entries(topicTypes)}\n}`,
    "export type Input<T extends keyof TopicsToMessageDefinition> = "
      + "{ topic: T; receiveTime: Time; message: Messages[TopicsToMessageDefinition[T]] };",
    "export type Message<T extends keyof Messages> = Messages[T];",
  ].join("\n\n") + "\n";
}

/** Each script's type errors (strict mode) against typesModule(topics): {id: [message, ...]}. */
export function typeCheck(ts, scripts, topics) {
  const dir = "/loc_twin_user_scripts";
  const files = new Map([[`${dir}/types.ts`, typesModule(topics)]]);
  for (const script of scripts) files.set(`${dir}/${script.id}.ts`, script.source);
  const options = { strict: true, noEmit: true, skipLibCheck: true, target: ts.ScriptTarget.ES2020, module: ts.ModuleKind.ESNext,
                    moduleResolution: ts.ModuleResolutionKind.Bundler, lib: ["lib.es2020.d.ts"], types: [] };
  const host = ts.createCompilerHost(options);
  const { getSourceFile, fileExists, readFile } = host;
  host.getSourceFile = (name, version, ...rest) => files.has(name)
    ? ts.createSourceFile(name, files.get(name), version) : getSourceFile.call(host, name, version, ...rest);
  host.fileExists = (name) => files.has(name) || fileExists.call(host, name);
  host.readFile = (name) => files.get(name) ?? readFile.call(host, name);
  const { directoryExists } = host;
  host.directoryExists = (name) => name === dir || (directoryExists?.call(host, name) ?? false);
  const program = ts.createProgram([...files.keys()], options, host);
  const errors = Object.fromEntries(scripts.map((s) => [s.id, []]));
  for (const d of ts.getPreEmitDiagnostics(program)) {
    const text = ts.flattenDiagnosticMessageText(d.messageText, " ");
    const file = d.file?.fileName ?? "";
    const where = d.file ? d.file.getLineAndCharacterOfPosition(d.start ?? 0) : undefined;
    const line = where ? `:${where.line + 1}:${where.character + 1}` : "";
    const script = scripts.find((s) => file === `${dir}/${s.id}.ts`);
    const message = `${file.slice(dir.length + 1) || "(program)"}${line}: ${text}`;
    if (script) errors[script.id].push(message);
    else for (const s of scripts) errors[s.id].push(message); // types.ts or the program: every script's problem
  }
  return errors;
}
