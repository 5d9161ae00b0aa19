/**
 * PointsCloud: the vanilla THREE.Points draw of a cloud, for comparison with the
 * adaptive splats (same positions and colours, one screen-space square per point
 * of size `size` world units attenuated by distance, no normal facing).
 */
import { BufferAttribute, BufferGeometry, Points, PointsMaterial } from 'three';
import type { CloudData } from '../io/cloud';
import { boundsOf } from '../io/cloud';
import { Sphere, Vector3 } from 'three';

export function pointsGeometry(cloud: CloudData): BufferGeometry {
  const g = new BufferGeometry();
  g.setAttribute('position', new BufferAttribute(cloud.positions, 3));
  g.setAttribute('color', new BufferAttribute(cloud.colors, 3));
  const b = boundsOf(cloud);
  const c = new Vector3(...b.center);
  g.boundingSphere = new Sphere(c, new Vector3(...b.max).distanceTo(c) + 0.25);
  return g;
}

export function pointsMaterial(size: number): PointsMaterial {
  return new PointsMaterial({ size, sizeAttenuation: true, vertexColors: true });
}

export class PointsCloud extends Points {
  constructor(geometry: BufferGeometry, material: PointsMaterial) {
    super(geometry, material);
  }
}
