/**
 * SplatGeometry: one instanced patch per point (render/patch.ts: SplatParams.patch^2 corners,
 * or the plain 2 x 2 square for flat splats, + per-instance center, color, normal,
 * curvature): the Python renderer's draw call, kept as the `instanced` draw mode (parity
 * checks, GPUs where instancing wins) and drawing bent splats of big clouds, whose
 * expanded patches would take 1 KB per point (CloudBuffers' EXPANDED_BENT_MAX).
 *
 * Why it is not the default draw path (bench/viewer.py, Chromium WebGL2 on
 * SwiftShader, 640x480, three runs on a shared 2-core machine): instanced quads
 * took 131-258 ms for 10 k points, 1.3 s for 100 k and 13-20 s for 1 M: 4-20x the
 * time of the same shader on expanded quads (QuadsGeometry: 13 ms / 122-224 ms /
 * 1.1-3.1 s), which stays within 1.4-3.7x of vanilla THREE.Points (6-9 ms /
 * 77-162 ms / 0.8-2.0 s); bench/results/viewer.json has the latest run. Bent 16-vertex
 * patches narrow the gap (web/bench/bent.mjs, same machine): instanced 245 ms vs expanded
 * 129 ms at 10 k points, 5.1 s vs 1.5 s at 100 k (flat: 173 vs 31 ms, 894 vs 134 ms).
 * (Not measured on a GPU here; 4-vertex instances are known to under-fill vertex
 * batches there too, so re-run the bench on the target device.) GL_POINTS is no
 * alternative for splats: it cannot face a normal and its size is capped by
 * ALIASED_POINT_SIZE_RANGE; vertex pulling from a float texture would need a
 * second copy of the GLSL, which the one-shader contract rules out.
 */
import { BufferAttribute, InstancedBufferAttribute, InstancedBufferGeometry, Sphere, Vector3 } from 'three';
import type { CloudData } from '../io/cloud';
import { boundsOf } from '../io/cloud';
import { patchGrid } from './patch';

export interface SkinData {
  /** 4 joint indices per point (float, as three's skinIndex) */
  joints: Float32Array;
  /** 4 weights per point, rows sum to 1 */
  weights: Float32Array;
}

export class SplatGeometry extends InstancedBufferGeometry {
  readonly cloud: CloudData;

  constructor(
    cloud: CloudData,
    skin: SkinData | undefined,
    /** vertices per side of each instance's patch */
    readonly side: number,
  ) {
    super();
    this.cloud = cloud;
    const { corners, triangles } = patchGrid(side);
    this.setAttribute('position', new BufferAttribute(corners, 3));
    this.setIndex(new BufferAttribute(triangles, 1));
    this.setAttribute('center', new InstancedBufferAttribute(cloud.positions, 3));
    this.setAttribute('color', new InstancedBufferAttribute(cloud.colors, 3));
    // no normals: zeros, which the shader reads as "face the camera"
    this.setAttribute('normal', new InstancedBufferAttribute(cloud.normals ?? new Float32Array(3 * cloud.count), 3));
    this.setAttribute('curvature', new InstancedBufferAttribute(cloud.curvature ?? new Float32Array(cloud.count), 1));
    if (skin) {
      this.setAttribute('skinIndex', new InstancedBufferAttribute(skin.joints, 4));
      this.setAttribute('skinWeight', new InstancedBufferAttribute(skin.weights, 4));
    }
    this.instanceCount = cloud.count;
    // culling needs the instances' bounds, not the unit patch's
    const b = boundsOf(cloud);
    const c = new Vector3(...b.center);
    const r = new Vector3(...b.max).distanceTo(c) + 0.25;
    this.boundingSphere = new Sphere(c, r);
  }

  override computeBoundingSphere(): void {
    // keep the instance bounds set in the constructor
  }
}
