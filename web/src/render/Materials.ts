/**
 * Materials: the splat and points materials every person draws with, kept in
 * one place so a SplatParams change (GUI, model metadata, XR button) reaches all.
 * The splat material is shared; each person's density scale (spec §3) is set on it
 * just before that person draws (bindDensity).
 */
import type { Mesh, PointsMaterial } from 'three';
import { densityScale } from '../splat/spacing';
import { splatSize, type SplatParams } from '../splat/params';
import { pointsMaterial } from './PointsCloud';
import type { QuadsGeometry } from './QuadsGeometry';
import type { SplatGeometry } from './SplatGeometry';
import { SplatMaterial } from './SplatMaterial';

export class Materials {
  /**
   * Triangle pairs the splat meshes drew beyond one per point since the last reset: a bent patch
   * has (SplatParams.patch - 1)^2, so the stats, which count pairs, still count points.
   */
  static extraPairs = 0;
  params: SplatParams;
  readonly splat: SplatMaterial;
  readonly points: PointsMaterial;
  private skinned = new Set<SplatMaterial>();

  constructor(params: SplatParams) {
    this.params = params;
    this.splat = new SplatMaterial(params);
    this.points = pointsMaterial(splatSize(params, 2));
  }

  /** A new material for one skinned person (it owns its bone texture uniform). */
  skinnedMaterial(): SplatMaterial {
    const m = new SplatMaterial(this.params, true);
    this.skinned.add(m);
    return m;
  }

  releaseSkinned(m: SplatMaterial): void {
    this.skinned.delete(m);
    m.dispose();
  }

  /**
   * Draw `mesh` at the density scale of its cloud: `spacing()` is the cloud's current
   * cloudSpacing (a sequence's frame changes it). Re-uploading the shared material's
   * uniforms per object is what three offers for per-object values on one program.
   */
  bindDensity(mesh: Mesh, spacing: () => number): void {
    mesh.onBeforeRender = () => {
      const g = mesh.geometry as Partial<QuadsGeometry | SplatGeometry>;
      if (g.side && g.cloud) Materials.extraPairs += ((g.side - 1) ** 2 - 1) * g.cloud.count;
      const m = mesh.material as SplatMaterial;
      if (!m.uniforms?.u_density) return;
      m.uniforms.u_density.value = densityScale(this.params, spacing());
      m.uniformsNeedUpdate = true;
    };
  }

  setParams(p: SplatParams): void {
    this.params = p;
    this.splat.setParams(p);
    for (const m of this.skinned) m.setParams(p);
  }

  /**
   * Vanilla points use one world size: the law's size at the viewing distance.
   * three attenuates a point to size * (H/2) / depth pixels, a true projection is
   * size * (H/2) / (tan(fov/2) depth): the division makes both equally wide.
   */
  updatePointSize(viewDistance: number, fovYDeg: number): void {
    this.points.size = splatSize(this.params, viewDistance) / Math.tan((fovYDeg * Math.PI) / 360);
  }
}
