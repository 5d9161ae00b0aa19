/**
 * NnEnhancer: the viewer's Enhancer (see web/src/viewer/Enhancer.ts) backed by
 * an inference engine.
 *
 * Per frame and per view (one on a desktop, both eyes in XR): copy the splat
 * image to the output, then for each crop (centre tile, the box of each visible
 * person, or the fovea of each eye) crop → network → composite. The gl engine
 * runs inside the frame; the ort engines are asynchronous (their input has to
 * leave WebGL), so each view shows the latest finished result of its crops.
 *
 * Enhancement ms per eye: GPU time (EXT_disjoint_timer_query_webgl2) when the
 * extension exists, else CPU time bracketed by 1-pixel read-backs (gl.finish() does not
 * wait in Chromium).
 */
import type { WebGLRenderer } from 'three';
import {
  type HoleFill,
  type InputChannels,
  type OutputFilter,
  filterSigma,
  holeFillOf,
  inputChannelsOf,
  outputFilterOf,
} from '../model/metadata';
import { edgePx, fillRadius, type SplatParams } from '../splat/params';
import type { EnhanceFrame, Enhancer } from '../viewer/Enhancer';
import { type EngineProbe, chooseEngine, probeSummary } from './auto';
import { FillPasses } from './fill';
import { GlEngine, syncGpu } from './gl/engine';
import type { FloatFormat, GlTensor } from './gl/tensor';
import { decodeModel } from './onnx';
import { OrtEngine } from './ort/engine';
import { type CropMode, CropPasses, type CropSize, type Rect, cropRects, screenBox } from './pipeline';

export type EngineChoice = 'auto' | 'gl' | 'ort' | 'ort-wasm' | 'ort-webgpu';

export interface EnhancerOptions {
  /**
   * auto (default): time the engines on the tile and keep the fastest (auto.ts);
   * gl: own WebGL2 shaders; ort: onnxruntime-web, WebGPU else WASM
   */
  engine?: EngineChoice;
  crop?: CropMode;
  /** tile edge in pixels (default: the model's `tile` metadata, else 720) */
  tile?: number;
  /** gl engine activation textures (default float32) */
  precision?: FloatFormat;
  /**
   * world-space bounding boxes of the people in the scene (crop 'people'), and each one's density scale
   * (spacing.ts densityScale, its splats' u_density; 1 when absent) for the hole fill's radius
   */
  people?: () => { min: number[]; max: number[]; density?: number }[];
  name?: string;
}

interface ModelInfo {
  tile?: number;
  stride?: number;
  arch?: string;
  /** 3: the splat image's RGB; 4: RGB and its alpha, the splat code (default 3) */
  input_channels?: number;
  layout?: string;
  /** the reconstruction filter the composite applies (model/metadata.ts outputFilterOf) */
  filter?: unknown;
  /** the hole fill each crop gets before the network (model/metadata.ts holeFillOf) */
  fill?: unknown;
}

/** A pending or finished asynchronous (ort) result of one crop. */
interface AsyncSlot {
  rect: Rect;
  busy: boolean;
  /** finished output waiting for upload, then the uploaded tensor */
  pending: { data: Float32Array; c: number; h: number; w: number } | null;
  result: GlTensor | null;
  /** with a reconstruction filter: the splat codes of the pending and of the shown result's crops (their coverage) */
  pendingCode: GlTensor | null;
  resultCode: GlTensor | null;
  ms: number;
}

export class NnEnhancer implements Enhancer {
  readonly name: string;
  crop: CropMode;
  readonly size: CropSize;
  /** rolling enhancement ms per view (eye), for the stats overlay */
  readonly msPerEye: number[] = [];
  /** crops processed in the last frame */
  cropsLastFrame = 0;
  /** the last error of an asynchronous run, if any */
  lastError: string | null = null;
  /** engine=auto: the chosen engine and each candidate's ms; null when the engine was forced */
  engineProbe: EngineProbe | null = null;
  /** tests: set true and the next crop tensor (what the network is fed) is read back into lastCrop */
  captureCrop = false;
  /** the crop captured with captureCrop: NCHW floats, row 0 = top of the crop */
  lastCrop: { c: number; h: number; w: number; rect: Rect; data: Float32Array } | null = null;
  /** with a hole fill: the closing radius (px) of each view's crops in the last frame, 0 where none was filled */
  readonly fillRadii: number[] = [];
  /** with a reconstruction filter: the sigma (px) each view's composite used in the last frame (filterSigma) */
  readonly filterSigmas: number[] = [];
  private passes: CropPasses;
  private fillPasses: FillPasses | null;
  private timer: GpuTimer;
  private slots = new Map<string, AsyncSlot>();

