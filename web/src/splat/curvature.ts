/**
 * Per-point curvature, what shaders/splat.vert bends each splat by: the web mirror of
 * src/pointlift/splat/curvature.py (contract 1; its docstring says why this estimator).
 * k_ij = (n_i - n_j) . (p_i - p_j) / |p_i - p_j|^2 over the point's 8 nearest other points,
 * the largest, clipped below at 0 (1/R on a sphere of radius R).
 */
import { KnnGrid } from '../io/knn';

/** Curvature at a point: the largest towards this many nearest other points (NEIGHBOURS in curvature.py). */
export const NEIGHBOURS = 8;

/**
 * (N,) 1/m: each point's largest convex normal curvature towards its 8 nearest other points;
 * all 0 without normals or with fewer than 9 finite points, 0 at non-finite points (dropped
 * before the neighbour search). `grid` (a KnnGrid of `positions`) is reused when every point is finite.
 */
export function pointCurvature(
  positions: ArrayLike<number>,
  normals: ArrayLike<number> | null,
  grid?: KnnGrid,
): Float32Array {
  const total = Math.floor(positions.length / 3);
  const out = new Float32Array(total);
  if (!normals) return out;
  const ok: number[] = [];
  for (let i = 0; i < total; i++) {
    let finite = true;
    for (let c = 0; c < 3; c++) {
      finite &&= Number.isFinite(positions[3 * i + c]) && Number.isFinite(normals[3 * i + c]);
    }
    if (finite) ok.push(i);
  }
  const n = ok.length;
  if (n < NEIGHBOURS + 1) return out;
  // float64 as curvature.py, so the float32 results agree to rounding
  const p = new Float64Array(3 * n),
    nn = new Float64Array(3 * n);
  ok.forEach((i, s) => {
    for (let c = 0; c < 3; c++) {
      p[3 * s + c] = positions[3 * i + c];
      nn[3 * s + c] = normals[3 * i + c];
    }
  });
  if (n < total || !grid) grid = new KnnGrid(p);
  const idx = new Int32Array(NEIGHBOURS + 1),
    d2 = new Float64Array(NEIGHBOURS + 1);
  const order = grid.cellOrder;
  for (let o = 0; o < n; o++) {
    const i = order[o];
    const found = grid.query(i, NEIGHBOURS + 1, idx, d2);
    let best = -Infinity;
    // idx[0] is the point itself (or a duplicate of it: either gives 0)
    for (let t = 1; t < found; t++) {
      const j = idx[t];
      let dot = 0,
        dd = 0;
      for (let c = 0; c < 3; c++) {
        const dp = p[3 * i + c] - p[3 * j + c];
        dot += dp * (nn[3 * i + c] - nn[3 * j + c]);
        dd += dp * dp;
      }
      const k = dd > 0 ? dot / dd : 0;
      if (k > best) best = k;
    }
    out[ok[i]] = Math.max(best, 0);
  }
  return out;
}
