/** Crop geometry of the enhancement pipeline (web/src/nn/pipeline.ts) and the engine's tile layout. */
import { Matrix4, PerspectiveCamera, Vector3 } from 'three';
import { describe, expect, it } from 'vitest';
import { layoutFor, packNCHW, unpackNCHW } from '../../src/nn/gl/tensor';
import { optionsFromUrl } from '../../src/nn/index';
import { cropHasCode, cropRects, intersect, principalPoint, screenBox } from '../../src/nn/pipeline';

const vp = { x: 0, y: 0, w: 1600, h: 1600 };
const free = { tile: 720, fixed: false, stride: 8 };

describe('cropRects', () => {
  it('centre: the paper’s 720² tile in the middle of the view', () => {
    expect(cropRects('centre', vp, free)).toEqual([{ x: 440, y: 440, w: 720, h: 720 }]);
    // the right eye of a side-by-side XR framebuffer
    expect(cropRects('centre', { x: 1600, y: 0, w: 1600, h: 1600 }, free)).toEqual([
      { x: 2040, y: 440, w: 720, h: 720 },
    ]);
  });

  it('shrinks to the view (stride multiples) for free-size models, keeps the tile for fixed ones', () => {
    const small = { x: 0, y: 0, w: 300, h: 203 };
    expect(cropRects('centre', small, free)).toEqual([{ x: 2, y: 2, w: 296, h: 200 }]);
    const fixed = cropRects('centre', small, { tile: 256, fixed: true, stride: 8 })[0];
    expect([fixed.w, fixed.h]).toEqual([256, 256]);
    expect(fixed.x + fixed.w / 2).toBeCloseTo(150, 0); // centred, hanging over the edges
  });

  it('fovea: centred on each eye’s principal point, inside the view', () => {
    const cam = new PerspectiveCamera(90, 1, 0.1, 10);
    const p = cam.projectionMatrix.clone();
    // an off-axis frustum, as a headset's eye has: principal point shifted right and down
    p.elements[8] = -0.25;
    p.elements[9] = 0.1;
    const [cx, cy] = principalPoint(p.elements, vp);
    expect(cx).toBeCloseTo(1000);
    expect(cy).toBeCloseTo(720);
    const r = cropRects('fovea', vp, free, { projection: p.elements })[0];
    expect(r).toEqual({ x: 640, y: 360, w: 720, h: 720 });
    // the symmetric projection gives the centre crop
    expect(cropRects('fovea', vp, free, { projection: cam.projectionMatrix.elements })).toEqual(
      cropRects('centre', vp, free),
    );
  });

  it('people: one crop per visible box, margin added, size-bucketed, capped to the tile', () => {
    const boxes = [
      { x: 100, y: 200, w: 50, h: 300 },
      { x: 5000, y: 0, w: 10, h: 10 },
      { x: 800, y: 100, w: 1200, h: 1400 },
    ];
    const rects = cropRects('people', vp, free, { boxes, margin: 8 });
    expect(rects.length).toBe(2); // the off-screen box is dropped
    expect(rects[0]).toEqual({ x: 77, y: 158, w: 96, h: 384 }); // 66×316 with margin → size buckets, same centre
    expect(rects[1].w).toBe(720);
    for (const r of rects) {
      expect(r.w % 8).toBe(0);
      expect(r.h % 8).toBe(0);
      expect(intersect(r, vp)).toEqual(r);
    }
  });
});

describe('screenBox', () => {
  it('projects a world box like three.js does', () => {
    const cam = new PerspectiveCamera(50, 1, 0.1, 100);
    cam.position.set(0, 1, 3);
    cam.lookAt(0, 1, 0);
    cam.updateMatrixWorld();
    const m = new Matrix4().multiplyMatrices(cam.projectionMatrix, cam.matrixWorldInverse);
    const corners: number[][] = [];
    for (let i = 0; i < 8; i++) corners.push([i & 1 ? 0.3 : -0.3, i & 2 ? 1.8 : 0, i & 4 ? 0.2 : -0.2]);
    const box = screenBox(corners, m.elements, { x: 0, y: 0, w: 200, h: 200 })!;
    const xs = corners.map((c) => (new Vector3(...c).project(cam).x + 1) * 100);
    const ys = corners.map((c) => (new Vector3(...c).project(cam).y + 1) * 100);
    expect(box.x).toBe(Math.floor(Math.min(...xs)));
    expect(box.y).toBe(Math.floor(Math.min(...ys)));
    expect(box.x + box.w).toBeGreaterThanOrEqual(Math.max(...xs) - 1);
    expect(box.y + box.h).toBeGreaterThanOrEqual(Math.max(...ys) - 1);
    // behind the camera: nothing
    cam.lookAt(0, 1, 10);
    cam.updateMatrixWorld();
    const back = new Matrix4().multiplyMatrices(cam.projectionMatrix, cam.matrixWorldInverse);
    expect(screenBox(corners, back.elements, { x: 0, y: 0, w: 200, h: 200 })).toBeNull();
  });
});

describe('tensor layout', () => {
  it('packs channels 4 per texel in a tile grid and back', () => {
    const lay = layoutFor(10, 5, 7, 4096);
    expect(lay.c4).toBe(3);
    expect(lay.texW % 7).toBe(0);
    expect(lay.texH % 5).toBe(0);
    const data = Float32Array.from({ length: 10 * 5 * 7 }, (_, i) => i);
    const texels = packNCHW(data, 10, 5, 7, lay);
    expect(Array.from(unpackNCHW(texels, 10, 5, 7, lay))).toEqual(Array.from(data));
    // channel 9 = group 2, lane 1; its unused lanes 2 and 3 stay zero
    const g2x = (2 % lay.cols) * 7,
      g2y = Math.floor(2 / lay.cols) * 5;
    const o = (g2y * lay.texW + g2x) * 4;
    expect(texels[o + 1]).toBe(9 * 35);
    expect([texels[o + 2], texels[o + 3]]).toEqual([0, 0]);
    expect(() => layoutFor(4096, 720, 720, 4096)).toThrow(/texture/);
  });
});

describe('optionsFromUrl', () => {
  it('reads engine, crop, tile and precision', () => {
    expect(optionsFromUrl('?engine=ort-wasm&crop=fovea&tile=256&precision=float16')).toEqual({
      engine: 'ort-wasm',
      crop: 'fovea',
      tile: 256,
      precision: 'float16',
    });
    expect(optionsFromUrl('?engine=cuda&crop=nope')).toEqual({});
  });
});

describe('cropHasCode', () => {
  it('a 4-channel crop carries the splat code as channel 3, a 3-channel one is RGB; nothing else', () => {
    expect(cropHasCode(4)).toBe(true);
    expect(cropHasCode(3)).toBe(false);
    for (const c of [0, 1, 2, 5, 8]) expect(() => cropHasCode(c)).toThrow(/3 or 4 channels, not/);
  });
});