  private constructor(
    private gl: WebGL2RenderingContext,
    readonly engineKind: string,
    private glEngine: GlEngine,
    private ort: OrtEngine | null,
    size: CropSize,
    private opts: EnhancerOptions,
    /** channels of the crop tensor the network takes: 3 (RGB) or 4 (RGB + splat code) */
    readonly inputChannels: InputChannels,
    filter: OutputFilter | null,
    /** the model's hole fill (metadata `fill`), applied to every crop before either engine */
    readonly fill: HoleFill | null,
  ) {
    this.size = size;
    this.crop = opts.crop ?? 'centre';
    this.name = `${opts.name ?? 'model'} (${engineKind})`;
    this.passes = new CropPasses(gl, filter);
    this.fillPasses = fill ? new FillPasses(gl) : null;
    this.timer = new GpuTimer(gl);
  }

  /** Decode the model, compile it for the tile (so an unsupported op fails here, with its name) and warm up. */
  static async create(
    gl: WebGL2RenderingContext,
    bytes: ArrayBuffer | Uint8Array,
    meta: ModelInfo,
    opts: EnhancerOptions = {},
  ): Promise<NnEnhancer> {
    const u8 = bytes instanceof Uint8Array ? bytes : new Uint8Array(bytes);
    const channels = inputChannelsOf(meta); // throws on a count the viewer cannot feed
    const filter = outputFilterOf(meta); // and on a filter it cannot apply
    const fill = holeFillOf(meta); // and on a fill
    const model = decodeModel(u8);
    const input = model.graph.inputs.find((i) => !model.graph.initializers.has(i.name));
    const dims = input?.shape ?? [];
    if (typeof dims[1] === 'number' && dims[1] > 0 && dims[1] !== channels)
      throw new Error(
        `the model's input has ${dims[1]} channels but its metadata says ${channels} (pointlift.input_channels)`,
      );
    const fixedH = typeof dims[2] === 'number' && dims[2] > 0 ? dims[2] : 0;
    const fixedW = typeof dims[3] === 'number' && dims[3] > 0 ? dims[3] : 0;
    if (fixedH && fixedH !== fixedW)
      throw new Error(`the model's input is fixed to ${fixedH}×${fixedW}; the viewer needs square tiles`);
    const stride = meta.stride && meta.stride > 0 ? meta.stride : 1;
    const tile = fixedH || Math.max(stride, Math.floor((opts.tile ?? meta.tile ?? 720) / stride) * stride);
    const size: CropSize = { tile, fixed: fixedH > 0, stride };
    // the gl engine also does the crop/composite textures' bookkeeping for the ort engines
    const glEngine = new GlEngine(gl, model, { precision: opts.precision, inputChannels: channels });
    const engine = opts.engine ?? 'auto';
    let ort: OrtEngine | null = null;
    let probe: EngineProbe | null = null;
    if (engine === 'auto') {
      ({ ort, probe } = await chooseEngine(glEngine, u8, tile));
    } else if (engine === 'gl') {
      glEngine.prepare(tile, tile); // compiles every pass; throws naming an unsupported op
      const warm = glEngine.pool.acquire(channels, tile, tile, glEngine.maxSize);
      glEngine.run(warm);
      glEngine.pool.release(warm);
    } else {
      const backend = engine === 'ort' ? 'auto' : engine === 'ort-webgpu' ? 'webgpu' : 'wasm';
      ort = await OrtEngine.create(u8, { backend, warmup: [tile, tile], inputChannels: channels });
    }
    const enhancer = new NnEnhancer(gl, ort ? ort.kind : 'gl', glEngine, ort, size, opts, channels, filter, fill);
    enhancer.engineProbe = probe;
    return enhancer;
  }

