/**
 * The gl engine: pointlift's own WebGL2 inference of an exported ONNX network.
 *
 * The graph (graph.ts) becomes a list of fragment-shader passes over float
 * textures; weights are uploaded once as textures, intermediate textures come
 * from a pool, and input and output are GlTensors (textures), so a frame never
 * leaves the GPU. Plans are compiled per input size and cached.
 */
import { type Act, type Plan, type Step, planGraph } from '../graph';
import type { Model } from '../onnx';
import {
  VERTEX,
  type Shape,
  affineBody,
  binaryBody,
  concatBody,
  convBody,
  depthToSpaceBody,
  fragment,
  normBody,
  padBody,
  reduceBody,
  resizeBody,
  spaceToDepthBody,
  unaryBody,
} from './shaders';
import { type FloatFormat, type GlTensor, TexturePool, layoutFor, packNCHW, setNearest, unpackNCHW } from './tensor';

export interface GlEngineOptions {
  /** texture format of activations: float32 (exact) or float16 (half the bandwidth) */
  precision?: FloatFormat;
  /**
   * where conv weights live: 'texture' (default: one draw per conv; measured 1.9× faster than
   * uniform blocks on SwiftShader) or 'uniform' blocks (one draw per output group)
   */
  weights?: 'uniform' | 'texture';
  /** time every pass (a read-back after each; slow) into GlEngine.lastProfile */
  profile?: boolean;
  /** channels of the network's input: 3 (RGB, default) or 4 (RGB + splat code; model metadata `input_channels`) */
  inputChannels?: number;
}

interface Pass {
  label: string;
  prog: WebGLProgram;
  srcs: number[];
  consts: WebGLTexture[];
  dst: Act;
  /** conv weights per output group in a uniform buffer: one draw per group, block `bytes` at og × `stride` */
  ubo?: { buf: WebGLBuffer; stride: number; bytes: number };
}

interface Compiled {
  passes: Pass[];
  input: Act;
  output: Act;
  lastUse: Map<number, number>;
  plan: Plan;
}

const REDUCE_BLOCK = 8;

/** Throws a readable Error when this WebGL2 context cannot render to float textures. */
export function floatSupport(gl: WebGL2RenderingContext, want: FloatFormat = 'float32'): FloatFormat {
  if (gl.getExtension('EXT_color_buffer_float')) return want;
  if (gl.getExtension('EXT_color_buffer_half_float')) return 'float16';
  throw new Error(
    'this GPU/browser cannot render to float textures (no EXT_color_buffer_float); the gl engine needs it',
  );
}

export class GlEngine {
  readonly kind = 'gl';
  readonly pool: TexturePool;
  readonly maxSize: number;
  private vao: WebGLVertexArrayObject;
  private vs: WebGLShader;
  private programs = new Map<string, WebGLProgram>();
  private plans = new Map<string, Compiled>();
  private constTextures: WebGLTexture[] = [];
  private lastOutput: GlTensor | null = null;
  private buffers: WebGLBuffer[] = [];
  private maxUniformBlock: number;
  /** conv weights from uniform blocks rather than textures */
  readonly useUbo: boolean;
  /** with opts.profile: ms per pass label (op) summed over the last run */
  lastProfile: Record<string, number> = {};
  /** channels of the input tensor run() takes (the output has its own: the image is its first three) */
  readonly inputChannels: number;

  constructor(
    readonly gl: WebGL2RenderingContext,
    readonly model: Model,
    private opts: GlEngineOptions = {},
  ) {
    const format = floatSupport(gl, opts.precision ?? 'float32');
    this.pool = new TexturePool(gl, format);
    this.maxSize = gl.getParameter(gl.MAX_TEXTURE_SIZE);
    this.vao = gl.createVertexArray()!;
    this.vs = this.shader(gl.VERTEX_SHADER, VERTEX);
    this.maxUniformBlock = gl.getParameter(gl.MAX_UNIFORM_BLOCK_SIZE);
    this.useUbo = opts.weights === 'uniform';
    this.inputChannels = opts.inputChannels ?? 3;
  }

