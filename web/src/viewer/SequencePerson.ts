/**
 * SequencePerson: volumetric video, one PLY per frame. Frames load in the
 * background (in order, through the PLY worker); playback shows the newest
 * loaded frame at or before the playhead. Play, pause, seek, loop, frame rate.
 */
import { Group, Mesh } from 'three';
import type { Materials } from '../render/Materials';
import { PointsCloud } from '../render/PointsCloud';
import type { CloudBuffers } from './CloudBuffers';
import type { Sequence } from './Sequence';
import type { DrawMode, Person } from './Person';

export class SequencePerson implements Person {
  readonly kind = 'sequence';
  readonly object = new Group();
  private splatMesh: Mesh;
  private pointsMesh: PointsCloud;
  private shown: CloudBuffers | undefined;
  private mode: DrawMode = 'splat';

  constructor(
    readonly name: string,
    readonly sequence: Sequence,
    private materials: Materials,
    private owner = true,
  ) {
    this.object.name = name;
    const first = sequence.current();
    if (!first) throw new Error(`${name}: no frame loaded`);
    this.splatMesh = new Mesh(first.splatGeometry(materials.params), materials.splat);
    materials.bindDensity(this.splatMesh, () => this.spacing);
    this.pointsMesh = new PointsCloud(first.points, materials.points);
    this.pointsMesh.visible = false;
    this.object.add(this.splatMesh, this.pointsMesh);
    this.show(first);
  }

  get points() {
    return this.shown?.cloud.count ?? 0;
  }
  get spacing() {
    return this.shown?.spacing ?? 0;
  }
  get hasNormals() {
    return Boolean(this.shown?.cloud.normals);
  }
  /** index of the frame on screen */
  get frameShown() {
    return this.shown ? this.sequence.frames.indexOf(this.shown) : -1;
  }
  bounds() {
    return (this.sequence.current() as CloudBuffers).bounds;
  }

  private show(b: CloudBuffers) {
    this.shown = b;
    this.splatMesh.geometry = b.splatGeometry(this.materials.params, this.mode === 'instanced');
    if (this.mode === 'points') this.pointsMesh.geometry = b.points;
  }

  update(_time: number, dt: number) {
    if (this.owner) this.sequence.advance(dt);
    const b = this.sequence.current();
    if (b && b !== this.shown) this.show(b);
  }

  setMode(mode: DrawMode) {
    this.mode = mode;
    this.splatMesh.visible = mode !== 'points';
    this.pointsMesh.visible = mode === 'points';
    if (this.shown) this.show(this.shown);
  }

  /** copies follow the same playhead (one sequence, many people) */
  clone(): Person {
    const p = new SequencePerson(this.name, this.sequence, this.materials, false);
    p.setMode(this.mode);
    return p;
  }

  dispose() {
    if (this.owner)
      this.sequence.frames.forEach((f) => {
        f?.dispose();
      });
  }
}
