/**
 * The enhancement pipeline's pieces: where to crop (pure geometry, unit-tested)
 * and the two GL passes around the network — crop (splat render target →
 * float tensor, rows flipped to image order, outside the eye's viewport filled
 * with the background: RGB for a 3-channel model, RGB + the splat code the splat
 * pass wrote into alpha for a 4-channel one, code 0 outside) and composite
 * (the output's first three channels → the output target, inside the crop ∩ viewport;
 * for a model with a reconstruction filter, filtered first over the pixels where the crop's
 * splat code shows a splat, as nn.arch.apply_filter does: the graph leaves that to the viewer;
 * a code pass crops the code for it).
 */
import type { OutputFilter } from '../model/metadata';
import { VERTEX } from './gl/shaders';
import type { GlTensor } from './gl/tensor';

/** Pixel rectangle in a render target, GL convention: x, y from the bottom-left. */
export interface Rect {
  x: number;
  y: number;
  w: number;
  h: number;
}

export type CropMode = 'centre' | 'people' | 'fovea';
export const CROP_MODES: CropMode[] = ['centre', 'people', 'fovea'];

export interface CropSize {
  /** tile edge the model runs at (the paper's 720) */
  tile: number;
  /** true when the model's input H×W is fixed: every crop is exactly tile × tile */
  fixed: boolean;
  /** H and W must be multiples of this (model metadata `stride`) */
  stride: number;
}

const snapDown = (v: number, s: number) => Math.max(s, Math.floor(v / s) * s);
const snapUp = (v: number, s: number) => Math.max(s, Math.ceil(v / s) * s);

/**
 * Crop sizes for boxes come from a few buckets (each one a compiled plan in the gl
 * engine), so a person walking about does not compile shaders every frame.
 */
const BUCKETS = [32, 64, 96, 128, 192, 256, 384, 512, 768, 1024, 1536, 2048];
function bucket(v: number, stride: number): number {
  const b = BUCKETS.find((x) => x >= v) ?? v;
  return snapUp(b, stride);
}

/** A w×h rect centred at (cx, cy), kept inside the viewport when it fits. */
function centred(cx: number, cy: number, w: number, h: number, vp: Rect): Rect {
  let x = Math.round(cx - w / 2),
    y = Math.round(cy - h / 2);
  if (w <= vp.w) x = Math.min(Math.max(x, vp.x), vp.x + vp.w - w);
  if (h <= vp.h) y = Math.min(Math.max(y, vp.y), vp.y + vp.h - h);
  return { x, y, w, h };
}

/** The square tile for a viewport: the tile edge, or the largest stride multiple that fits when shapes are free. */
function tileFor(vp: Rect, size: CropSize): [number, number] {
  if (size.fixed) return [size.tile, size.tile];
  return [snapDown(Math.min(size.tile, vp.w), size.stride), snapDown(Math.min(size.tile, vp.h), size.stride)];
}

/**
 * Screen point where an eye looks straight ahead: the principal point of its
 * projection (three.js column-major elements), in viewport pixels.
 */
export function principalPoint(projection: ArrayLike<number>, vp: Rect): [number, number] {
  // clip of view-space (0, 0, -1): x = -e[8], y = -e[9], w = -e[11] (= 1 for a perspective)
  const w = -projection[11] || 1;
  const nx = -projection[8] / w,
    ny = -projection[9] / w;
  return [vp.x + ((nx + 1) / 2) * vp.w, vp.y + ((ny + 1) / 2) * vp.h];
}

/**
 * The crops of one view.
 *  - centre: one tile in the middle of the viewport (the paper's fixed crop);
 *  - fovea:  one tile around the eye's principal point (where it looks straight ahead);
 *  - people: one crop per screen box (pixels, GL convention), grown by a margin and
 *            rounded up to a size bucket; at most a tile per side (a fixed-size model gets
 *            exactly a tile centred on the box).
 */
export function cropRects(
  mode: CropMode,
  vp: Rect,
  size: CropSize,
  opts: { projection?: ArrayLike<number>; boxes?: Rect[]; margin?: number } = {},
): Rect[] {
  const [tw, th] = tileFor(vp, size);
  if (mode === 'centre' || (mode === 'fovea' && !opts.projection)) {
    return [centred(vp.x + vp.w / 2, vp.y + vp.h / 2, tw, th, vp)];
  }
  if (mode === 'fovea') {
    const [cx, cy] = principalPoint(opts.projection!, vp);
    return [centred(cx, cy, tw, th, vp)];
  }
  const margin = opts.margin ?? 8;
  const out: Rect[] = [];
  for (const b of opts.boxes ?? []) {
    // the visible part of the box only
    const x0 = Math.max(vp.x, b.x - margin),
      y0 = Math.max(vp.y, b.y - margin);
    const x1 = Math.min(vp.x + vp.w, b.x + b.w + margin),
      y1 = Math.min(vp.y + vp.h, b.y + b.h + margin);
    if (x1 - x0 < 2 || y1 - y0 < 2) continue;
    const cx = (x0 + x1) / 2,
      cy = (y0 + y1) / 2;
    if (size.fixed) {
      out.push(centred(cx, cy, tw, th, vp));
      continue;
    }
    const w = Math.min(bucket(x1 - x0, size.stride), snapDown(Math.min(size.tile, vp.w), size.stride));
    const h = Math.min(bucket(y1 - y0, size.stride), snapDown(Math.min(size.tile, vp.h), size.stride));
    out.push(centred(cx, cy, w, h, vp));
  }
  return out;
}

