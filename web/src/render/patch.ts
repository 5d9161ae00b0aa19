/**
 * A splat's patch: the SplatParams.patch x patch grid of vertices shaders/splat.vert bends over
 * its point's curvature, the web mirror of render.py's patch_grid (one grid for both hosts).
 * A flat splat needs only the 2 x 2 grid, the plain square: the shader places the inner
 * vertices of an unbent patch on that square, so both draw the same pixels (up to depth ties).
 */

/**
 * An n x n patch: n^2 corners (xyz, z = 0) in [-1, 1]^2, row-major, x fastest, and
 * 2 (n - 1)^2 triangles, [a, a+1, a+n] and [a+n, a+1, a+n+1] for each cell's lower-left corner a.
 */
export function patchGrid(n: number): { corners: Float32Array; triangles: Uint32Array } {
  const corners = new Float32Array(3 * n * n);
  for (let y = 0; y < n; y++) {
    for (let x = 0; x < n; x++) {
      // as numpy's linspace(-1, 1, n), then float32
      corners[3 * (y * n + x)] = x === n - 1 ? 1 : -1 + (2 * x) / (n - 1);
      corners[3 * (y * n + x) + 1] = y === n - 1 ? 1 : -1 + (2 * y) / (n - 1);
    }
  }
  const triangles = new Uint32Array(6 * (n - 1) * (n - 1));
  let t = 0;
  for (let y = 0; y < n - 1; y++) {
    for (let x = 0; x < n - 1; x++) {
      const a = y * n + x;
      triangles.set([a, a + 1, a + n, a + n, a + 1, a + n + 1], t);
      t += 6;
    }
  }
  return { corners, triangles };
}
