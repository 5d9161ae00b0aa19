/**
 * The hole fill before the network (model metadata `fill`): src/pointlift/splat/fill.py's fill_holes
 * in GL passes, on each crop tensor before either engine takes it.
 *
 * covered = splat code > 0; gap = closing(covered, r) & !covered, closing = !grow(!grow(covered)),
 * each grow a (2r+1)² max as a horizontal then a vertical pass (the last vertical one inside the
 * apply pass), off-crop pixels contributing nothing (max_pool2d's padding). Gap pixels get pull-push
 * colours: LEVELS halvings of (rgb·w, w) by avg_pool2d(2, ceil_mode) (the mean over the in-crop
 * texels of a block, as torch divides), then from the coarsest level down c / w where w > 0, else
 * F.interpolate's bilinear (align_corners false) of the level below. Every read is a texelFetch: 32-bit float textures need not filter linearly.
 * Texel row 0 is image row 0 (tensor.ts), so the blocks line up with torch's.
 */
import { type GlTensor, renderTarget } from './gl/tensor';
import { linkProgram, type Prog } from './pipeline';

/** Halvings of the pull-push pyramid (splat.fill.LEVELS). */
export const LEVELS = 8;

/** Half-width r of a 1-D max over a (2r+1) window along u_dir; off-crop taps are skipped. */
const GROW_FS = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D u_src;
uniform ivec2 u_size;
uniform ivec2 u_dir;
uniform int u_r;
uniform int u_mode;  // 0: the crop's code > 0 (covered); 1: a mask; 2: a mask's complement
layout(location = 0) out vec4 o;
bool on(ivec2 q) {
  vec4 v = texelFetch(u_src, q, 0);
  return u_mode == 0 ? v.a > 0.0 : u_mode == 1 ? v.r > 0.5 : v.r <= 0.5;
}
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  float m = 0.0;
  for (int k = -u_r; k <= u_r; k++) {
    ivec2 q = p + k * u_dir;
    if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, u_size))) continue;
    if (on(q)) {
      m = 1.0;
      break;
    }
  }
  o = vec4(m, 0.0, 0.0, 1.0);
}`;

/** One halving: the mean of the in-level texels of each 2x2 block (avg_pool2d, ceil_mode, no padding). */
const PULL_FS = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D u_src;
uniform ivec2 u_size;  // the finer level's size
uniform int u_first;   // 1: u_src is the crop, its level is (rgb * w, w) with w = code > 0
layout(location = 0) out vec4 o;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 s = vec4(0.0);
  float n = 0.0;
  for (int dy = 0; dy < 2; dy++) {
    for (int dx = 0; dx < 2; dx++) {
      ivec2 q = 2 * p + ivec2(dx, dy);
      if (q.x >= u_size.x || q.y >= u_size.y) continue;
      vec4 t = texelFetch(u_src, q, 0);
      if (u_first == 1) {
        float w = t.a > 0.0 ? 1.0 : 0.0;
        t = vec4(t.rgb * w, w);
      }
      s += t;
      n += 1.0;
    }
  }
  o = s / n;
}`;

/** F.interpolate(bilinear, align_corners=False) of the coarser level's colour at this texel. */
const UP = `
uniform highp sampler2D u_coarse;
uniform ivec2 u_in;    // the coarser level's size
uniform ivec2 u_out;   // this level's size
uniform int u_raw;     // 1: u_coarse is the coarsest (c, w): its colour is c / max(w, 1e-8)
vec3 colourAt(ivec2 q) {
  vec4 t = texelFetch(u_coarse, q, 0);
  return u_raw == 1 ? t.rgb / max(t.a, 1e-8) : t.rgb;
}
vec3 up(ivec2 p) {
  vec2 src = max((vec2(p) + 0.5) * (vec2(u_in) / vec2(u_out)) - 0.5, 0.0);
  ivec2 i0 = ivec2(floor(src));
  ivec2 i1 = min(i0 + 1, u_in - 1);
  vec2 l1 = src - vec2(i0);
  vec2 l0 = 1.0 - l1;
  return l0.y * (l0.x * colourAt(i0) + l1.x * colourAt(ivec2(i1.x, i0.y)))
       + l1.y * (l0.x * colourAt(ivec2(i0.x, i1.y)) + l1.x * colourAt(i1));
}`;