/** Screen box (GL pixels) of world-space points seen through a view-projection matrix; null if behind the eye. */
export function screenBox(corners: number[][], viewProj: ArrayLike<number>, vp: Rect): Rect | null {
  let x0 = Infinity,
    y0 = Infinity,
    x1 = -Infinity,
    y1 = -Infinity,
    any = false;
  const m = viewProj;
  for (const [x, y, z] of corners) {
    const cw = m[3] * x + m[7] * y + m[11] * z + m[15];
    if (cw <= 1e-6) continue; // behind the eye: the box is clipped by the viewport anyway
    const cx = (m[0] * x + m[4] * y + m[8] * z + m[12]) / cw;
    const cy = (m[1] * x + m[5] * y + m[9] * z + m[13]) / cw;
    any = true;
    x0 = Math.min(x0, cx);
    x1 = Math.max(x1, cx);
    y0 = Math.min(y0, cy);
    y1 = Math.max(y1, cy);
  }
  if (!any || x1 < -1 || x0 > 1 || y1 < -1 || y0 > 1) return null;
  const px = (v: number) => vp.x + ((Math.max(-1, Math.min(1, v)) + 1) / 2) * vp.w;
  const py = (v: number) => vp.y + ((Math.max(-1, Math.min(1, v)) + 1) / 2) * vp.h;
  return { x: Math.floor(px(x0)), y: Math.floor(py(y0)), w: Math.ceil(px(x1) - px(x0)), h: Math.ceil(py(y1) - py(y0)) };
}

export function intersect(a: Rect, b: Rect): Rect | null {
  const x = Math.max(a.x, b.x),
    y = Math.max(a.y, b.y);
  const w = Math.min(a.x + a.w, b.x + b.w) - x,
    h = Math.min(a.y + a.h, b.y + b.h) - y;
  return w > 0 && h > 0 ? { x, y, w, h } : null;
}

// ---------------------------------------------------------------------------
// GL passes
// ---------------------------------------------------------------------------

/**
 * Whether a crop tensor of `channels` channels carries the splat code as channel 3 (4: model
 * metadata `input_channels`, layout 'NCHW float32 RGBA [0,1], A = splat code'); a 3-channel
 * crop is RGB with its 4th lane zero (tensor.ts keeps lanes past C at zero).
 */
export function cropHasCode(channels: number): boolean {
  if (channels !== 3 && channels !== 4) throw new Error(`a crop tensor has 3 or 4 channels, not ${channels}`);
  return channels === 4;
}

const CROP_FS = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D u_src;
uniform ivec4 u_rect;     // crop in the source, GL pixels
uniform ivec4 u_view;     // the eye's viewport
uniform vec3 u_background;
uniform float u_code;     // 1: channel 3 is the splat code (the source's alpha), 0: no 4th channel (kept 0)
layout(location = 0) out vec4 o;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);          // tensor texel: row 0 = top of the crop
  ivec2 s = ivec2(u_rect.x + p.x, u_rect.y + u_rect.w - 1 - p.y);
  bool inside = s.x >= u_view.x && s.y >= u_view.y && s.x < u_view.x + u_view.z && s.y < u_view.y + u_view.w;
  // outside the eye's viewport: the background, no splat (code 0)
  o = inside ? texelFetch(u_src, s, 0) * vec4(1.0, 1.0, 1.0, u_code) : vec4(u_background, 0.0);
}`;

/** The splat code of a crop (the source's alpha; 0 outside the eye's viewport) into a 1-channel tensor. */
const CODE_FS = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D u_src;
uniform ivec4 u_rect;
uniform ivec4 u_view;
layout(location = 0) out vec4 o;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec2 s = ivec2(u_rect.x + p.x, u_rect.y + u_rect.w - 1 - p.y);
  bool inside = s.x >= u_view.x && s.y >= u_view.y && s.x < u_view.x + u_view.z && s.y < u_view.y + u_view.w;
  o = vec4(inside ? texelFetch(u_src, s, 0).a : 0.0, 0.0, 0.0, 0.0);
}`;

