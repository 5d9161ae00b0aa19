/**
 * Renderer parity: the same cloud, camera and SplatParams drawn by the viewer
 * (three.js, SwiftShader) and by the Python renderer (moderngl, llvmpipe) from
 * the same GLSL agree to PSNR >= 30 dB.
 */
import { execFileSync } from 'node:child_process';
import { readFileSync, writeFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { writePly } from '../../src/io/ply';
import { mannequin } from '../../src/scene/mannequin';
import { defaultSplatParams, type SplatParams } from '../../src/splat/params';
import { cleanupTmp, foreground, openViewer, PYTHON, tmpDir, type Pixels, type ViewerHandle } from './harness';

const W = 192,
  H = 256;

function psnr(a: Uint8Array, b: Uint8Array): number {
  let se = 0,
    n = 0;
  for (let i = 0; i < a.length; i += 4) {
    for (let k = 0; k < 3; k++) {
      const d = a[i + k] - b[i + k];
      se += d * d;
      n++;
    }
  }
  const mse = se / n;
  return mse === 0 ? Infinity : 10 * Math.log10((255 * 255) / mse);
}

// The hole-free law `pointlift fit-size` measures for 10 k-20 k points. Rasterisers differ in sub-pixel
// precision, so a pixel whose centre is within ~1/16 px of a splat edge may flip; with hole-free
// splats such flips show a neighbouring splat, with holey ones they show the background.
// The law is absolute here (spacing 0: no density scale); the inverse-law case keeps the default
// spacing, so both renderers also scale its splats by the cloud's density (spec §3) alike.
const DENSE: Partial<SplatParams> = { law: 'poly', c: 0.022, d: 0.001, e: 0.0002, scale: 0.8, spacing: 0 };

const CASES: {
  name: string;
  eye: [number, number, number];
  target: [number, number, number];
  fov: number;
  params: Partial<SplatParams>;
}[] = [
  { name: 'poly law, normal-facing squares', eye: [0.5, 1.2, 2.2], target: [0, 0.95, 0], fov: 50, params: DENSE },
  {
    name: 'inverse law, lit camera-facing disks',
    eye: [-1.5, 1.0, 1.2],
    target: [0, 0.9, 0],
    fov: 40,
    params: { law: 'inverse', lam: 0.02, orient: 'camera', shape: 'disk', lighting: true, background: [0.1, 0.2, 0.3] },
  },
  {
    name: 'close up, lit normal-facing',
    eye: [0.2, 1.6, 0.9],
    target: [0, 1.5, 0],
    fov: 50,
    // flat: bent, the two rasterisers broke this view's many near depth ties between overlapping
    // squares differently (29.7 dB bent, 30.5 flat, before the dome); the forearm case below holds
    // bent close-ups
    params: { ...DENSE, lighting: true, bend: false },
  },
  {
    name: 'flat splats (bend off)',
    eye: [0.5, 1.2, 2.2],
    target: [0, 0.95, 0],
    fov: 50,
    params: { ...DENSE, bend: false },
  },
  {
    // every other case draws the default dome; this one the squares' own flat depth
    name: 'flat depth (dome 0)',
    eye: [0.5, 1.2, 2.2],
    target: [0, 0.95, 0],
    fov: 50,
    params: { ...DENSE, dome: 0 },
  },
  {
    // the forearm and hand (radii 3.5-4 cm) fill the frame: bent and flat splats differ most at
    // their silhouettes, so this only matches if the viewer bends by Python's curvature
    name: 'bent splats, close up on a forearm and hand',
    eye: [0.45, 0.95, 0.3],
    target: [0.26, 0.9, 0.03],
    fov: 40,
    params: { ...DENSE, scale: 1.6 },
  },
  // the cheaper patches a headset may draw (SplatParams.patch): fewer vertices, the same bend
  ...[3, 2].map((patch) => ({
    name: `bent splats on ${patch} x ${patch} patches, the same forearm`,
    eye: [0.45, 0.95, 0.3] as [number, number, number],
    target: [0.26, 0.9, 0.03] as [number, number, number],
    fov: 40,
    params: { ...DENSE, scale: 1.6, patch },
  })),
];

describe('renderer parity (viewer vs Python)', () => {
  let v: ViewerHandle;
  let dir: string;
  const refs: Uint8Array[] = [];
  beforeAll(async () => {
    dir = tmpDir();
    const ply = join(dir, 'person.ply');
    writeFileSync(ply, writePly(mannequin(20000, 5)));
    const jobs = CASES.map((c, i) => ({
      ply,
      out: join(dir, `ref${i}.rgba`),
      width: W,
      height: H,
      eye: c.eye,
      target: c.target,
      fov: c.fov,
      params: { ...defaultSplatParams(), ...c.params },
    }));
    writeFileSync(join(dir, 'jobs.json'), JSON.stringify(jobs));
    execFileSync(PYTHON, [resolve(__dirname, 'parity_ref.py'), join(dir, 'jobs.json')], {
      stdio: ['ignore', 'ignore', 'inherit'],
    });
    jobs.forEach((j) => {
      refs.push(new Uint8Array(readFileSync(j.out)));
    });
    v = await openViewer({ assets: [ply], query: { size: `${W}x${H}`, shadows: '0' } });
  });
  afterAll(async () => {
    await v?.close();
    cleanupTmp();
  });

  CASES.forEach((c, i) => {
    it(c.name, async () => {
      await v.page.evaluate(
        ({ c, p }) => {
          window.pointlift.setParams(p);
          window.pointlift.setCamera({ eye: c.eye, target: c.target, fov: c.fov });
        },
        { c, p: { ...defaultSplatParams(), ...c.params } },
      );
      const img: Pixels = await v.pixels();
      expect([img.width, img.height]).toEqual([W, H]);
      const bg = (c.params.background ?? [1, 1, 1]).map((x) => Math.round(x * 255)) as [number, number, number];
      // the person covers a good part of both frames (not two empty images agreeing)
      expect(foreground(img, bg).count).toBeGreaterThan(0.05 * W * H);
      expect(foreground({ width: W, height: H, data: refs[i] }, bg).count).toBeGreaterThan(0.05 * W * H);
      if (process.env.POINTLIFT_PARITY_DUMP) {
        writeFileSync(join(process.env.POINTLIFT_PARITY_DUMP, `web${i}.rgba`), img.data);
        writeFileSync(join(process.env.POINTLIFT_PARITY_DUMP, `py${i}.rgba`), refs[i]);
      }
      const db = psnr(img.data, refs[i]);
      console.log(`parity ${c.name}: ${db.toFixed(1)} dB`);
      expect(db).toBeGreaterThanOrEqual(30);
    });
  });

  it('the instanced draw path draws what the default (expanded quads) path draws', async () => {
    await v.page.evaluate(
      (p) => {
        window.pointlift.setParams(p);
        window.pointlift.setCamera({ eye: [0.5, 1.2, 2.2], target: [0, 0.95, 0], fov: 50 });
      },
      { ...defaultSplatParams(), ...CASES[0].params },
    );
    const quads = await v.pixels();
    await v.page.evaluate(() => window.pointlift.setMode('instanced'));
    const inst = await v.pixels();
    await v.page.evaluate(() => window.pointlift.setMode('splat'));
    const db = psnr(inst.data, quads.data);
    console.log(`instanced vs quads: ${db.toFixed(1)} dB`);
    expect(db).toBeGreaterThanOrEqual(45);
  });

  it('flat splats do not match the bent forearm (bending is what that case checks)', async () => {
    const i = CASES.findIndex((c) => c.name.startsWith('bent splats'));
    const c = CASES[i];
    await v.page.evaluate(
      ({ c, p }) => {
        window.pointlift.setParams(p);
        window.pointlift.setCamera({ eye: c.eye, target: c.target, fov: c.fov });
      },
      { c, p: { ...defaultSplatParams(), ...c.params, bend: false } },
    );
    const db = psnr((await v.pixels()).data, refs[i]);
    console.log(`flat vs bent forearm: ${db.toFixed(1)} dB`);
    expect(db).toBeLessThan(30);
  });

  it('a different camera does not match (the test can fail)', async () => {
    await v.page.evaluate(() => {
      window.pointlift.setParams({
        ...window.pointlift.getParams(),
        law: 'poly',
        orient: 'normal',
        shape: 'square',
        lighting: false,
        scale: 1,
        background: [1, 1, 1],
      });
      window.pointlift.setCamera({ eye: [0.8, 1.2, 2.2], target: [0, 0.95, 0], fov: 50 });
    });
    expect(psnr((await v.pixels()).data, refs[0])).toBeLessThan(25);
    expect(v.errors).toEqual([]);
  });
});
