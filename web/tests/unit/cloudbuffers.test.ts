/** Which geometry a cloud's splats draw on: the plain square when flat, the patch when bent. */
import { describe, expect, it } from 'vitest';
import { QuadsGeometry } from '../../src/render/QuadsGeometry';
import { SplatGeometry } from '../../src/render/SplatGeometry';
import { mannequin } from '../../src/scene/mannequin';
import { pointCurvature } from '../../src/splat/curvature';
import { defaultSplatParams } from '../../src/splat/params';
import { CloudBuffers, EXPANDED_BENT_MAX } from '../../src/viewer/CloudBuffers';

const p = defaultSplatParams();
const PATCH = p.patch;

describe('CloudBuffers', () => {
  it('bends with normals and bend on, facing the normal; measures the curvature on first use', () => {
    const cloud = mannequin(2000, 3);
    const b = new CloudBuffers(cloud);
    expect(b.bends({ ...p, bend: false })).toBe(false);
    expect(cloud.curvature).toBeUndefined();
    expect(b.bends({ ...p, orient: 'camera' })).toBe(false);
    expect(b.bends(p)).toBe(true);
    expect([...(cloud.curvature as Float32Array)]).toEqual([...pointCurvature(cloud.positions, cloud.normals)]);
    expect(new CloudBuffers({ ...mannequin(2000, 3), normals: null }).bends(p)).toBe(false);
  });

  it('expanded patches repeat each point per vertex; flat splats get the 2 x 2 square', () => {
    const b = new CloudBuffers(mannequin(500, 3));
    const bent = b.splatGeometry(p) as QuadsGeometry;
    expect(bent).toBeInstanceOf(QuadsGeometry);
    expect(bent.side).toBe(PATCH);
    const m = PATCH * PATCH;
    expect(bent.getAttribute('curvature').count).toBe(500 * m);
    expect(bent.getAttribute('curvature').getX(7 * m + m - 1)).toBe(b.cloud.curvature?.[7]);
    expect(bent.getAttribute('center').getY(7 * m + 3)).toBe(b.cloud.positions[3 * 7 + 1]);
    expect(bent.index?.count).toBe(500 * 6 * (PATCH - 1) ** 2);
    const flat = b.splatGeometry({ ...p, bend: false }) as QuadsGeometry;
    expect(flat.side).toBe(2);
    expect(flat.index?.count).toBe(500 * 6);
    expect(b.splatGeometry(p)).toBe(bent); // made once
    const inst = b.splatGeometry(p, true) as SplatGeometry;
    expect(inst).toBeInstanceOf(SplatGeometry);
    expect([inst.side, inst.instanceCount, inst.getAttribute('curvature').count]).toEqual([PATCH, 500, 500]);
  });

  it('draws the patch SplatParams.patch asks for, the plain square bent at 2 (always expanded)', () => {
    const b = new CloudBuffers(mannequin(EXPANDED_BENT_MAX + 1, 3));
    const three = b.splatGeometry({ ...p, patch: 3 }, true) as SplatGeometry;
    expect([three.side, three.index?.count]).toEqual([3, 6 * 4]);
    const two = b.splatGeometry({ ...p, patch: 2 });
    expect(two).toBeInstanceOf(QuadsGeometry);
    expect(two).toBe(b.splatGeometry({ ...p, bend: false })); // one geometry: the shader bends it or not
  });

  it(`draws bent splats of clouds over ${EXPANDED_BENT_MAX} points instanced (1 KB a point expanded)`, () => {
    const b = new CloudBuffers(mannequin(EXPANDED_BENT_MAX + 1, 3));
    expect(b.splatGeometry(p)).toBeInstanceOf(SplatGeometry);
    expect(b.splatGeometry({ ...p, bend: false })).toBeInstanceOf(QuadsGeometry);
  });
});
