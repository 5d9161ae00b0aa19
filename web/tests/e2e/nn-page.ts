/**
 * Test-only page for the inference engines: loads an ONNX model and an input
 * image (float32 NCHW) from URLs, runs one engine and compares with the
 * reference output computed by Python onnxruntime. Used by nn-engines.e2e.test.ts
 * and bench/web_nn.py through `window.nnTest`.
 */
import { inputChannelsOf, readMetadata } from '../../src/model/metadata';
import { GlEngine } from '../../src/nn/gl/engine';
import { decodeModel } from '../../src/nn/onnx';
import { OrtEngine } from '../../src/nn/ort/engine';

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

async function makeRunner(
  engine: EngineName,
  model: Uint8Array,
  c: number,
  h: number,
  w: number,
  profile = false,
): Promise<Runner> {
  if (engine.startsWith('gl')) {
    const gl = context();
    const e = new GlEngine(gl, decodeModel(model), {
      precision: engine === 'gl16' ? 'float16' : 'float32',
      weights: engine === 'gl-ubo' ? 'uniform' : 'texture',
      profile,
      inputChannels: c,
    });
    e.prepare(h, w);
    return {
      kind: e.kind,
      async run(x) {
        const t = e.upload(x, c, h, w);
        const y = e.run(t);
        const out = e.read(y); // readPixels waits for the GPU
        e.pool.release(t);
        return out;
      },
      dispose: () => e.dispose(),
      profile: () => e.lastProfile,
    };
  }
  const e = await OrtEngine.create(model, {
    backend: engine === 'ort-webgpu' ? 'webgpu' : 'wasm',
    warmup: null,
    inputChannels: c,
  });
  return { kind: e.kind, run: async (x) => (await e.run(x, h, w)).data, dispose: () => e.dispose() };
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
  const [, c] = inputUrl ? shape : [1, inputChannelsOf(readMetadata(model))];
  const [, , h, w] = shape;
  const x = inputUrl ? f32(await fetchBytes(inputUrl)) : new Float32Array(c * h * w).fill(0.5);
  const t0 = performance.now();
  const runner = await makeRunner(engine, model, c, h, w, profile);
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
