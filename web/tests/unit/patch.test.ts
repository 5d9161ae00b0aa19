/** The splat's patch grid: render.py's patch_grid (corners row-major, x fastest; two triangles per cell). */
import { describe, expect, it } from 'vitest';
import { patchGrid } from '../../src/render/patch';

describe('splat patch', () => {
  it('2 x 2 is the plain square, drawn as two triangles', () => {
    const { corners, triangles } = patchGrid(2);
    expect([...corners]).toEqual([-1, -1, 0, 1, -1, 0, -1, 1, 0, 1, 1, 0]);
    expect([...triangles]).toEqual([0, 1, 2, 2, 1, 3]);
  });

  it.each([2, 3, 4, 8])('%i x %i: an even grid on [-1, 1]^2, every cell covered once, counter-clockwise', (n) => {
    const { corners, triangles } = patchGrid(n);
    expect(corners.length).toBe(3 * n * n);
    expect(triangles.length).toBe(6 * (n - 1) ** 2);
    for (let y = 0; y < n; y++) {
      for (let x = 0; x < n; x++) {
        expect(corners[3 * (y * n + x)]).toBe(Math.fround(-1 + (2 * x) / (n - 1)));
        expect(corners[3 * (y * n + x) + 1]).toBe(Math.fround(-1 + (2 * y) / (n - 1)));
      }
    }
    let area = 0;
    for (let t = 0; t < triangles.length; t += 3) {
      const [a, b, c] = [triangles[t], triangles[t + 1], triangles[t + 2]].map((i) => [
        corners[3 * i],
        corners[3 * i + 1],
      ]);
      const cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
      expect(cross).toBeGreaterThan(0);
      area += cross / 2;
    }
    expect(area).toBeCloseTo(4, 5);
  });
});