  /** The model's reconstruction filter, which the composite pass applies (null: none). */
  get filter(): OutputFilter | null {
    return this.passes.filter;
  }

  /** One line for the stats overlay: ms per eye and the engine. */
  statsLine(): string {
    const ms = this.msPerEye.map((m) => m.toFixed(1)).join(' / ');
    const auto = this.engineProbe ? `; auto: ${probeSummary(this.engineProbe)}` : '';
    return `enhance ${ms} ms per eye (${this.engineKind}, ${this.crop}, ${this.cropsLastFrame} crop${this.cropsLastFrame === 1 ? '' : 's'})${auto}`;
  }

  process(frame: EnhanceFrame): boolean {
    const gl = this.gl,
      r = frame.renderer;
    const src = textureOf(r, frame.input);
    r.setRenderTarget(frame.output);
    const outFbo = gl.getParameter(gl.FRAMEBUFFER_BINDING) as WebGLFramebuffer | null;
    const full: Rect = { x: 0, y: 0, w: frame.output.width, h: frame.output.height };
    const bg = frame.params.background;
    let shown = false;
    this.cropsLastFrame = 0;
    const byDistance = this.fill !== null || typeof this.passes.filter?.sigma === 'object';
    const people = this.crop === 'people' || byDistance ? (this.opts.people?.() ?? []) : [];
    try {
      this.timer.collect(this.msPerEye);
      this.passes.copy(src, outFbo, full);
      frame.views.forEach((view, eye) => {
        const vp: Rect = { x: view.viewport.x, y: view.viewport.y, w: view.viewport.z, h: view.viewport.w };
        const cam = view.camera;
        cam.updateMatrixWorld();
        const rects = cropRects(this.crop, vp, this.size, {
          projection: cam.projectionMatrix.elements,
          boxes: this.crop === 'people' ? this.peopleBoxes(cam, vp, people) : undefined,
        });
        this.cropsLastFrame += rects.length;
        const near = nearestPerson(cam, people);
        const radius = this.fillRadiusOf(cam, vp, near, frame.params);
        this.fillRadii[eye] = radius;
        const sigma = this.passes.filter ? filterSigma(this.passes.filter.sigma, near.dist) : 0;
        this.filterSigmas[eye] = sigma;
        const t = this.timer.begin(eye);
        rects.forEach((rect, k) => {
          if (this.ort) {
            if (this.runAsync(`${eye}:${k}`, src, rect, vp, bg, outFbo, radius, sigma)) shown = true;
            return;
          }
          const input = this.cropTensor(src, rect, vp, bg, radius);
          this.keepCrop(input, rect);
          const out = this.glEngine.run(input);
          const code = this.codeOf(src, rect, vp);
          this.passes.compositeInto(outFbo, out, rect, vp, code ?? undefined, sigma);
          this.glEngine.pool.release(input);
          if (code) this.glEngine.pool.release(code);
          shown = true;
        });
        this.timer.end(t, eye, this.msPerEye);
        if (this.ort) {
          // the asynchronous inference, not the crop read-back, is what an eye waits for
          let ms = 0;
          rects.forEach((_, k) => {
            ms += this.slots.get(`${eye}:${k}`)?.ms ?? 0;
          });
          if (ms > 0) this.msPerEye[eye] = ms;
        }
      });
    } finally {
      r.resetState();
    }
    return shown || this.ort === null;
  }