  /** Compile (or fetch) the plan for an H×W input; throws UnsupportedOpError for ops it cannot run. */
  prepare(height: number, width: number): Plan {
    return this.compiled(height, width).plan;
  }

  /**
   * Run the network on `input` (`inputChannels` channels, NCHW layout of tensor.ts). The
   * returned tensor stays valid until the next run().
   */
  run(input: GlTensor): GlTensor {
    const gl = this.gl;
    if (input.c !== this.inputChannels)
      throw new Error(`the network takes ${this.inputChannels} input channels, not ${input.c}`);
    const cp = this.compiled(input.h, input.w);
    if (this.lastOutput) {
      this.pool.release(this.lastOutput);
      this.lastOutput = null;
    }
    this.beginPasses();
    const live = new Map<number, GlTensor>([[cp.input.id, input]]);
    const profile = this.opts.profile;
    if (profile) {
      syncGpu(gl);
      this.lastProfile = {};
    }
    cp.passes.forEach((pass, i) => {
      const t0 = profile ? performance.now() : 0;
      const out = this.pool.acquire(pass.dst.c, pass.dst.h, pass.dst.w, this.maxSize);
      gl.bindFramebuffer(gl.FRAMEBUFFER, out.fbo);
      gl.viewport(0, 0, out.texW, out.texH);
      gl.useProgram(pass.prog);
      let unit = 0;
      for (const id of pass.srcs) {
        gl.activeTexture(gl.TEXTURE0 + unit++);
        gl.bindTexture(gl.TEXTURE_2D, live.get(id)!.tex);
      }
      for (const t of pass.consts) {
        gl.activeTexture(gl.TEXTURE0 + unit++);
        gl.bindTexture(gl.TEXTURE_2D, t);
      }
      if (pass.ubo) {
        const { buf, stride, bytes } = pass.ubo;
        for (let og = 0; og < out.c4; og++) {
          gl.bindBufferRange(gl.UNIFORM_BUFFER, 0, buf, og * stride, bytes);
          gl.viewport((og % out.cols) * out.w, Math.floor(og / out.cols) * out.h, out.w, out.h);
          gl.drawArrays(gl.TRIANGLES, 0, 3);
        }
      } else gl.drawArrays(gl.TRIANGLES, 0, 3);
      if (profile) {
        syncGpu(gl);
        this.lastProfile[pass.label] = (this.lastProfile[pass.label] ?? 0) + performance.now() - t0;
      }
      live.set(pass.dst.id, out);
      for (const id of new Set(pass.srcs)) {
        if (cp.lastUse.get(id) === i && id !== cp.input.id && id !== cp.output.id) {
          this.pool.release(live.get(id)!);
          live.delete(id);
        }
      }
    });
    gl.activeTexture(gl.TEXTURE0);
    gl.bindVertexArray(null);
    const result = live.get(cp.output.id)!;
    if (result !== input) this.lastOutput = result;
    return result;
  }

