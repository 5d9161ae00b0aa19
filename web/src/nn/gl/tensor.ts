/**
 * How an activation [1, C, H, W] lives on the GPU: ceil(C/4) channel groups of
 * 4 channels (RGBA), each an H×W tile, packed as a grid of `cols` tiles in one
 * float texture. Texel row 0 is image row 0 (top). Lanes past C in the last
 * group are kept at zero, so every op may read whole groups.
 *
 * TexturePool recycles textures (and their framebuffers) of equal size, so a
 * frame allocates nothing once the first frame has run.
 */

export interface GlTensor {
  c: number;
  h: number;
  w: number;
  c4: number;
  cols: number;
  texW: number;
  texH: number;
  tex: WebGLTexture;
  fbo: WebGLFramebuffer;
}

export interface Layout {
  c4: number;
  cols: number;
  texW: number;
  texH: number;
}

/** Tile grid for C channels of H×W: about square, within the texture size limit. */
export function layoutFor(c: number, h: number, w: number, maxSize: number): Layout {
  const c4 = Math.ceil(c / 4);
  let cols = Math.max(1, Math.min(c4, Math.round(Math.sqrt((c4 * h) / w))));
  cols = Math.min(cols, Math.floor(maxSize / w));
  if (cols < 1) throw new Error(`a ${w}-pixel-wide layer exceeds the GPU texture limit ${maxSize}`);
  const rows = Math.ceil(c4 / cols);
  if (rows * h > maxSize) throw new Error(`a ${c}×${h}×${w} layer does not fit a ${maxSize}² texture`);
  return { c4, cols, texW: cols * w, texH: rows * h };
}

export type FloatFormat = 'float32' | 'float16';

export class TexturePool {
  private free = new Map<string, { tex: WebGLTexture; fbo: WebGLFramebuffer }[]>();
  private all: { tex: WebGLTexture; fbo: WebGLFramebuffer }[] = [];

  constructor(
    private gl: WebGL2RenderingContext,
    readonly format: FloatFormat,
  ) {}

  get internalFormat(): number {
    return this.format === 'float16' ? this.gl.RGBA16F : this.gl.RGBA32F;
  }

  get type(): number {
    return this.format === 'float16' ? this.gl.HALF_FLOAT : this.gl.FLOAT;
  }

  acquire(c: number, h: number, w: number, maxSize: number, format = this.internalFormat): GlTensor {
    const lay = layoutFor(c, h, w, maxSize);
    const key = `${lay.texW}x${lay.texH}:${format}`;
    let item = this.free.get(key)?.pop();
    if (!item) item = this.create(lay.texW, lay.texH, format);
    return { c, h, w, ...lay, ...item, key } as GlTensor;
  }

  release(t: GlTensor): void {
    const key = (t as GlTensor & { key: string }).key;
    if (!key) return;
    let list = this.free.get(key);
    if (!list) {
      list = [];
      this.free.set(key, list);
    }
    if (!list.some((e) => e.tex === t.tex)) list.push({ tex: t.tex, fbo: t.fbo });
  }

  dispose(): void {
    for (const { tex, fbo } of this.all) {
      this.gl.deleteTexture(tex);
      this.gl.deleteFramebuffer(fbo);
    }
    this.all = [];
    this.free.clear();
  }

  private create(w: number, h: number, format: number): { tex: WebGLTexture; fbo: WebGLFramebuffer } {
    const item = renderTarget(this.gl, w, h, format);
    this.all.push(item);
    return item;
  }
}

/** A w×h texture of `format` (nearest, clamped) with a framebuffer that renders into it. */
export function renderTarget(
  gl: WebGL2RenderingContext,
  w: number,
  h: number,
  format: number,
): { tex: WebGLTexture; fbo: WebGLFramebuffer } {
  const tex = gl.createTexture()!;
  gl.bindTexture(gl.TEXTURE_2D, tex);
  gl.texStorage2D(gl.TEXTURE_2D, 1, format, w, h);
  setNearest(gl);
  const fbo = gl.createFramebuffer()!;
  gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
  const status = gl.checkFramebufferStatus(gl.FRAMEBUFFER);
  if (status !== gl.FRAMEBUFFER_COMPLETE) {
    throw new Error(`cannot render to a ${w}×${h} texture (framebuffer status 0x${status.toString(16)})`);
  }
  return { tex, fbo };
}

export function setNearest(gl: WebGL2RenderingContext): void {
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
}

/** Pack NCHW floats (batch 1) into the tiled RGBA layout. */
export function packNCHW(data: Float32Array, c: number, h: number, w: number, lay: Layout): Float32Array {
  const out = new Float32Array(lay.texW * lay.texH * 4);
  for (let ch = 0; ch < c; ch++) {
    const g = ch >> 2,
      lane = ch & 3;
    const ox = (g % lay.cols) * w,
      oy = Math.floor(g / lay.cols) * h;
    for (let y = 0; y < h; y++) {
      const src = (ch * h + y) * w,
        dst = ((oy + y) * lay.texW + ox) * 4 + lane;
      for (let x = 0; x < w; x++) out[dst + 4 * x] = data[src + x];
    }
  }
  return out;
}

/** Inverse of packNCHW. */
export function unpackNCHW(texels: Float32Array, c: number, h: number, w: number, lay: Layout): Float32Array {
  const out = new Float32Array(c * h * w);
  for (let ch = 0; ch < c; ch++) {
    const g = ch >> 2,
      lane = ch & 3;
    const ox = (g % lay.cols) * w,
      oy = Math.floor(g / lay.cols) * h;
    for (let y = 0; y < h; y++) {
      const dst = (ch * h + y) * w,
        src = ((oy + y) * lay.texW + ox) * 4 + lane;
      for (let x = 0; x < w; x++) out[dst + x] = texels[src + 4 * x];
    }
  }
  return out;
}
