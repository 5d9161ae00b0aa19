/** Person: one human in the scene (a static cloud, a PLY sequence or a skinned GLB). */
import type { Object3D } from 'three';

/**
 * splat: the splat shader on expanded patches (the default: fastest, see SplatGeometry.ts;
 * instanced for bent splats of big clouds, CloudBuffers.EXPANDED_BENT_MAX);
 * instanced: the same shader on one instanced patch per point (render.py's draw);
 * points: vanilla THREE.Points, for comparison.
 */
export type DrawMode = 'splat' | 'instanced' | 'points';

export interface Person {
  readonly name: string;
  readonly kind: 'cloud' | 'sequence' | 'skinned';
  /** the node added to the scene; move it to place the person */
  readonly object: Object3D;
  /** points of the current frame */
  readonly points: number;
  /** cloudSpacing of the current frame (m): its splats draw at densityScale(params, spacing) */
  readonly spacing: number;
  /** whether the current frame's splats have normals (read or estimated) */
  readonly hasNormals: boolean;
  /** bounds of the person in its own coordinates (for framing and placement) */
  bounds(): { min: number[]; max: number[]; center: number[] };
  /** advance animation to `time` seconds (dt: seconds since the last frame) */
  update(time: number, dt: number): void;
  /** also called again when SplatParams.bend, orient or patch change (the geometry may too) */
  setMode(mode: DrawMode): void;
  /** a new person drawing the same data (shared GPU buffers where possible) */
  clone(): Person;
  dispose(): void;
}