  /** Upload an NCHW float array as a tensor (tests, CPU-side inputs). Release it with pool.release. */
  upload(data: Float32Array, c: number, h: number, w: number): GlTensor {
    const gl = this.gl;
    const t = this.pool.acquire(c, h, w, this.maxSize, gl.RGBA32F);
    resetUnpack(gl);
    gl.bindTexture(gl.TEXTURE_2D, t.tex);
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, t.texW, t.texH, gl.RGBA, gl.FLOAT, packNCHW(data, c, h, w, t));
    return t;
  }

  /** Read a tensor back as NCHW floats (tests and the CPU engines' bridge). */
  read(t: GlTensor): Float32Array {
    const gl = this.gl;
    const buf = new Float32Array(t.texW * t.texH * 4);
    gl.bindFramebuffer(gl.FRAMEBUFFER, t.fbo);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    gl.pixelStorei(gl.PACK_ALIGNMENT, 4);
    gl.readPixels(0, 0, t.texW, t.texH, gl.RGBA, gl.FLOAT, buf);
    return unpackNCHW(buf, t.c, t.h, t.w, t);
  }

  /**
   * Free the network (programs, weights, compiled plans) but keep the texture
   * pool: when another engine runs the network, the crop passes still use it.
   */
  releaseNetwork(): void {
    const gl = this.gl;
    if (this.lastOutput) {
      this.pool.release(this.lastOutput);
      this.lastOutput = null;
    }
    for (const t of this.constTextures) gl.deleteTexture(t);
    for (const b of this.buffers) gl.deleteBuffer(b);
    for (const p of this.programs.values()) gl.deleteProgram(p);
    this.constTextures = [];
    this.buffers = [];
    this.programs.clear();
    this.plans.clear();
  }

  dispose(): void {
    const gl = this.gl;
    this.pool.dispose();
    for (const t of this.constTextures) gl.deleteTexture(t);
    for (const b of this.buffers) gl.deleteBuffer(b);
    for (const p of this.programs.values()) gl.deleteProgram(p);
    gl.deleteShader(this.vs);
    gl.deleteVertexArray(this.vao);
    this.programs.clear();
    this.plans.clear();
  }

  /** GL state every pass relies on (the viewer's renderer may have left anything bound). */
  private beginPasses(): void {
    const gl = this.gl;
    for (const cap of [
      gl.BLEND,
      gl.DEPTH_TEST,
      gl.STENCIL_TEST,
      gl.SCISSOR_TEST,
      gl.CULL_FACE,
      gl.POLYGON_OFFSET_FILL,
      gl.SAMPLE_ALPHA_TO_COVERAGE,
      gl.SAMPLE_COVERAGE,
      gl.RASTERIZER_DISCARD,
    ])
      gl.disable(cap);
    gl.colorMask(true, true, true, true);
    gl.bindVertexArray(this.vao);
  }

  private compiled(h: number, w: number): Compiled {
    const key = `${h}x${w}`;
    let cp = this.plans.get(key);
    if (!cp) {
      cp = this.compile(planGraph(this.model, h, w, this.inputChannels));
      this.plans.set(key, cp);
    }
    return cp;
  }

  private compile(plan: Plan): Compiled {
    const passes: Pass[] = [];
    let tmpId = 1 << 20;
    const tmp = (c: number, h: number, w: number): Act => ({ id: tmpId++, c, h, w });
    for (const step of plan.steps) this.passesFor(step, passes, tmp);
    const lastUse = new Map<number, number>();
    passes.forEach((p, i) => {
      for (const id of p.srcs) lastUse.set(id, i);
    });
    return { passes, input: plan.input, output: plan.output, lastUse, plan };
  }

  private pass(label: string, src: string, srcs: Act[], consts: WebGLTexture[], dst: Act): Pass {
    return { label, prog: this.program(src, srcs.length, consts.length), srcs: srcs.map((a) => a.id), consts, dst };
  }

  private passesFor(s: Step, out: Pass[], tmp: (c: number, h: number, w: number) => Act): void {
    const M = this.maxSize;
    const ident = { fn: 'identity' } as const;
    switch (s.op) {
      case 'conv': {
        const oc = s.y.c,
          ic = s.x.c,
          ocg = oc / s.group,
          icg = ic / s.group;
        const grouped = s.group > 1;
        const { data, width, height, ign } = this.convWeights(s.weight, oc, icg, s.kh, s.kw, s.group);
        const bias = this.channelTexture(s.bias ?? new Float32Array(oc), oc);
        const ubo = this.useUbo ? this.weightBuffer(data, height / ign) : null;
        const body = convBody({
          x: s.x,
          y: s.y,
          kh: s.kh,
          kw: s.kw,
          stride: s.stride,
          dilation: s.dilation,
          pads: s.pads,
          padMode: s.padMode,
          padValue: s.padValue,
          ocg,
          icg,
          ign,
          grouped,
          ubo: !!ubo,
        });
        if (ubo) {
          const p = this.pass(`Conv${s.kh}x${s.kw}`, fragment(s.y, [s.x], 1, body, s.act, M), [s.x], [bias], s.y);
          out.push({ ...p, ubo });
        } else {
          const wt = this.constTexture(data, width, height);
          out.push(this.pass(`Conv${s.kh}x${s.kw}`, fragment(s.y, [s.x], 2, body, s.act, M), [s.x], [wt, bias], s.y));
        }
        return;
      }
      case 'unary':
        out.push(this.pass(s.act.fn, fragment(s.y, [s.x], 0, unaryBody(), s.act, M), [s.x], [], s.y));
        return;
      case 'binary': {
        const consts = s.bConst ? [this.channelTexture(s.bConst, s.a.c)] : [];
        const ins = s.b ? [s.a, s.b] : [s.a];
        out.push(
          this.pass(
            s.fn,
            fragment(s.y, ins, consts.length, binaryBody(s.fn, !!s.bConst, s.constFirst), s.act, M),
            ins,
            consts,
            s.y,
          ),
        );
        return;
      }
      case 'concat':
        out.push(this.pass('Concat', fragment(s.y, s.xs, 0, concatBody(s.xs), ident, M), s.xs, [], s.y));
        return;
      case 'pad':
        out.push(
          this.pass('Pad', fragment(s.y, [s.x], 0, padBody(s.x, s.pads, s.mode, s.value), ident, M), [s.x], [], s.y),
        );
        return;
      case 'resize':
        out.push(
          this.pass(
            'Resize',
            fragment(s.y, [s.x], 0, resizeBody(s.x, s.y, s.mode, s.coord, s.nearest, s.scaleH, s.scaleW), ident, M),
            [s.x],
            [],
            s.y,
          ),
        );
        return;
      case 'depthToSpace':
        out.push(
          this.pass(
            'DepthToSpace',
            fragment(s.y, [s.x], 0, depthToSpaceBody(s.y, s.block, s.mode), ident, M),
            [s.x],
            [],
            s.y,
          ),
        );
        return;
      case 'spaceToDepth':
        out.push(
          this.pass(
            'SpaceToDepth',
            fragment(s.y, [s.x], 0, spaceToDepthBody(s.x, s.y, s.block, s.mode), ident, M),
            [s.x],
            [],
            s.y,
          ),
        );
        return;
      case 'affine': {
        const k = [this.channelTexture(s.scale, s.x.c), this.channelTexture(s.bias, s.x.c)];
        out.push(this.pass('BatchNormalization', fragment(s.y, [s.x], 2, affineBody(), s.act, M), [s.x], k, s.y));
        return;
      }
      case 'instanceNorm': {
        const n = s.x.h * s.x.w;
        // hierarchical block sums down to 1×1 per channel: first Σx, then Σ(x − mean)²
        const chain = (first: (dst: Act) => Pass): Act => {
          let h = Math.ceil(s.x.h / REDUCE_BLOCK),
            w = Math.ceil(s.x.w / REDUCE_BLOCK);
          let cur = tmp(s.x.c, h, w);
          out.push(first(cur));
          while (cur.h > 1 || cur.w > 1) {
            h = Math.ceil(cur.h / REDUCE_BLOCK);
            w = Math.ceil(cur.w / REDUCE_BLOCK);
            const next = tmp(s.x.c, h, w);
            out.push(
              this.pass(
                'ReduceSum',
                fragment(next, [cur], 0, reduceBody(cur, REDUCE_BLOCK, null), ident, M),
                [cur],
                [],
                next,
              ),
            );
            cur = next;
          }
          return cur;
        };
        const sum = chain((dst) =>
          this.pass(
            'ReduceSum',
            fragment(dst, [s.x], 0, reduceBody(s.x, REDUCE_BLOCK, null), ident, M),
            [s.x],
            [],
            dst,
          ),
        );
        const dev = chain((dst) =>
          this.pass(
            'ReduceVar',
            fragment(dst, [s.x, sum], 0, reduceBody(s.x, REDUCE_BLOCK, n), ident, M),
            [s.x, sum],
            [],
            dst,
          ),
        );
        const k = [this.channelTexture(s.scale, s.x.c), this.channelTexture(s.bias, s.x.c)];
        out.push(
          this.pass(
            'InstanceNormalization',
            fragment(s.y, [s.x, sum, dev], 2, normBody(n, s.eps), s.act, M),
            [s.x, sum, dev],
            k,
            s.y,
          ),
        );
        return;
      }
    }
  }

  /** Conv weights as mat4 blocks: texel (tap*4 + j, og*ign + k) = weights of input lane j → 4 output lanes. */
  private convWeights(
    w: Float32Array,
    oc: number,
    icg: number,
    kh: number,
    kw: number,
    group: number,
  ): { data: Float32Array; width: number; height: number; ign: number } {
    const oc4 = Math.ceil(oc / 4),
      ocg = oc / group,
      ic = icg * group;
    const igStart = (og: number) => Math.floor((Math.floor((og * 4) / ocg) * icg) / 4);
    let ign = 0;
    if (group === 1) ign = Math.ceil(ic / 4);
    else {
      for (let og = 0; og < oc4; og++) {
        const last = Math.min(oc, og * 4 + 4) - 1;
        const end = Math.ceil(((Math.floor(last / ocg) + 1) * icg) / 4);
        ign = Math.max(ign, end - igStart(og));
      }
    }
    const taps = kh * kw,
      width = taps * 4,
      height = oc4 * ign;
    if (width > this.maxSize || height > this.maxSize)
      throw new Error(`a conv of ${oc}×${ic}×${kh}×${kw} exceeds the texture limit`);
    const data = new Float32Array(width * height * 4);
    for (let og = 0; og < oc4; og++) {
      const start = group === 1 ? 0 : igStart(og);
      for (let k = 0; k < ign; k++) {
        const row = og * ign + k;
        for (let j = 0; j < 4; j++) {
          const icAll = (start + k) * 4 + j;
          if (icAll >= ic) continue;
          for (let lane = 0; lane < 4; lane++) {
            const o = og * 4 + lane;
            if (o >= oc) continue;
            const gi = Math.floor(o / ocg),
              local = icAll - gi * icg;
            if (local < 0 || local >= icg) continue; // input channel outside this output's group
            for (let t = 0; t < taps; t++) {
              data[(row * width + t * 4 + j) * 4 + lane] = w[(o * icg + local) * taps + t];
            }
          }
        }
      }
    }
    return { data, width, height, ign };
  }

  /**
   * The weight rows of each of `groups` output groups as one uniform
   * buffer, a block per group at the required offset alignment; null when a block is too big.
   */
  private weightBuffer(data: Float32Array, groups: number): Pass['ubo'] | null {
    const gl = this.gl;
    const per = data.length / groups; // floats per output group
    const bytes = per * 4;
    if (bytes > this.maxUniformBlock) return null;
    const align = gl.getParameter(gl.UNIFORM_BUFFER_OFFSET_ALIGNMENT) as number;
    const stride = Math.ceil(bytes / align) * align;
    const packed = new Float32Array((stride / 4) * groups);
    for (let g = 0; g < groups; g++) packed.set(data.subarray(g * per, (g + 1) * per), (g * stride) / 4);
    const buf = gl.createBuffer()!;
    gl.bindBuffer(gl.UNIFORM_BUFFER, buf);
    gl.bufferData(gl.UNIFORM_BUFFER, packed, gl.STATIC_DRAW);
    gl.bindBuffer(gl.UNIFORM_BUFFER, null);
    this.buffers.push(buf);
    return { buf, stride, bytes };
  }

  /** A per-channel vector as a (C/4)×1 RGBA texture. */
  private channelTexture(v: Float32Array, c: number): WebGLTexture {
    const c4 = Math.ceil(c / 4),
      data = new Float32Array(c4 * 4);
    data.set(v.subarray(0, c));
    return this.constTexture(data, c4, 1);
  }

  private constTexture(data: Float32Array, w: number, h: number): WebGLTexture {
    const gl = this.gl;
    const tex = gl.createTexture()!;
    gl.bindTexture(gl.TEXTURE_2D, tex);
    resetUnpack(gl);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, w, h, 0, gl.RGBA, gl.FLOAT, data);
    setNearest(gl);
    this.constTextures.push(tex);
    return tex;
  }

  private shader(type: number, src: string): WebGLShader {
    const gl = this.gl;
    const sh = gl.createShader(type)!;
    gl.shaderSource(sh, src);
    gl.compileShader(sh);
    if (!gl.getShaderParameter(sh, gl.COMPILE_STATUS)) {
      const log = gl.getShaderInfoLog(sh);
      gl.deleteShader(sh);
      throw new Error(`gl engine shader failed to compile: ${log}\n${src}`);
    }
    return sh;
  }

  private program(src: string, nIn: number, nConst: number): WebGLProgram {
    const cached = this.programs.get(src);
    if (cached) return cached;
    const gl = this.gl;
    const fs = this.shader(gl.FRAGMENT_SHADER, src);
    const prog = gl.createProgram()!;
    gl.attachShader(prog, this.vs);
    gl.attachShader(prog, fs);
    gl.linkProgram(prog);
    gl.deleteShader(fs);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) {
      throw new Error(`gl engine program failed to link: ${gl.getProgramInfoLog(prog)}`);
    }
    gl.useProgram(prog);
    for (let i = 0; i < nIn; i++) gl.uniform1i(gl.getUniformLocation(prog, `u_x${i}`), i);
    for (let i = 0; i < nConst; i++) gl.uniform1i(gl.getUniformLocation(prog, `u_k${i}`), nIn + i);
    const block = gl.getUniformBlockIndex(prog, 'W');
    if (block !== gl.INVALID_INDEX) gl.uniformBlockBinding(prog, block, 0);
    this.programs.set(src, prog);
    return prog;
  }
}