  /** Start an ort run for this crop when none is in flight; composite its latest result. */
  private runAsync(
    key: string,
    src: WebGLTexture,
    rect: Rect,
    vp: Rect,
    bg: [number, number, number],
    outFbo: WebGLFramebuffer | null,
    radius: number,
    sigma: number,
  ): boolean {
    const e = this.glEngine;
    let slot = this.slots.get(key);
    if (slot && (slot.rect.w !== rect.w || slot.rect.h !== rect.h) && !slot.busy) {
      for (const t of [slot.result, slot.resultCode, slot.pendingCode]) if (t) e.pool.release(t);
      slot = undefined;
    }
    if (!slot) {
      slot = { rect, busy: false, pending: null, result: null, pendingCode: null, resultCode: null, ms: 0 };
      this.slots.set(key, slot);
    }
    if (!slot.busy) {
      const input = this.cropTensor(src, rect, vp, bg, radius);
      const data = e.read(input); // the cost of leaving WebGL
      this.keepCrop(input, rect, data);
      e.pool.release(input);
      const kept = this.codeOf(src, rect, vp); // the coverage its result is filtered with
      slot.busy = true;
      const s = slot,
        t0 = performance.now();
      this.ort!.run(data, rect.h, rect.w)
        .then((y) => {
          // uploaded by the next process() call, inside the frame (the renderer's GL state is reset there)
          s.pending = y;
          s.pendingCode = kept;
          s.ms = performance.now() - t0;
        })
        .catch((err: Error) => {
          this.lastError = err.message;
          if (kept) e.pool.release(kept);
          console.error('ort enhancement failed', err);
        })
        .finally(() => {
          s.busy = false;
          s.rect = rect;
        });
    }
    if (slot.pending) {
      const y = slot.pending;
      slot.pending = null;
      if (slot.result) e.pool.release(slot.result);
      if (slot.resultCode) e.pool.release(slot.resultCode);
      slot.result = e.upload(y.data, y.c, y.h, y.w);
      slot.resultCode = slot.pendingCode;
      slot.pendingCode = null;
    }
    if (!slot.result) return false;
    this.passes.compositeInto(outFbo, slot.result, slot.rect, vp, slot.resultCode ?? undefined, sigma);
    return true;
  }

  /**
   * The tensor the network is fed for the crop `rect` (release it to the pool): cropped, and with a hole
   * fill (`radius` > 0) cropped with its splat code, whatever the graph takes, then filled.
   */
  private cropTensor(src: WebGLTexture, rect: Rect, vp: Rect, bg: [number, number, number], radius: number): GlTensor {
    const pool = this.glEngine.pool,
      max = this.glEngine.maxSize;
    const input = pool.acquire(this.inputChannels, rect.h, rect.w, max);
    if (!this.fillPasses || radius <= 0) {
      this.passes.cropInto(src, rect, vp, bg, input);
      return input;
    }
    const raw = pool.acquire(4, rect.h, rect.w, max);
    this.passes.cropInto(src, rect, vp, bg, raw);
    this.fillPasses.run(raw, radius, input);
    pool.release(raw);
    return input;
  }

  /**
   * The hole fill's radius for a view (splat.fill.fill_radius): `close` x the splat's edge in pixels at the
   * nearest person's distance, drawn at their density scale; 0 without a fill or without people (no coverage:
   * nothing to close).
   */
  private fillRadiusOf(
    cam: EnhanceFrame['views'][number]['camera'],
    vp: Rect,
    near: { dist: number; density: number },
    params: SplatParams,
  ): number {
    if (!this.fill || !(near.dist > 0 && near.dist < Infinity)) return 0;
    const focal = (cam.projectionMatrix.elements[5] * vp.h) / 2;
    return fillRadius(this.fill.close, edgePx(params, near.dist, near.density, focal));
  }

  /** With a reconstruction filter: the splat code of this crop (a 1-channel tensor to release), else null. */
  private codeOf(src: WebGLTexture, rect: Rect, vp: Rect): GlTensor | null {
    if (!this.passes.filter) return null;
    const code = this.glEngine.pool.acquire(1, rect.h, rect.w, this.glEngine.maxSize);
    this.passes.codeInto(src, rect, vp, code);
    return code;
  }

  /** With captureCrop set: keep this crop tensor (`data` when already read back) in lastCrop. */
  private keepCrop(t: GlTensor, rect: Rect, data?: Float32Array): void {
    if (!this.captureCrop) return;
    this.captureCrop = false;
    this.lastCrop = { c: t.c, h: t.h, w: t.w, rect, data: data ? data.slice() : this.glEngine.read(t) };
  }

  private peopleBoxes(
    cam: EnhanceFrame['views'][number]['camera'],
    vp: Rect,
    boxes: { min: number[]; max: number[] }[],
  ): Rect[] {
    const vpM = cam.projectionMatrix.clone().multiply(cam.matrixWorldInverse).elements;
    const out: Rect[] = [];
    for (const b of boxes) {
      const corners: number[][] = [];
      for (let i = 0; i < 8; i++)
        corners.push([i & 1 ? b.max[0] : b.min[0], i & 2 ? b.max[1] : b.min[1], i & 4 ? b.max[2] : b.min[2]]);
      const s = screenBox(corners, vpM, vp);
      if (s) out.push(s);
    }
    return out;
  }

