/** The hole fill's radius (splat/params.ts edgePx, fillRadius) agrees with Python splat.fill's edge_px and fill_radius. */
import { describe, expect, it } from 'vitest';
import { edgePx, fillRadius, type SplatParams } from '../../src/splat/params';
import { V } from './vectors';

describe('hole fill radius', () => {
  it('edgePx and fillRadius equal splat.fill.edge_px and fill_radius', () => {
    const cases: {
      params: SplatParams;
      dist: number;
      density: number;
      focal: number;
      close: number;
      edge: number;
      radius: number;
    }[] = V.splat.fill;
    const radii = new Set<number>();
    for (const c of cases) {
      const edge = edgePx(c.params, c.dist, c.density, c.focal);
      expect(edge, JSON.stringify(c)).toBeCloseTo(c.edge, 9);
      expect(fillRadius(c.close, edge), JSON.stringify(c)).toBe(c.radius);
      radii.add(c.radius);
    }
    expect(radii.size).toBeGreaterThan(4); // the cases reach several radii, 1 included
    expect(radii.has(1)).toBe(true);
  });
});