/** A level's colour: its own mean where it has covered pixels, else the coarser level's, upsampled. */
const PUSH_FS = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D u_level;  // (c, w) of this level
${UP}
layout(location = 0) out vec4 o;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 t = texelFetch(u_level, p, 0);
  o = vec4(t.a > 0.0 ? t.rgb / max(t.a, 1e-8) : up(p), 1.0);
}`;

/**
 * The output: gap pixels (uncovered, so level 0's colour is level 1's upsampled) filled, the rest and
 * the code as cropped. The closing's last (vertical) grow is folded in here: only an uncovered pixel
 * asks whether the column of the horizontal pass reaches it, which saves a full-size pass.
 */
const APPLY_FS = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D u_crop;
uniform highp sampler2D u_grownH;  // the horizontal grow of !grow(covered): its vertical grow is the closing's complement
uniform ivec2 u_size;
uniform int u_r;
uniform float u_code;              // 1: the output keeps the code as channel 3; 0: an RGB tensor (lane 3 kept 0)
${UP}
layout(location = 0) out vec4 o;
bool closed(ivec2 p) {
  for (int k = max(-u_r, -p.y); k <= min(u_r, u_size.y - 1 - p.y); k++)
    if (texelFetch(u_grownH, p + ivec2(0, k), 0).r > 0.5) return false;
  return true;
}
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 x = texelFetch(u_crop, p, 0);
  bool gap = x.a <= 0.0 && closed(p);
  o = vec4(gap ? up(p) : x.rgb, x.a * u_code);
}`;

interface Target {
  tex: WebGLTexture;
  fbo: WebGLFramebuffer;
  w: number;
  h: number;
}

/** The textures of one crop size: two masks (ping-pong), the (c, w) levels 1..LEVELS and the colours of 1..LEVELS-1. */
interface Plan {
  masks: [Target, Target];
  pyramid: Target[];
  colour: Target[];
}

const UP_NAMES = ['u_coarse', 'u_in', 'u_out', 'u_raw'];

/** The hole fill's passes on raw WebGL2 (the caller restores the renderer's state); textures cached per crop size. */
export class FillPasses {
  private vao: WebGLVertexArrayObject;
  private grow: Prog;
  private pull: Prog;
  private push: Prog;
  private apply: Prog;
  private plans = new Map<string, Plan>();

  constructor(private gl: WebGL2RenderingContext) {
    if (!gl.getExtension('EXT_color_buffer_float'))
      throw new Error('the hole fill needs float render targets (EXT_color_buffer_float)');
    this.vao = gl.createVertexArray()!;
    this.grow = this.link(GROW_FS, ['u_src', 'u_size', 'u_dir', 'u_r', 'u_mode']);
    this.pull = this.link(PULL_FS, ['u_src', 'u_size', 'u_first']);
    this.push = this.link(PUSH_FS, ['u_level', ...UP_NAMES]);
    this.apply = this.link(APPLY_FS, ['u_crop', 'u_grownH', 'u_size', 'u_r', 'u_code', ...UP_NAMES]);
  }

  /**
   * `src` (a 4-channel crop tensor: RGB and the splat code) with the gaps of a closing of radius `r`
   * filled, into `dst` (3 or 4 channels, the same h×w; a 3-channel one gets no code).
   */
  run(src: GlTensor, r: number, dst: GlTensor): void {
    if (src.c !== 4) throw new Error(`the hole fill reads the splat code: its crop has 4 channels, not ${src.c}`);
    if (dst.h !== src.h || dst.w !== src.w || dst.c4 !== 1) throw new Error('the hole fill writes a crop of its size');
    const gl = this.gl;
    const { w, h } = src;
    const plan = this.plan(w, h);
    const [a, b] = plan.masks;
    for (const cap of [gl.BLEND, gl.DEPTH_TEST, gl.STENCIL_TEST, gl.SCISSOR_TEST, gl.CULL_FACE]) gl.disable(cap);
    gl.colorMask(true, true, true, true);
    gl.bindVertexArray(this.vao);
    // closing: grow covered (h, v), then grow its complement (h here, v in the apply pass); the
    // closing is the complement of that
    const r1 = Math.max(1, Math.round(r));
    this.growPass(src.tex, w, h, [1, 0], r1, 0, a);
    this.growPass(a.tex, w, h, [0, 1], r1, 1, b);
    this.growPass(b.tex, w, h, [1, 0], r1, 2, a);
    // pull: the levels' means
    let fine: { tex: WebGLTexture; w: number; h: number } = { tex: src.tex, w, h };
    plan.pyramid.forEach((t, i) => {
      const p = this.pull;
      this.target(t.fbo, t.w, t.h, p);
      this.bind(0, fine.tex, p.loc.u_src);
      gl.uniform2i(p.loc.u_size, fine.w, fine.h);
      gl.uniform1i(p.loc.u_first, i === 0 ? 1 : 0);
      gl.drawArrays(gl.TRIANGLES, 0, 3);
      fine = t;
    });
    // push: colours from the coarsest level down to level 1
    for (let l = LEVELS - 1; l >= 1; l--) {
      const t = plan.colour[l - 1],
        p = this.push;
      this.target(t.fbo, t.w, t.h, p);
      this.bind(0, plan.pyramid[l - 1].tex, p.loc.u_level);
      this.coarse(p, l === LEVELS - 1 ? plan.pyramid[LEVELS - 1] : plan.colour[l], l === LEVELS - 1, t);
      gl.drawArrays(gl.TRIANGLES, 0, 3);
    }
    const p = this.apply;
    this.target(dst.fbo, w, h, p);
    this.bind(0, src.tex, p.loc.u_crop);
    this.bind(1, a.tex, p.loc.u_grownH);
    gl.uniform2i(p.loc.u_size, w, h);
    gl.uniform1i(p.loc.u_r, r1);
    gl.uniform1f(p.loc.u_code, dst.c === 4 ? 1 : 0);
    this.coarse(p, plan.colour[0], false, { w, h });
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindVertexArray(null);
  }

