/** CloudBuffers: the GPU geometries of one cloud (each draw path, made on first use), shared by its copies. */
import type { BufferGeometry } from 'three';
import type { CloudData } from '../io/cloud';
import { boundsOf } from '../io/cloud';
import { pointsGeometry } from '../render/PointsCloud';
import { QuadsGeometry } from '../render/QuadsGeometry';
import { type SkinData, SplatGeometry } from '../render/SplatGeometry';
import { pointCurvature } from '../splat/curvature';
import type { SplatParams } from '../splat/params';
import { cloudSpacing } from '../splat/spacing';

/**
 * Clouds up to this many points draw bent splats as expanded patches (1 KB per point: 100 MB
 * here), bigger ones as instanced patches (52 bytes per point: 1 M expanded would take 1 GB).
 * On SwiftShader expanded stays faster, but instancing a 16-vertex patch costs 2-3x expanded,
 * not the 5-7x of a 4-vertex quad (web/bench/bent.mjs, README "Draw paths").
 */
export const EXPANDED_BENT_MAX = 100_000;

export class CloudBuffers {
  private splatGeoms = new Map<number, SplatGeometry>();
  private quadsGeoms = new Map<number, QuadsGeometry>();
  private pointsGeom: ReturnType<typeof pointsGeometry> | null = null;
  readonly bounds: ReturnType<typeof boundsOf>;
  private spacingM: number | undefined;
  private curved: boolean | undefined;

  constructor(
    readonly cloud: CloudData,
    private skin?: SkinData,
  ) {
    this.bounds = boundsOf(cloud);
    this.spacingM = cloud.spacing;
  }

  /** cloudSpacing (m): the worker's, or measured here for clouds made in the page */
  get spacing(): number {
    this.spacingM ??= cloudSpacing(this.cloud.positions);
    return this.spacingM;
  }

  /** whether `params` bend any of this cloud's splats (else the plain square draws the same) */
  bends(params: Pick<SplatParams, 'bend' | 'orient'>): boolean {
    if (!params.bend || params.orient !== 'normal' || !this.cloud.normals) return false;
    // clouds made in the page (mannequin, tests) get theirs here, on first use
    this.cloud.curvature ??= pointCurvature(this.cloud.positions, this.cloud.normals);
    this.curved ??= this.cloud.curvature.some((k) => k > 0);
    return this.curved;
  }

  /** The splat geometry for `params`: expanded (the default) or `instanced` (always for big bent clouds). */
  splatGeometry(params: Pick<SplatParams, 'bend' | 'orient' | 'patch'>, instanced = false): BufferGeometry {
    const side = this.bends(params) ? params.patch : 2;
    if (instanced || (side > 2 && this.cloud.count > EXPANDED_BENT_MAX)) {
      const g = this.splatGeoms.get(side) ?? new SplatGeometry(this.cloud, this.skin, side);
      this.splatGeoms.set(side, g);
      return g;
    }
    const g = this.quadsGeoms.get(side) ?? new QuadsGeometry(this.cloud, this.skin, side);
    this.quadsGeoms.set(side, g);
    return g;
  }

  get points() {
    this.pointsGeom ??= pointsGeometry(this.cloud);
    return this.pointsGeom;
  }

  dispose() {
    for (const g of this.splatGeoms.values()) g.dispose();
    for (const g of this.quadsGeoms.values()) g.dispose();
    this.pointsGeom?.dispose();
  }
}
