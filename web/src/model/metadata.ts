/**
 * Model metadata (contract 4): read an ONNX file's `metadata_props` in the browser,
 * with the keys and decoding of src/pointlift/model_meta.py.
 *
 * A minimal protobuf walk: ModelProto field 14 is `repeated StringStringEntryProto
 * metadata_props` (key = 1, value = 2); every other field is skipped by its wire
 * type, so the weights are never decoded here.
 */
import { parseSplatParams, type SplatParams } from '../splat/params';

export const FORMAT = 'pointlift-model/1';
export const JSON_KEYS = new Set(['pointlift.splat', 'pointlift.input_points', 'pointlift.eval', 'pointlift.training']);

export interface ModelMetadata {
  format?: string;
  arch?: string;
  input_name?: string;
  output_name?: string;
  layout?: string;
  stride?: number;
  tile?: number;
  splat?: Record<string, unknown>;
  input_points?: Record<string, unknown>;
  eval?: unknown;
  training?: unknown;
  [key: string]: unknown;
}

export class OnnxError extends Error {}

function varint(b: Uint8Array, pos: number): [number, number] {
  let v = 0, mul = 1;
  for (let i = 0; i < 10; i++) {
    if (pos >= b.length) throw new OnnxError('truncated protobuf varint');
    const byte = b[pos++];
    v += (byte & 0x7f) * mul;
    if (!(byte & 0x80)) return [v, pos];
    mul *= 128;
  }
  throw new OnnxError('bad protobuf varint');
}

/** Walk the fields of one protobuf message: (field number, wire type, payload or value). */
function* fields(b: Uint8Array): Generator<[number, number, Uint8Array | number]> {
  let pos = 0;
  while (pos < b.length) {
    let tag: number;
    [tag, pos] = varint(b, pos);
    const field = Math.floor(tag / 8), wire = tag & 7;
    if (wire === 0) { let v: number; [v, pos] = varint(b, pos); yield [field, wire, v]; }
    else if (wire === 1) { pos += 8; }
    else if (wire === 5) { pos += 4; }
    else if (wire === 2) {
      let len: number;
      [len, pos] = varint(b, pos);
      if (pos + len > b.length) throw new OnnxError('truncated protobuf field');
      yield [field, wire, b.subarray(pos, pos + len)];
      pos += len;
    } else throw new OnnxError(`not an ONNX model (protobuf wire type ${wire})`);
    if (pos > b.length) throw new OnnxError('truncated protobuf message');
  }
}

/** Raw metadata_props of an ONNX model (key -> string value). */
export function readMetadataProps(bytes: ArrayBuffer | Uint8Array): Map<string, string> {
  const b = bytes instanceof Uint8Array ? bytes : new Uint8Array(bytes);
  const out = new Map<string, string>();
  const text = new TextDecoder();
  let sawGraph = false;
  for (const [field, wire, payload] of fields(b)) {
    if (field === 7 && wire === 2) sawGraph = true;
    if (field !== 14 || wire !== 2) continue;
    let key = '', value = '';
    for (const [f, w, p] of fields(payload as Uint8Array)) {
      if (w !== 2) continue;
      if (f === 1) key = text.decode(p as Uint8Array);
      if (f === 2) value = text.decode(p as Uint8Array);
    }
    out.set(key, value);
  }
  if (!sawGraph) throw new OnnxError('not an ONNX model (no graph)');
  return out;
}

/** pointlift metadata with short keys and JSON decoded, as model_meta.read_metadata. */
export function readMetadata(bytes: ArrayBuffer | Uint8Array): ModelMetadata {
  const out: ModelMetadata = {};
  for (const [key, value] of readMetadataProps(bytes)) {
    if (!key.startsWith('pointlift.')) continue;
    const short = key.slice('pointlift.'.length);
    out[short] = JSON_KEYS.has(key) ? JSON.parse(value) : value;
  }
  for (const k of ['stride', 'tile']) if (k in out) out[k] = parseInt(String(out[k]), 10);
  return out;
}

/** The SplatParams a model was trained with, or null when it does not say. */
export function splatParamsOf(meta: ModelMetadata): SplatParams | null {
  return meta.splat ? parseSplatParams(meta.splat) : null;
}