  private growPass(
    src: WebGLTexture,
    w: number,
    h: number,
    dir: [number, number],
    r: number,
    mode: number,
    dst: Target,
  ): void {
    const gl = this.gl,
      p = this.grow;
    this.target(dst.fbo, w, h, p);
    this.bind(0, src, p.loc.u_src);
    gl.uniform2i(p.loc.u_size, w, h);
    gl.uniform2i(p.loc.u_dir, ...dir);
    gl.uniform1i(p.loc.u_r, r);
    gl.uniform1i(p.loc.u_mode, mode);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }

  private target(fbo: WebGLFramebuffer, w: number, h: number, p: Prog): void {
    const gl = this.gl;
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.viewport(0, 0, w, h);
    gl.useProgram(p.prog);
  }

  private bind(unit: number, tex: WebGLTexture, loc: WebGLUniformLocation | null): void {
    const gl = this.gl;
    gl.activeTexture(gl.TEXTURE0 + unit);
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.uniform1i(loc, unit);
  }

  /** The coarser level `c` an UP shader upsamples (texture unit 2) onto a level of `out`'s size. */
  private coarse(p: Prog, c: Target, raw: boolean, out: { w: number; h: number }): void {
    const gl = this.gl;
    this.bind(2, c.tex, p.loc.u_coarse);
    gl.uniform2i(p.loc.u_in, c.w, c.h);
    gl.uniform2i(p.loc.u_out, out.w, out.h);
    gl.uniform1i(p.loc.u_raw, raw ? 1 : 0);
  }

  private plan(w: number, h: number): Plan {
    const key = `${w}x${h}`;
    let plan = this.plans.get(key);
    if (plan) return plan;
    const gl = this.gl;
    const pyramid: Target[] = [];
    let lw = w,
      lh = h;
    for (let l = 1; l <= LEVELS; l++) {
      lw = Math.ceil(lw / 2);
      lh = Math.ceil(lh / 2);
      pyramid.push(this.texture(lw, lh, gl.RGBA32F));
    }
    plan = {
      masks: [this.texture(w, h, gl.R8), this.texture(w, h, gl.R8)],
      pyramid,
      colour: pyramid.slice(0, LEVELS - 1).map((t) => this.texture(t.w, t.h, gl.RGBA32F)),
    };
    this.plans.set(key, plan);
    return plan;
  }

  private texture(w: number, h: number, format: number): Target {
    return { ...renderTarget(this.gl, w, h, format), w, h };
  }

  private link(fs: string, names: string[]): Prog {
    return linkProgram(this.gl, fs, names, 'hole fill');
  }

  dispose(): void {
    const gl = this.gl;
    for (const plan of this.plans.values())
      for (const t of [...plan.masks, ...plan.pyramid, ...plan.colour]) {
        gl.deleteTexture(t.tex);
        gl.deleteFramebuffer(t.fbo);
      }
    this.plans.clear();
    for (const p of [this.grow, this.pull, this.push, this.apply]) gl.deleteProgram(p.prog);
    gl.deleteVertexArray(this.vao);
  }
}
