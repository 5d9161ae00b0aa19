/**
 * CloudData: a point cloud as flat typed arrays (what the GPU buffers hold).
 * Colours are float RGB in [0, 1] as stored in the file (sRGB), normals optional.
 */
import type { Normalisation } from './normalise';

export interface CloudData {
  count: number;
  /** xyz per point, metres, Y up */
  positions: Float32Array;
  /** rgb per point in [0, 1] */
  colors: Float32Array;
  /** xyz unit normal per point, or null (splats then face the camera) */
  normals: Float32Array | null;
  /** "optical" when the file says it is a depth-sensor capture (organised PCD, comment); else "" */
  frame?: string;
  /** sensor position when the file gives one: file frame on read, world frame after normalisation */
  viewpoint?: [number, number, number] | null;
  /** splat/curvature.ts pointCurvature per point (1/m), what bends its splat: set by the worker,
   * or by CloudBuffers for clouds made in the page */
  curvature?: Float32Array;
  /** cloudSpacing of the normalised positions (m), set by the worker */
  spacing?: number;
  /** the orientation and units the worker applied (to reuse on a sequence's later frames) */
  normalisation?: Normalisation;
  /** true when the worker estimated the normals (the file had none) */
  normalsEstimated?: boolean;
  /** ms the worker spent per stage (downloadMs, parseMs, normaliseMs, gridMs, normalsMs, spacingMs, curvatureMs) */
  timings?: Record<string, number>;
}

/** Axis-aligned bounds and centre (the middle of the box, as assets.types.center_of). */
export function boundsOf(c: CloudData): { min: number[]; max: number[]; center: number[] } {
  const min = [Infinity, Infinity, Infinity];
  const max = [-Infinity, -Infinity, -Infinity];
  const p = c.positions;
  for (let i = 0; i < c.count; i++) {
    for (let k = 0; k < 3; k++) {
      const v = p[3 * i + k];
      if (v < min[k]) min[k] = v;
      if (v > max[k]) max[k] = v;
    }
  }
  if (c.count === 0) return { min: [0, 0, 0], max: [0, 0, 0], center: [0, 0, 0] };
  return { min, max, center: [0, 1, 2].map((k) => (min[k] + max[k]) / 2) };
}
