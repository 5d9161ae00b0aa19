/** Footprint colours agree with pointlift.assets.sample (mip chain, trilinear lookup, triangle level) within 1e-5. */
import { describe, expect, it } from 'vitest';
import { footprintOf, mipChain, sampleMip, triangleLod } from '../../src/splat/footprint';
import { V } from './vectors';

describe('footprint colours', () => {
  const f = V.footprint;
  const chain = mipChain(f.texture.rgba, f.texture.w, f.texture.h);

  it('halves to 1 x 1, odd edges rounding up', () => {
    expect(chain.map((l) => [l.w, l.h])).toEqual([
      [7, 5],
      [4, 3],
      [2, 2],
      [1, 1],
    ]);
  });

  it('trilinear lookups at every level', () => {
    const out = [0, 0, 0, 0];
    f.uv.forEach(([u, v]: number[], i: number) => {
      sampleMip(chain, u, v, f.lod[i], out);
      for (let c = 0; c < 4; c++) expect(Math.abs(out[c] - f.rgba[i][c])).toBeLessThan(1e-5);
    });
  });

  it('the last level is the texture mean of a power-of-two texture', () => {
    const texels = Array.from({ length: 4 * 4 * 4 }, (_, i) => (i * 37) % 256);
    const top = mipChain(texels, 4, 4).at(-1) as { data: Float32Array };
    const mean = (c: number) => texels.filter((_, i) => i % 4 === c).reduce((s, x) => s + x, 0) / 16 / 255;
    for (let c = 0; c < 4; c++) expect(top.data[c]).toBeCloseTo(mean(c), 6);
  });

  it('triangle levels', () => {
    const t = f.triangles;
    t.faces.forEach((face: number[], i: number) => {
      const lod = triangleLod(
        face.map((k) => t.positions[k]),
        face.map((k) => t.uvs[k]),
        t.w,
        t.h,
        t.footprint,
      );
      expect(Math.abs(lod - t.lod[i])).toBeLessThan(1e-9);
    });
    expect(footprintOf(4, 10000)).toBeCloseTo(0.02, 12);
  });
});
