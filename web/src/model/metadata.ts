/**
 * Model metadata (contract 4): the typed view of the `pointlift.*` keys of
 * src/pointlift/model_meta.py, read from an ONNX file's `metadata_props`.
 *
 * The protobuf is parsed by the one ONNX decoder, src/nn/onnx.ts
 * (readMetadataProps skips the graph, so the weights are never decoded here);
 * this module only names the keys and decodes their values as read_metadata() does.
 */
import { OnnxError, readMetadataProps } from '../nn/onnx';
import { parseSplatParams, type SplatParams } from '../splat/params';

export { OnnxError };

export const FORMAT = 'pointlift-model/1';
export const LAYOUT = 'NCHW float32 RGB [0,1]';
/** Keys whose values are JSON (JSON_KEYS in model_meta.py). */
export const JSON_KEYS = new Set(['pointlift.splat', 'pointlift.input_points', 'pointlift.eval', 'pointlift.training']);
/** Keys whose values are ints (read_metadata's int keys). */
export const INT_KEYS = new Set(['pointlift.stride', 'pointlift.tile']);

/** read_metadata()'s dict: short keys (model_meta.KEYS without 'pointlift.'). */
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

/**
 * The `pointlift.*` metadata of a model as short keys ('arch', 'tile', 'splat', …),
 * JSON values decoded and ints parsed, like read_metadata() in model_meta.py.
 * Throws OnnxError on bytes that are not an ONNX model or on a malformed value.
 */
export function readMetadata(bytes: ArrayBuffer | Uint8Array): ModelMetadata {
  const out: ModelMetadata = {};
  for (const [key, value] of readMetadataProps(bytes)) {
    if (!key.startsWith('pointlift.')) continue;
    const short = key.slice('pointlift.'.length);
    if (JSON_KEYS.has(key)) {
      try {
        out[short] = JSON.parse(value);
      } catch {
        throw new OnnxError(`model metadata ${key} is not valid JSON`);
      }
    } else if (INT_KEYS.has(key)) {
      const n = Number.parseInt(value, 10);
      if (!Number.isFinite(n)) throw new OnnxError(`model metadata ${key} is not an integer: ${value}`);
      out[short] = n;
    } else out[short] = value;
  }
  return out;
}

/** The SplatParams a model was trained with, or null when it does not say. */
export function splatParamsOf(meta: ModelMetadata): SplatParams | null {
  return meta.splat ? parseSplatParams(meta.splat) : null;
}

/** Points per person the network was trained at: `{"points": n}`, or for a model trained over
 * `{"range": [lo, hi]}` of densities their geometric middle; NaN when the metadata says neither. */
export function trainedPoints(inputPoints: Record<string, unknown> | undefined): number {
  const range = inputPoints?.range;
  if (Array.isArray(range) && range.length === 2) return Math.round(Math.sqrt(Number(range[0]) * Number(range[1])));
  return Number(inputPoints?.points);
}
