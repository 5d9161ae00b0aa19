/** CloudPerson: a static point cloud, drawn as adaptive splats or vanilla points. */
import { Group, Mesh } from 'three';
import type { Materials } from '../render/Materials';
import { PointsCloud } from '../render/PointsCloud';
import type { CloudBuffers } from './CloudBuffers';
import type { DrawMode, Person } from './Person';

export class CloudPerson implements Person {
  readonly kind = 'cloud';
  readonly object = new Group();
  private splatMesh: Mesh;
  private pointsMesh: PointsCloud | null = null;
  private mode: DrawMode = 'splat';

  constructor(
    readonly name: string,
    readonly buffers: CloudBuffers,
    private materials: Materials,
    private owner = true,
  ) {
    this.object.name = name;
    this.splatMesh = new Mesh(buffers.splatGeometry(materials.params), materials.splat);
    materials.bindDensity(this.splatMesh, () => this.spacing);
    this.object.add(this.splatMesh);
  }

  get points() {
    return this.buffers.cloud.count;
  }
  get spacing() {
    return this.buffers.spacing;
  }
  get hasNormals() {
    return this.buffers.cloud.normals !== null;
  }
  bounds() {
    return this.buffers.bounds;
  }
  update() {
    /* static */
  }

  setMode(mode: DrawMode) {
    this.mode = mode;
    if (mode === 'points' && !this.pointsMesh) {
      this.pointsMesh = new PointsCloud(this.buffers.points, this.materials.points);
      this.object.add(this.pointsMesh);
    }
    this.splatMesh.visible = mode !== 'points';
    this.splatMesh.geometry = this.buffers.splatGeometry(this.materials.params, mode === 'instanced');
    if (this.pointsMesh) this.pointsMesh.visible = mode === 'points';
  }

  clone(): Person {
    const p = new CloudPerson(this.name, this.buffers, this.materials, false);
    p.setMode(this.mode);
    return p;
  }

  dispose() {
    if (this.owner) this.buffers.dispose();
  }
}