const COMPOSITE_FS = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D u_net;
uniform ivec4 u_rect;
layout(location = 0) out vec4 o;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec2 t = ivec2(p.x - u_rect.x, u_rect.y + u_rect.w - 1 - p.y);
  o = vec4(clamp(texelFetch(u_net, t, 0).rgb, 0.0, 1.0), 1.0);
}`;

/**
 * The composite of a model with a reconstruction filter (metadata `filter`; nn.arch.Smooth, the one
 * definition): each covered pixel becomes the 3x3-Gaussian-weighted mean of the covered pixels around
 * it, taps clamped to the crop (torch's replicate padding), then the clip. Covered: the crop's splat
 * code is above 0.
 */
const COMPOSITE_FILTER_FS = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D u_net;
uniform highp sampler2D u_code; // the splat code of the crop the network was fed (CODE_FS)
uniform ivec4 u_rect;
uniform vec3 u_taps;            // the normalised kernel's centre, edge and corner weights
layout(location = 0) out vec4 o;
float cover(ivec2 q) {
  return texelFetch(u_code, q, 0).r > 0.0 ? 1.0 : 0.0;
}
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec2 t = ivec2(p.x - u_rect.x, u_rect.y + u_rect.w - 1 - p.y);
  ivec2 last = u_rect.zw - 1;
  vec3 sum = vec3(0.0);
  float weight = 0.0;
  for (int dy = -1; dy <= 1; dy++) {
    for (int dx = -1; dx <= 1; dx++) {
      ivec2 q = clamp(t + ivec2(dx, dy), ivec2(0), last);
      float k = dx == 0 && dy == 0 ? u_taps.x : dx == 0 || dy == 0 ? u_taps.y : u_taps.z;
      float kc = k * cover(q);
      sum += kc * texelFetch(u_net, q, 0).rgb;
      weight += kc;
    }
  }
  vec3 y = texelFetch(u_net, t, 0).rgb;
  // the 1e-4 of nn.arch.Smooth: it only keeps 0 / 0 away where nothing around is covered
  o = vec4(clamp(y + cover(t) * (sum / (weight + 1e-4) - y), 0.0, 1.0), 1.0);
}`;

/** nn.arch.gaussian3(sigma)'s weights: [centre, edge, corner] of the 3x3 kernel normalised to sum 1. */
export function gaussianTaps(sigma: number): [number, number, number] {
  const g = Math.exp(-1 / (2 * sigma * sigma));
  const total = (1 + 2 * g) ** 2;
  return [1 / total, g / total, (g * g) / total];
}

const COPY_FS = `#version 300 es
precision highp float;
uniform highp sampler2D u_src;
layout(location = 0) out vec4 o;
void main() { o = vec4(texelFetch(u_src, ivec2(gl_FragCoord.xy), 0).rgb, 1.0); }`;

export interface Prog {
  prog: WebGLProgram;
  loc: Record<string, WebGLUniformLocation | null>;
}

/** A program of the full-screen VERTEX and `fs`, with the locations of its uniforms `names`; `what` names it in errors. */
export function linkProgram(gl: WebGL2RenderingContext, fs: string, names: string[], what: string): Prog {
  const sh = (type: number, src: string) => {
    const s = gl.createShader(type)!;
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(`${what} shader: ${gl.getShaderInfoLog(s)}`);
    return s;
  };
  const prog = gl.createProgram()!;
  const v = sh(gl.VERTEX_SHADER, VERTEX),
    f = sh(gl.FRAGMENT_SHADER, fs);
  gl.attachShader(prog, v);
  gl.attachShader(prog, f);
  gl.linkProgram(prog);
  gl.deleteShader(v);
  gl.deleteShader(f);
  if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(`${what} program: ${gl.getProgramInfoLog(prog)}`);
  const loc: Prog['loc'] = {};
  for (const n of names) loc[n] = gl.getUniformLocation(prog, n);
  return { prog, loc };
}

/** Crop, composite and copy passes on raw WebGL2 (the caller restores the renderer's state). */
export class CropPasses {
  private vao: WebGLVertexArrayObject;
  private crop: Prog;
  private code: Prog;
  private composite: Prog;
  private copyP: Prog;

  /** `filter`: the model's reconstruction filter (model/metadata.ts outputFilterOf), applied by every composite */
  constructor(
    private gl: WebGL2RenderingContext,
    readonly filter: OutputFilter | null = null,
  ) {
    this.vao = gl.createVertexArray()!;
    this.crop = this.link(CROP_FS, ['u_src', 'u_rect', 'u_view', 'u_background', 'u_code']);
    this.code = this.link(CODE_FS, ['u_src', 'u_rect', 'u_view']);
    this.composite = filter
      ? this.link(COMPOSITE_FILTER_FS, ['u_net', 'u_code', 'u_rect', 'u_taps'])
      : this.link(COMPOSITE_FS, ['u_net', 'u_rect']);
    this.copyP = this.link(COPY_FS, ['u_src']);
  }