/**
 * Wait until the GPU has finished everything issued so far: a 1-pixel read-back of the
 * bound framebuffer (gl.finish() returns early in Chromium, whose GPU runs in another process).
 */
export function syncGpu(gl: WebGL2RenderingContext): void {
  const fb = gl.getParameter(gl.FRAMEBUFFER_BINDING) as WebGLFramebuffer | null;
  if (!fb) {
    gl.finish();
    return;
  }
  const type = gl.getParameter(gl.IMPLEMENTATION_COLOR_READ_TYPE) as number;
  const format = gl.getParameter(gl.IMPLEMENTATION_COLOR_READ_FORMAT) as number;
  gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
  const px = type === gl.FLOAT ? new Float32Array(4) : type === gl.UNSIGNED_BYTE ? new Uint8Array(4) : null;
  if (px && format === gl.RGBA) gl.readPixels(0, 0, 1, 1, gl.RGBA, type, px);
  else gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.FLOAT, new Float32Array(4));
}

/** Pixel-store state for uploads of raw float data (three.js may leave FLIP_Y etc. set). */
export function resetUnpack(gl: WebGL2RenderingContext): void {
  gl.bindBuffer(gl.PIXEL_UNPACK_BUFFER, null);
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 4);
  gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_ROW_LENGTH, 0);
  gl.pixelStorei(gl.UNPACK_SKIP_ROWS, 0);
  gl.pixelStorei(gl.UNPACK_SKIP_PIXELS, 0);
}

export { layoutFor };
export type { Shape };
