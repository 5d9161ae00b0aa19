/**
 * QuadsGeometry: the viewer's default splat draw path, without instancing. Every
 * point becomes an n x n patch (render/patch.ts: n = 2, the plain square, for flat
 * splats; n = SplatParams.patch for bent ones) whose n^2 vertices repeat its center/color/normal/
 * curvature, with the patch corner in `position`: the same attributes splat.vert reads,
 * now per vertex, so the same GLSL draws it unchanged. 52 bytes per vertex plus the
 * indices: 232 bytes per point flat, 1 KB bent (~1 GB at 1 M points, hence
 * CloudBuffers' EXPANDED_BENT_MAX); 4-20x faster than instancing on SwiftShader
 * (measured: SplatGeometry.ts).
 */
import { BufferAttribute, BufferGeometry, Sphere, Vector3 } from 'three';
import type { CloudData } from '../io/cloud';
import { boundsOf } from '../io/cloud';
import { patchGrid } from './patch';
import type { SkinData } from './SplatGeometry';

export class QuadsGeometry extends BufferGeometry {
  constructor(
    readonly cloud: CloudData,
    skin?: SkinData,
    /** vertices per side of each point's patch */
    readonly side = 2,
  ) {
    super();
    const n = cloud.count;
    const { corners, triangles } = patchGrid(side);
    const m = side * side;
    const t = triangles.length;
    const position = new Float32Array(3 * m * n);
    const center = new Float32Array(3 * m * n);
    const color = new Float32Array(3 * m * n);
    const normal = new Float32Array(3 * m * n);
    const curvature = new Float32Array(m * n);
    const index = new Uint32Array(t * n);
    for (let i = 0; i < n; i++) {
      const k = cloud.curvature ? cloud.curvature[i] : 0;
      for (let v = m * i, c = 0; c < m; c++, v++) {
        position[3 * v] = corners[3 * c];
        position[3 * v + 1] = corners[3 * c + 1];
        for (let a = 0; a < 3; a++) {
          center[3 * v + a] = cloud.positions[3 * i + a];
          color[3 * v + a] = cloud.colors[3 * i + a];
          normal[3 * v + a] = cloud.normals ? cloud.normals[3 * i + a] : 0;
        }
        curvature[v] = k;
      }
      for (let j = 0; j < t; j++) index[t * i + j] = m * i + triangles[j];
    }
    this.setAttribute('position', new BufferAttribute(position, 3));
    this.setAttribute('center', new BufferAttribute(center, 3));
    this.setAttribute('color', new BufferAttribute(color, 3));
    this.setAttribute('normal', new BufferAttribute(normal, 3));
    this.setAttribute('curvature', new BufferAttribute(curvature, 1));
    this.setIndex(new BufferAttribute(index, 1));
    if (skin) {
      const joints = new Float32Array(4 * m * n);
      const weights = new Float32Array(4 * m * n);
      for (let i = 0; i < n; i++) {
        for (let c = 0; c < m; c++) {
          joints.set(skin.joints.subarray(4 * i, 4 * i + 4), 4 * (m * i + c));
          weights.set(skin.weights.subarray(4 * i, 4 * i + 4), 4 * (m * i + c));
        }
      }
      this.setAttribute('skinIndex', new BufferAttribute(joints, 4));
      this.setAttribute('skinWeight', new BufferAttribute(weights, 4));
    }
    const b = boundsOf(cloud);
    const c = new Vector3(...b.center);
    this.boundingSphere = new Sphere(c, new Vector3(...b.max).distanceTo(c) + 0.25);
  }

  override computeBoundingSphere(): void {
    // keep the point bounds set in the constructor
  }
}
