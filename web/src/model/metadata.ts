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
/**
 * Input layout by channel count (LAYOUTS in model_meta.py): 3 is the splat image's RGB; 4 adds
 * its alpha, the splat code (shaders/splat.frag: 1 at the point falling to CODE_EDGE at the
 * splat's edge, 0 where no splat is). A network's output's first three channels are the image.
 */
export const LAYOUTS: Readonly<Record<InputChannels, string>> = {
  3: 'NCHW float32 RGB [0,1]',
  4: 'NCHW float32 RGBA [0,1], A = splat code',
};
/** The input channel counts the viewer feeds. */
export type InputChannels = 3 | 4;
/** Keys whose values are JSON (JSON_KEYS in model_meta.py). */
export const JSON_KEYS = new Set([
  'pointlift.splat',
  'pointlift.input_points',
  'pointlift.eval',
  'pointlift.training',
  'pointlift.filter',
  'pointlift.fill',
]);
/** Keys whose values are ints (read_metadata's int keys). */
export const INT_KEYS = new Set(['pointlift.stride', 'pointlift.tile', 'pointlift.input_channels']);

/** read_metadata()'s dict: short keys (model_meta.KEYS without 'pointlift.'). */
export interface ModelMetadata {
  format?: string;
  arch?: string;
  input_name?: string;
  output_name?: string;
  layout?: string;
  /** 3 (RGB) or 4 (RGB + splat code); 3 when the file does not say (older exports) */
  input_channels?: number;
  stride?: number;
  tile?: number;
  splat?: Record<string, unknown>;
  input_points?: Record<string, unknown>;
  eval?: unknown;
  training?: unknown;
  /** the reconstruction filter the graph leaves to the viewer (outputFilterOf) */
  filter?: unknown;
  /** the hole fill the viewer applies to each crop before the graph (holeFillOf) */
  fill?: unknown;
  [key: string]: unknown;
}

/**
 * A model's reconstruction filter (metadata `filter`, model_meta.KEYS; nn.arch.Smooth): a 3×3
 * Gaussian of `sigma` px over the pixels where the splat code (the splat image's alpha) is above 0,
 * then the clip. The graph's output is neither filtered nor clipped; the composite pass applies
 * both (pipeline.ts), reading the code from the splat image the crop came from. `sigma` is a number,
 * or `[metres, px]` knots: the sigma by the person's distance (filterSigma).
 */
export interface OutputFilter {
  sigma: number | [number, number][];
  coverage: 'splat code';
}

/**
 * The filter's sigma in px for a person `dist` metres from the eye (model_meta.filter_sigma, tested against
 * it): a number is the same everywhere; knots are linear between them and held beyond the first and the last.
 */
export function filterSigma(sigma: OutputFilter['sigma'], dist: number): number {
  if (typeof sigma === 'number') return sigma;
  if (!(dist > sigma[0][0])) return sigma[0][1]; // near, and no person at all (NaN)
  for (let i = 1; i < sigma.length; i++) {
    const [d0, s0] = sigma[i - 1],
      [d1, s1] = sigma[i];
    if (dist <= d1) return s0 + ((s1 - s0) * (dist - d0)) / (d1 - d0);
  }
  return sigma[sigma.length - 1][1];
}

/** model_meta.good_sigma: a positive number, or knots [metres, px] of positive numbers at increasing distances. */
function goodSigma(sigma: unknown): sigma is OutputFilter['sigma'] {
  const positive = (v: unknown) => typeof v === 'number' && v > 0 && v < 1e6;
  if (positive(sigma)) return true;
  if (!Array.isArray(sigma) || sigma.length === 0) return false;
  if (!sigma.every((k) => Array.isArray(k) && k.length === 2 && positive(k[0]) && positive(k[1]))) return false;
  return sigma.every((k, i) => i === 0 || sigma[i - 1][0] < k[0]);
}

