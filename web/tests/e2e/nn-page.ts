/**
 * Test-only page for the inference engines: loads an ONNX model and an input
 * image (float32 NCHW) from URLs, runs one engine and compares with the
 * reference output computed by Python onnxruntime (for a model with a reconstruction filter, the
 * viewer's composite of the engine's output, read back: the reference is then nn.arch.apply_filter
 * of onnxruntime's). Used by nn-engines.e2e.test.ts
 * and bench/web_nn.py through `window.nnTest`; `fillCase` runs the hole fill's passes (src/nn/fill.ts) on an
 * input and compares with Python splat.fill.fill_holes (fill.e2e.test.ts).
 */
import {
  type OutputFilter,
  dataChannelsOf,
  filterSigma,
  inputChannelsOf,
  outputFilterOf,
  readMetadata,
} from '../../src/model/metadata';
import { FillPasses } from '../../src/nn/fill';
import { GlEngine, resetUnpack } from '../../src/nn/gl/engine';
import { type GlTensor, TexturePool, packNCHW, unpackNCHW } from '../../src/nn/gl/tensor';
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

/** The person distance (m) a filter's sigma is read at: where tests/fixtures/web_nn.py scores its reference. */
const REFERENCE_DIST = 1.5;

/**
 * What the viewer shows of the network output `y` (a texture of an engine's pool) for a crop whose
 * splat code is `code` (1 channel) when the model has a reconstruction filter: the composite pass into
 * a 3-channel tensor, read back in image row order (the composite writes GL rows, bottom-up), for a person
 * REFERENCE_DIST away (tests/fixtures/web_nn.py scores the reference there).
 */
function composited(e: GlEngine, passes: CropPasses, code: GlTensor, y: GlTensor): Float32Array {
  const { h, w } = code;
  const out = e.pool.acquire(3, h, w, e.maxSize);
  const rect = { x: 0, y: 0, w, h };
  passes.compositeInto(out.fbo, y, rect, rect, code, filterSigma(passes.filter!.sigma, REFERENCE_DIST));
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

/**
 * The hole fill of the input at `inputUrl` (NCHW float32 1×4×h×w: RGB and the splat code) at each radius, into
 * a `channels`-channel tensor, read back and compared with the reference at `refUrls[i]` (fill_holes, 4 channels;
 * an RGB output against its first three, its 4th lane must stay 0).
 */
async function fillCase(
  inputUrl: string,
  refUrls: string[],
  radii: number[],
  h: number,
  w: number,
  channels: 3 | 4 = 4,
): Promise<Record<string, unknown>[]> {
  const gl = context();
  const fill = new FillPasses(gl); // enables float render targets
  const pool = new TexturePool(gl, 'float32');
  const max = gl.getParameter(gl.MAX_TEXTURE_SIZE) as number;
  const x = f32(await fetchBytes(inputUrl));
  const src = pool.acquire(4, h, w, max);
  resetUnpack(gl);
  gl.bindTexture(gl.TEXTURE_2D, src.tex);
  gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, src.texW, src.texH, gl.RGBA, gl.FLOAT, packNCHW(x, 4, h, w, src));
  const dst = pool.acquire(channels, h, w, max);
  const out: Record<string, unknown>[] = [];
  try {
    for (let i = 0; i < radii.length; i++) {
      fill.run(src, radii[i], dst);
      const texels = new Float32Array(dst.texW * dst.texH * 4);
      gl.bindFramebuffer(gl.FRAMEBUFFER, dst.fbo);
      gl.readPixels(0, 0, dst.texW, dst.texH, gl.RGBA, gl.FLOAT, texels);
      const y = unpackNCHW(texels, 4, h, w, dst); // all four lanes: an RGB tensor's 4th must be 0
      const ref = refUrls[i] ? f32(await fetchBytes(refUrls[i])) : null;
      let maxDiff = 0,
        sum = 0,
        filled = 0,
        lane3 = 0;
      const n = h * w;
      for (let p = 0; p < n; p++) {
        let moved = false;
        for (let ch = 0; ch < 4; ch++) {
          const k = ch * n + p;
          if (ch === 3 && channels === 3) {
            lane3 = Math.max(lane3, Math.abs(y[k]));
            continue;
          }
          if (y[k] !== x[k]) moved = true;
          if (!ref) continue;
          const d = Math.abs(y[k] - ref[k]);
          if (!(d <= maxDiff)) maxDiff = Number.isNaN(d) ? Infinity : d;
          sum += d;
        }
        if (moved) filled++;
      }
      const res: Record<string, unknown> = { r: radii[i], maxDiff, meanDiff: sum / (n * 4), filled, lane3 };
      out.push(res);
    }
  } finally {
    fill.dispose();
    pool.dispose();
  }
  return out;
}

/**
 * Benchmark (nn-bench.mjs): ms of the crop pass and of the hole fill at each radius on a `size`² crop, in this one
 * page; each run finished by a 1-texel read-back, the median of `repeats` after one untimed run. The source is an
 * RGBA8 splat image: an ellipse of splats with 4-px holes on a grid (the grow loops stop at the first covered tap).
 */
async function passesCase(size: number, radii: number[], repeats = 5): Promise<Record<string, number>> {
  const gl = context();
  const fill = new FillPasses(gl);
  const passes = new CropPasses(gl);
  const pool = new TexturePool(gl, 'float32');
  const max = gl.getParameter(gl.MAX_TEXTURE_SIZE) as number;
  const bytes = new Uint8Array(size * size * 4);
  for (let y = 0; y < size; y++)
    for (let x = 0; x < size; x++) {
      const u = (2 * x) / size - 1,
        v = (2 * y) / size - 1;
      const on = u * u * 4 + v * v < 0.9 && ((x >> 2) * 7 + (y >> 2) * 13) % 5 !== 0;
      bytes.set(on ? [(x * 3) & 255, (y * 5) & 255, 128, 200] : [255, 255, 255, 0], 4 * (y * size + x));
    }
  const src = gl.createTexture()!;
  gl.bindTexture(gl.TEXTURE_2D, src);
  gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA8, size, size);
  resetUnpack(gl);
  gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, size, size, gl.RGBA, gl.UNSIGNED_BYTE, bytes);
  const raw = pool.acquire(4, size, size, max),
    dst = pool.acquire(3, size, size, max);
  const rect = { x: 0, y: 0, w: size, h: size };
  const px = new Float32Array(4);
  const time = (run: () => void, fbo: WebGLFramebuffer) => {
    const times: number[] = [];
    for (let k = 0; k <= repeats; k++) {
      const t = performance.now();
      run();
      gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.FLOAT, px); // waits for the GPU
      if (k > 0) times.push(performance.now() - t); // the first: shaders and this size's textures
    }
    return times.sort((a, b) => a - b)[times.length >> 1];
  };
  const res: Record<string, number> = {};
  try {
    res.crop = time(() => passes.cropInto(src, rect, rect, [1, 1, 1], raw), raw.fbo);
    for (const r of radii) res[`fill r=${r}`] = time(() => fill.run(raw, r, dst), dst.fbo);
  } finally {
    fill.dispose();
    passes.dispose();
    pool.dispose();
    gl.deleteTexture(src);
  }
  return res;
}

declare global {
  interface Window {
    nnTest: unknown;
  }
}
window.nnTest = { runCase, fillCase, passesCase, ready: true };
