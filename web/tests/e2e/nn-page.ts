/**
 * Test-only page for the inference engines: loads an ONNX model and an input
 * image (float32 NCHW) from URLs, runs one engine and compares with the
 * reference output computed by Python onnxruntime (for a model with a reconstruction filter, the
 * viewer's composite of the engine's output, read back: the reference is then nn.arch.apply_filter
 * of onnxruntime's). Used by nn-engines.e2e.test.ts
 * and bench/web_nn.py through `window.nnTest`.
 */
import {
  type OutputFilter,
  dataChannelsOf,
  inputChannelsOf,
  outputFilterOf,
  readMetadata,
} from '../../src/model/metadata';
import { GlEngine } from '../../src/nn/gl/engine';
import type { GlTensor } from '../../src/nn/gl/tensor';
import { decodeModel } from '../../src/nn/onnx';
import { OrtEngine } from '../../src/nn/ort/engine';
import { CropPasses } from '../../src/nn/pipeline';

export type EngineName = 'gl' | 'gl16' | 'gl-ubo' | 'ort-wasm' | 'ort-webgpu';

async function fetchBytes(url: string): Promise<Uint8Array> {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return new Uint8Array(await r.arrayBuffer());
}

const f32 = (b: Uint8Array) => new Float32Array(b.buffer, b.byteOffset, b.byteLength / 4);

interface Runner {
  kind: string;
  run(x: Float32Array): Promise<Float32Array>;
  dispose(): void;
  profile?: () => Record<string, number>;
}

let canvas: HTMLCanvasElement | null = null;
function context(): WebGL2RenderingContext {
  canvas ??= document.createElement('canvas');
  const gl = canvas.getContext('webgl2', { antialias: false, depth: false });
  if (!gl) throw new Error('no WebGL2');
  return gl;
}

/**
 * What the viewer shows of the network output `y` (a texture of an engine's pool) for a crop whose
 * splat code is `code` (1 channel) when the model has a reconstruction filter: the composite pass into
 * a 3-channel tensor, read back in image row order (the composite writes GL rows, bottom-up).
 */
function composited(e: GlEngine, passes: CropPasses, code: GlTensor, y: GlTensor): Float32Array {
  const { h, w } = code;
  const out = e.pool.acquire(3, h, w, e.maxSize);
  const rect = { x: 0, y: 0, w, h };
  passes.compositeInto(out.fbo, y, rect, rect, code);
  const flipped = e.read(out); // readPixels waits for the GPU
  e.pool.release(out);
  const img = new Float32Array(flipped.length);
  for (let ch = 0; ch < 3; ch++)
    for (let r = 0; r < h; r++)
      img.set(flipped.subarray((ch * h + h - 1 - r) * w, (ch * h + h - r) * w), (ch * h + r) * w);
  return img;
}

async function makeRunner(
  engine: EngineName,
  model: Uint8Array,
  c: number,
  h: number,
  w: number,
  profile = false,
  filter: OutputFilter | null = null,
  inputChannels = c,
): Promise<Runner> {
  const passes = filter ? new CropPasses(context(), filter) : null;
  // a model with a filter is fed RGB + its splat code (model_meta.data_channels): the network the first
  // `net` channels, the composite the code (channel 3), uploaded once per input, untimed as in the viewer
  const net = filter ? inputChannels : c;
  const planes = (x: Float32Array) => x.subarray(0, net * h * w);
  let coded: { x: Float32Array; t: GlTensor } | null = null;
  const codeOf = (e: GlEngine, x: Float32Array) => {
    if (coded?.x !== x) coded = { x, t: e.upload(x.subarray(3 * h * w, 4 * h * w), 1, h, w) };
    return coded.t;
  };
  if (engine.startsWith('gl')) {
    const e = new GlEngine(context(), decodeModel(model), {
      precision: engine === 'gl16' ? 'float16' : 'float32',
      weights: engine === 'gl-ubo' ? 'uniform' : 'texture',
      profile,
      inputChannels: net,
    });
    e.prepare(h, w);
    return {
      kind: e.kind,
      async run(x) {
        const t = e.upload(planes(x), net, h, w);
        const y = e.run(t);
        const out = passes ? composited(e, passes, codeOf(e, x), y) : e.read(y); // readPixels waits for the GPU
        e.pool.release(t);
        return out;
      },
      dispose: () => {
        passes?.dispose();
        e.dispose();
      },
      profile: () => e.lastProfile,
    };
  }
  const e = await OrtEngine.create(model, {
    backend: engine === 'ort-webgpu' ? 'webgpu' : 'wasm',
    warmup: null,
    inputChannels: net,
  });
  // with a filter, the viewer uploads the result and composites it with the crop's code, a texture already
  const textures = passes ? new GlEngine(context(), decodeModel(model), { inputChannels: net }) : null;
  return {
    kind: e.kind,
    async run(x) {
      const y = await e.run(planes(x), h, w);
      if (!passes || !textures) return y.data;
      const ty = textures.upload(y.data, y.c, h, w);
      const out = composited(textures, passes, codeOf(textures, x), ty);
      textures.pool.release(ty);
      return out;
    },
    dispose: () => {
      passes?.dispose();
      textures?.dispose();
      e.dispose();
    },
  };
}

/**
 * Run a fixture case; returns the max/mean abs difference to the reference and the ms per run.
 * `shape` is the input's NCHW shape; without an input (benchmarks: a constant image) its channels
 * are the model metadata's `input_channels`.
 */
async function runCase(
  modelUrl: string,
  inputUrl: string,
  outputUrl: string | null,
  shape: number[],
  engine: EngineName,
  repeats = 1,
  profile = false,
): Promise<Record<string, unknown>> {
  const model = await fetchBytes(modelUrl);
  const meta = readMetadata(model);
  const [, c] = inputUrl ? shape : [1, dataChannelsOf(meta)];
  const [, , h, w] = shape;
  const x = inputUrl ? f32(await fetchBytes(inputUrl)) : new Float32Array(c * h * w).fill(0.5);
  const t0 = performance.now();
  const runner = await makeRunner(engine, model, c, h, w, profile, outputFilterOf(meta), inputChannelsOf(meta));
  let y = await runner.run(x); // first run: compiles shaders / kernels
  const loadMs = performance.now() - t0;
  const times: number[] = [];
  for (let i = 0; i < repeats; i++) {
    const t = performance.now();
    y = await runner.run(x);
    times.push(performance.now() - t);
  }
  const res: Record<string, unknown> = {
    kind: runner.kind,
    loadMs,
    times,
    ms: times.sort((a, b) => a - b)[times.length >> 1],
  };
  if (profile && runner.profile) res.profile = runner.profile();
  if (outputUrl) {
    const ref = f32(await fetchBytes(outputUrl));
    let max = 0,
      sum = 0;
    if (ref.length !== y.length) throw new Error(`output has ${y.length} values, reference ${ref.length}`);
    for (let i = 0; i < ref.length; i++) {
      const d = Math.abs(ref[i] - y[i]);
      if (!(d <= max)) max = Number.isNaN(d) ? Infinity : d;
      sum += d;
    }
    res.maxDiff = max;
    res.meanDiff = sum / ref.length;
  }
  runner.dispose();
  return res;
}

declare global {
  interface Window {
    nnTest: unknown;
  }
}
window.nnTest = { runCase, ready: true };