  setSize(): void {
    /* crops follow the viewports each frame; textures are pooled by size */
  }

  dispose(): void {
    this.passes.dispose();
    this.fillPasses?.dispose();
    this.timer.dispose();
    this.glEngine.dispose();
    this.ort?.dispose();
    this.slots.clear();
  }
}

/** The WebGLTexture behind a three.js render target (uploaded on first use). */
function textureOf(r: WebGLRenderer, target: EnhanceFrame['input']): WebGLTexture {
  const props = r.properties.get(target.texture) as { __webglTexture?: WebGLTexture };
  if (!props.__webglTexture) r.initRenderTarget?.(target);
  const tex = (r.properties.get(target.texture) as { __webglTexture?: WebGLTexture }).__webglTexture;
  if (!tex) throw new Error('the splat render target has no texture yet');
  return tex;
}

/** Per-eye timing: GPU timer queries when available, else CPU time between GPU syncs. */
class GpuTimer {
  private ext: { TIME_ELAPSED_EXT: number; GPU_DISJOINT_EXT: number } | null;
  private pending: { q: WebGLQuery; eye: number }[] = [];
  private t0 = 0;

  constructor(private gl: WebGL2RenderingContext) {
    this.ext = gl.getExtension('EXT_disjoint_timer_query_webgl2') as GpuTimer['ext'];
  }

  begin(eye: number): WebGLQuery | null {
    const gl = this.gl;
    if (this.ext) {
      const q = gl.createQuery()!;
      gl.beginQuery(this.ext.TIME_ELAPSED_EXT, q);
      this.pending.push({ q, eye });
      return q;
    }
    syncGpu(gl); // the splats of this frame are not enhancement time
    this.t0 = performance.now();
    return null;
  }

  end(q: WebGLQuery | null, eye: number, out: number[]): void {
    const gl = this.gl;
    if (this.ext && q) {
      gl.endQuery(this.ext.TIME_ELAPSED_EXT);
      return;
    }
    syncGpu(gl);
    smooth(out, eye, performance.now() - this.t0);
  }

  /** Fold finished queries into `out` (queries finish frames later). */
  collect(out: number[]): void {
    if (!this.ext) return;
    const gl = this.gl;
    const disjoint = gl.getParameter(this.ext.GPU_DISJOINT_EXT);
    while (this.pending.length) {
      const { q, eye } = this.pending[0];
      if (!gl.getQueryParameter(q, gl.QUERY_RESULT_AVAILABLE)) break;
      if (!disjoint) smooth(out, eye, gl.getQueryParameter(q, gl.QUERY_RESULT) / 1e6);
      gl.deleteQuery(q);
      this.pending.shift();
    }
  }

  dispose(): void {
    for (const { q } of this.pending) this.gl.deleteQuery(q);
    this.pending = [];
  }
}

function smooth(out: number[], eye: number, ms: number): void {
  out[eye] = out[eye] === undefined ? ms : out[eye] * 0.8 + ms * 0.2;
}

/**
 * The person nearest the eye of `cam`: the distance from it to the middle of their box (as center_of) and their
 * density scale, what the hole fill's radius and a filter's sigma by distance read; Infinity without people.
 */
export function nearestPerson(
  cam: { matrixWorld: { elements: ArrayLike<number> } },
  people: { min: number[]; max: number[]; density?: number }[],
): { dist: number; density: number } {
  const e = cam.matrixWorld.elements;
  let dist = Infinity,
    density = 1;
  for (const b of people) {
    const d = Math.hypot(
      (b.min[0] + b.max[0]) / 2 - e[12],
      (b.min[1] + b.max[1]) / 2 - e[13],
      (b.min[2] + b.max[2]) / 2 - e[14],
    );
    if (d < dist) {
      dist = d;
      density = b.density ?? 1;
    }
  }
  return { dist, density };
}