/**
 * The `pointlift.*` metadata of a model as short keys ('arch', 'tile', 'splat', …),
 * JSON values decoded and ints parsed, like read_metadata() in model_meta.py
 * (`input_channels` defaults to 3). Throws OnnxError on bytes that are not an ONNX
 * model or on a malformed value; the channel count is checked by inputChannelsOf.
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
      // as Python's int(): an optional sign and digits, blanks around ('4.5' and '4px' are errors)
      if (!/^\s*[+-]?\d+\s*$/.test(value)) throw new OnnxError(`model metadata ${key} is not an integer: ${value}`);
      out[short] = Number.parseInt(value, 10);
    } else out[short] = value;
  }
  out.input_channels ??= 3;
  return out;
}

/**
 * The input channel count of a model (its `input_channels`, 3 when absent), checked: the viewer
 * feeds 3 (RGB) or 4 (RGB + splat code), and a `layout` naming the other count contradicts it.
 * Throws OnnxError with a message for the user otherwise.
 */
export function inputChannelsOf(meta: { input_channels?: unknown; layout?: unknown }): InputChannels {
  const c = meta.input_channels ?? 3;
  if (c !== 3 && c !== 4) {
    throw new OnnxError(
      `model metadata pointlift.input_channels is ${JSON.stringify(c)}: the viewer runs models of 3 (RGB) or 4 (RGB + splat code) input channels`,
    );
  }
  const other = c === 3 ? 4 : 3;
  if (meta.layout === LAYOUTS[other])
    throw new OnnxError(
      `model metadata pointlift.layout '${meta.layout}' contradicts pointlift.input_channels ${c} (layout '${LAYOUTS[c]}')`,
    );
  return c;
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

/** The model's reconstruction filter, or null when it has none; OnnxError on one the viewer cannot apply. */
export function outputFilterOf(meta: { filter?: unknown }): OutputFilter | null {
  const f = meta.filter;
  if (f === undefined || f === null) return null;
  const spec = f as Record<string, unknown>;
  const sigma = spec?.sigma;
  const ok =
    typeof f === 'object' && Object.keys(spec).length === 2 && spec.coverage === 'splat code' && goodSigma(sigma);
  if (!ok)
    throw new OnnxError(
      `model metadata pointlift.filter is ${JSON.stringify(f)}: it needs a positive sigma (or [metres, sigma] knots at increasing distances) and coverage 'splat code'`,
    );
  return { sigma: sigma as OutputFilter['sigma'], coverage: 'splat code' };
}

/**
 * A model's hole fill (metadata `fill`, splat.fill): before the graph, the gaps a closing of the coverage
 * (splat code > 0) by `close` x the splat's edge in pixels finds get pull-push colours (nn/fill.ts).
 */
export interface HoleFill {
  close: number;
}

/** The model's hole fill, or null when it has none; OnnxError on one the viewer cannot apply (model_meta._good_fill). */
export function holeFillOf(meta: { fill?: unknown }): HoleFill | null {
  const f = meta.fill;
  if (f === undefined || f === null) return null;
  const close = (f as Record<string, unknown>)?.close;
  const ok =
    typeof f === 'object' &&
    !Array.isArray(f) &&
    Object.keys(f).length === 1 &&
    typeof close === 'number' &&
    close > 0 &&
    close < 1e3;
  if (!ok)
    throw new OnnxError(
      `model metadata pointlift.fill is ${JSON.stringify(f)}: it needs a positive close (a fraction of the splat edge)`,
    );
  return { close: close as number };
}

/** Channels of the splat image a model is run on (model_meta.data_channels): its graph's input channels, and 4 where
 * its filter or its hole fill reads the splat code (channel 3). */
export function dataChannelsOf(meta: {
  input_channels?: unknown;
  layout?: unknown;
  filter?: unknown;
  fill?: unknown;
}): InputChannels {
  const code = outputFilterOf(meta) !== null || holeFillOf(meta) !== null;
  return code ? 4 : inputChannelsOf(meta);
}
