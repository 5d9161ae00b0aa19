/** Per-point curvature agrees with pointlift.splat.curvature (contract 1) to float32 rounding. */
import { describe, expect, it } from 'vitest';
import { pointCurvature } from '../../src/splat/curvature';
import { V } from './vectors';

// null in the vectors is a non-finite value
const flat = (rows: (number | null)[][]) => new Float32Array(rows.flat().map((v) => (v === null ? NaN : v)));

describe('point curvature', () => {
  for (const c of V.curvature) {
    it(`${c.name}: ${c.positions.length} points`, () => {
      const k = pointCurvature(flat(c.positions), flat(c.normals));
      expect(k.length).toBe(c.curvature.length);
      c.curvature.forEach((ref: number, i: number) => {
        expect(Math.abs(k[i] - ref)).toBeLessThanOrEqual(1e-6 * Math.max(1, Math.abs(ref)));
      });
    });
  }

  it('is 0 everywhere without normals', () => {
    const c = V.curvature.find((x: { name: string }) => x.name === 'sphere_5cm');
    expect(pointCurvature(flat(c.positions), null).every((v) => v === 0)).toBe(true);
  });

  it('sees a 5 cm sphere as 20 / m, a plane as 0', () => {
    const sphere = V.curvature.find((x: { name: string }) => x.name === 'sphere_5cm');
    const k = pointCurvature(flat(sphere.positions), flat(sphere.normals));
    for (const v of k) expect(v).toBeCloseTo(20, 0);
    const plane = V.curvature.find((x: { name: string }) => x.name === 'plane');
    for (const v of pointCurvature(flat(plane.positions), flat(plane.normals))) expect(v).toBeLessThan(1e-3);
  });
});