  private link(fs: string, names: string[]): Prog {
    return linkProgram(this.gl, fs, names, 'enhancer');
  }

  private begin(fbo: WebGLFramebuffer | null, vp: Rect, p: Prog): void {
    const gl = this.gl;
    for (const cap of [gl.BLEND, gl.DEPTH_TEST, gl.STENCIL_TEST, gl.SCISSOR_TEST, gl.CULL_FACE]) gl.disable(cap);
    gl.colorMask(true, true, true, true);
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.viewport(vp.x, vp.y, vp.w, vp.h);
    gl.useProgram(p.prog);
    gl.bindVertexArray(this.vao);
    gl.activeTexture(gl.TEXTURE0);
  }

  private end(): void {
    this.gl.drawArrays(this.gl.TRIANGLES, 0, 3);
    this.gl.bindVertexArray(null);
  }

  /**
   * The crop `rect` of `src` (clipped to `view`) into `dst`, a tensor of rect's size: RGB, and for
   * a 4-channel `dst` the splat code (`src`'s alpha: shaders/splat.frag) as channel 3.
   */
  cropInto(src: WebGLTexture, rect: Rect, view: Rect, background: [number, number, number], dst: GlTensor): void {
    const p = this.beginCrop(this.crop, src, rect, view, dst);
    this.gl.uniform3f(p.loc.u_background, ...background);
    this.gl.uniform1f(p.loc.u_code, cropHasCode(dst.c) ? 1 : 0);
    this.end();
  }

  /** The splat code (`src`'s alpha) of the crop `rect` (clipped to `view`: 0 outside) into `dst`, a 1-channel tensor of rect's size. */
  codeInto(src: WebGLTexture, rect: Rect, view: Rect, dst: GlTensor): void {
    this.beginCrop(this.code, src, rect, view, dst);
    this.end();
  }

  /** A pass of `p` from the crop `rect` of `src` (clipped to `view`) into the tensor `dst`. */
  private beginCrop(p: Prog, src: WebGLTexture, rect: Rect, view: Rect, dst: GlTensor): Prog {
    const gl = this.gl;
    this.begin(dst.fbo, { x: 0, y: 0, w: dst.texW, h: dst.texH }, p);
    gl.bindTexture(gl.TEXTURE_2D, src);
    gl.uniform1i(p.loc.u_src, 0);
    gl.uniform4i(p.loc.u_rect, rect.x, rect.y, rect.w, rect.h);
    gl.uniform4i(p.loc.u_view, view.x, view.y, view.w, view.h);
    return p;
  }

  /**
   * The network output `net` (3+ channels: the image is the first three, of the first group) into `fbo`
   * over `rect` ∩ `view`; with a filter, `code` is the splat code of the crop `net` was computed from (codeInto)
   * and `sigma` the filter's px at the person's distance (model/metadata.ts filterSigma).
   */
  compositeInto(fbo: WebGLFramebuffer | null, net: GlTensor, rect: Rect, view: Rect, code?: GlTensor, sigma = 0): void {
    const clip = intersect(rect, view);
    if (!clip) return;
    const gl = this.gl,
      p = this.composite;
    this.begin(fbo, clip, p);
    gl.bindTexture(gl.TEXTURE_2D, net.tex);
    gl.uniform1i(p.loc.u_net, 0);
    gl.uniform4i(p.loc.u_rect, rect.x, rect.y, rect.w, rect.h);
    if (this.filter) {
      if (!code || !(sigma > 0))
        throw new Error("a model with a reconstruction filter composites with its crop's splat code and a sigma");
      gl.activeTexture(gl.TEXTURE1);
      gl.bindTexture(gl.TEXTURE_2D, code.tex);
      gl.uniform1i(p.loc.u_code, 1);
      gl.uniform3f(p.loc.u_taps, ...gaussianTaps(sigma));
      gl.activeTexture(gl.TEXTURE0);
    }
    this.end();
  }

  /** Copy `src` into `fbo` over `view` pixel for pixel. */
  copy(src: WebGLTexture, fbo: WebGLFramebuffer | null, view: Rect): void {
    const gl = this.gl,
      p = this.copyP;
    this.begin(fbo, view, p);
    gl.bindTexture(gl.TEXTURE_2D, src);
    gl.uniform1i(p.loc.u_src, 0);
    this.end();
  }

  dispose(): void {
    const gl = this.gl;
    for (const p of [this.crop, this.code, this.composite, this.copyP]) gl.deleteProgram(p.prog);
    gl.deleteVertexArray(this.vao);
  }
}
