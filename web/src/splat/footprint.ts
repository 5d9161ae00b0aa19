/**
 * Footprint colours, the web mirror of src/pointlift/assets/sample.py's sparse-input rule:
 * N samples of a surface of area A each stand for a square of edge sqrt(A / N) (the
 * footprint), and a sample's colour is the texture averaged over that square - a trilinear
 * lookup in the texture's box-filtered mip chain at log2(the footprint's edge in texels).
 * Point samples of a texture alias (a striped shirt at 10 k points turns into random
 * blocks); these are what a sensor pixel of that size integrates, and what training saw.
 */

/** One mip level: RGBA float texels in [0, 1], row 0 at the top (as the image is stored). */
export interface MipLevel {
  w: number;
  h: number;
  data: Float32Array;
}

/** The footprint's edge (m) of each of `points` samples over `area` m² of surface. */
export function footprintOf(area: number, points: number): number {
  return Math.sqrt(area / Math.max(Math.round(points), 1));
}

/** The next level: 2 x 2 box averages, an odd edge wrapping (rows, then columns). */
function halve(l: MipLevel): MipLevel {
  let { w, h, data } = l;
  if (h > 1) {
    const nh = Math.ceil(h / 2);
    const out = new Float32Array(w * nh * 4);
    for (let y = 0; y < nh; y++) {
      const a = 2 * y,
        b = (2 * y + 1) % h;
      for (let i = 0; i < w * 4; i++) out[y * w * 4 + i] = (data[a * w * 4 + i] + data[b * w * 4 + i]) * 0.5;
    }
    data = out;
    h = nh;
  }
  if (w > 1) {
    const nw = Math.ceil(w / 2);
    const out = new Float32Array(nw * h * 4);
    for (let y = 0; y < h; y++) {
      for (let x = 0; x < nw; x++) {
        const a = (y * w + 2 * x) * 4,
          b = (y * w + ((2 * x + 1) % w)) * 4;
        for (let c = 0; c < 4; c++) out[(y * nw + x) * 4 + c] = (data[a + c] + data[b + c]) * 0.5;
      }
    }
    data = out;
    w = nw;
  }
  return { w, h, data };
}

/** The box-filtered mip chain of 8-bit RGBA texels (w x h), down to 1 x 1; level k averages 2^k x 2^k texels. */
export function mipChain(texels: ArrayLike<number>, w: number, h: number): MipLevel[] {
  const base = new Float32Array(w * h * 4);
  for (let i = 0; i < base.length; i++) base[i] = texels[i] / 255;
  const chain: MipLevel[] = [{ w, h, data: base }];
  while (Math.max(chain[chain.length - 1].w, chain[chain.length - 1].h) > 1) chain.push(halve(chain[chain.length - 1]));
  return chain;
}

/** Bilinear RGBA of one level at UV (glTF: (0, 0) the top-left; texel centres at half-integers; wrapping). */
function bilinear(l: MipLevel, u: number, v: number, out: number[]): void {
  const x = u * l.w - 0.5,
    y = v * l.h - 0.5;
  const fx = x - Math.floor(x),
    fy = y - Math.floor(y);
  const mod = (a: number, n: number) => ((a % n) + n) % n;
  const x0 = mod(Math.floor(x), l.w),
    y0 = mod(Math.floor(y), l.h);
  const x1 = (x0 + 1) % l.w,
    y1 = (y0 + 1) % l.h;
  const d = l.data;
  for (let c = 0; c < 4; c++) {
    const c00 = d[(y0 * l.w + x0) * 4 + c],
      c01 = d[(y0 * l.w + x1) * 4 + c],
      c10 = d[(y1 * l.w + x0) * 4 + c],
      c11 = d[(y1 * l.w + x1) * 4 + c];
    const top = c00 + (c01 - c00) * fx,
      bottom = c10 + (c11 - c10) * fx;
    out[c] = top + (bottom - top) * fy;
  }
}

const far = [0, 0, 0, 0];

/** RGBA at UV, trilinear between the two levels around `lod` (clamped to the chain; NaN: 0). */
export function sampleMip(chain: MipLevel[], u: number, v: number, lod: number, out: number[]): number[] {
  const l = Math.min(Math.max(Number.isNaN(lod) ? 0 : lod, 0), chain.length - 1);
  const k = Math.floor(l),
    f = l - k;
  bilinear(chain[k], u, v, out);
  if (f > 0) {
    bilinear(chain[Math.min(k + 1, chain.length - 1)], u, v, far);
    for (let c = 0; c < 4; c++) out[c] += (far[c] - out[c]) * f;
  }
  return out;
}

/**
 * The mip level of a square of `footprint` m on a triangle (corners `p`, UVs `t`) of a
 * w x h texture: log2 of its edge in texels, sqrt(UV area x w x h / surface area).
 */
export function triangleLod(p: number[][], t: number[][], w: number, h: number, footprint: number): number {
  const e1 = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
  const e2 = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
  const area = Math.hypot(e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]);
  const uvArea = Math.abs((t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0]));
  return Math.log2(footprint * Math.sqrt((uvArea * w * h) / Math.max(area, 1e-300))); // no UV extent: -inf, level 0
}
