/**
 * The ort engine: onnxruntime-web, WebGPU where `navigator.gpu` gives an adapter
 * (tensors stay in GPU buffers inside onnxruntime), WASM otherwise (threads when
 * the page is cross-origin isolated — the server sends COOP/COEP).
 *
 * The runtime files come from the viewer's own bundle (`ort/` next to the page,
 * see vite.config.ts), never from a CDN. onnxruntime-web is loaded on first use
 * only, so the gl engine pays nothing for it. WebGL frames cannot be handed to
 * WebGPU or WASM directly: the pipeline reads the crop back, which is the cost
 * this engine is measured with.
 */
import type * as OrtTypes from 'onnxruntime-web';

export type OrtBackend = 'webgpu' | 'wasm';

export interface OrtEngineOptions {
  /** 'auto' (default): webgpu when an adapter exists, else wasm */
  backend?: 'auto' | OrtBackend;
  /** folder (URL) holding ort-wasm-simd-threaded*.{wasm,mjs}; default ./ort/ beside the page */
  wasmPaths?: string;
  /** input size to warm up with (the first run compiles kernels) */
  warmup?: [number, number] | null;
  /** channels of the network's input: 3 (RGB, default) or 4 (RGB + splat code; model metadata `input_channels`) */
  inputChannels?: number;
}

let ortModule: Promise<typeof OrtTypes> | null = null;

async function loadOrt(wasmPaths: string): Promise<typeof OrtTypes> {
  if (!ortModule) ortModule = import('onnxruntime-web');
  const ort = await ortModule;
  ort.env.wasm.wasmPaths = wasmPaths;
  ort.env.wasm.numThreads = globalThis.crossOriginIsolated ? Math.min(4, navigator.hardwareConcurrency || 1) : 1;
  ort.env.logLevel = 'error';
  return ort;
}

/** Whether navigator.gpu gives an adapter. */
export async function hasWebGpu(): Promise<boolean> {
  const gpu = (navigator as Navigator & { gpu?: { requestAdapter(): Promise<unknown> } }).gpu;
  if (!gpu) return false;
  try {
    return !!(await gpu.requestAdapter());
  } catch {
    return false;
  }
}

export class OrtEngine {
  /** the run in flight: a session runs one input at a time (both eyes of XR ask at once) */
  private queue: Promise<unknown> = Promise.resolve();

  private constructor(
    readonly kind: 'ort-webgpu' | 'ort-wasm',
    private ort: typeof OrtTypes,
    private session: OrtTypes.InferenceSession,
    readonly inputName: string,
    readonly outputName: string,
    /** channels of the input run() takes; the output's first three are the image */
    readonly inputChannels: number,
  ) {}

  static async create(bytes: Uint8Array, opts: OrtEngineOptions = {}): Promise<OrtEngine> {
    const base = opts.wasmPaths ?? new URL('ort/', document.baseURI).href;
    const ort = await loadOrt(base);
    let backend = opts.backend ?? 'auto';
    if (backend === 'auto') backend = (await hasWebGpu()) ? 'webgpu' : 'wasm';
    const session = await ort.InferenceSession.create(bytes, {
      executionProviders: [backend],
      graphOptimizationLevel: 'all',
      ...(backend === 'webgpu' ? { preferredOutputLocation: 'gpu-buffer' as const } : {}),
    });
    const engine = new OrtEngine(
      backend === 'webgpu' ? 'ort-webgpu' : 'ort-wasm',
      ort,
      session,
      session.inputNames[0],
      session.outputNames[0],
      opts.inputChannels ?? 3,
    );
    if (opts.warmup) {
      const [h, w] = opts.warmup;
      await engine.run(new Float32Array(engine.inputChannels * h * w), h, w);
    }
    return engine;
  }

  /**
   * Run on an NCHW float image (batch 1, `inputChannels` channels); resolves to the NCHW output
   * (`c` channels: the image is the first three). Runs queue up.
   */
  run(input: Float32Array, h: number, w: number): Promise<{ data: Float32Array; c: number; h: number; w: number }> {
    if (input.length !== this.inputChannels * h * w)
      return Promise.reject(
        new Error(`the input has ${input.length} values, not ${this.inputChannels}×${h}×${w} (input channels × H × W)`),
      );
    const next = this.queue.then(() => this.runNow(input, h, w));
    this.queue = next.catch(() => undefined);
    return next;
  }

  private async runNow(
    input: Float32Array,
    h: number,
    w: number,
  ): Promise<{ data: Float32Array; c: number; h: number; w: number }> {
    const ort = this.ort;
    const feeds = { [this.inputName]: new ort.Tensor('float32', input, [1, this.inputChannels, h, w]) };
    const result = await this.session.run(feeds);
    const out = result[this.outputName];
    try {
      // gpu-buffer outputs are downloaded here; cpu outputs return their array
      const data = (await out.getData()) as Float32Array;
      const [, c, oh, ow] = out.dims as number[];
      if (!(c >= 3)) throw new Error(`the network outputs ${c} channels; the image is its first three`);
      return { data, c, h: oh, w: ow };
    } finally {
      out.dispose();
    }
  }

  dispose(): void {
    void this.session.release();
  }
}
