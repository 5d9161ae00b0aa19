/**
 * The hole fill inside the real viewer (`pointlift view --model`): a model whose metadata has `fill` gets each crop
 * filled before the network, with either engine (gl, ort-wasm) and for an RGB graph too, exactly as Python
 * splat.fill.fill_holes fills the crop a model without `fill` is fed, at the radius fill_radius(edge_px(...)) of the
 * viewer's camera, person and density; a model without `fill` gets the crop as drawn.
 */
import { execFileSync } from 'node:child_process';
import { readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { writePly } from '../../src/io/ply';
import { mannequin } from '../../src/scene/mannequin';
import {
  type Crop,
  PYTHON,
  type ViewerHandle,
  cleanupTmp,
  nextCrop,
  openViewer,
  startServer,
  tmpDir,
  writeTmp,
} from './harness';
import { FIXTURES, fixtures } from './nn-helpers';

const CAMERA = {
  eye: [0, 0.9, 2.2] as [number, number, number],
  target: [0, 0.9, 0] as [number, number, number],
  fov: 50,
};
const CLOSE = 1.5; // x the splat edge (~2 px here): a radius of a few pixels
// the same crop through the same float32 passes as fill.e2e.test.ts (max abs diff ~2e-7 there)
const TOL = 1e-4;

let dir: string;
let ply: string;
/** The fixture model `file` with its metadata's pointlift.fill set to `fill` (python onnx), in the test's folder. */
function withFill(file: string, fill: unknown): string {
  const out = join(dir, file.replace('.onnx', '_fill.onnx'));
  const code = `
import sys, onnx
m = onnx.load(sys.argv[1])
props = [p for p in m.metadata_props if p.key != "pointlift.fill"]
del m.metadata_props[:]
m.metadata_props.extend(props)
e = m.metadata_props.add(); e.key = "pointlift.fill"; e.value = sys.argv[3]
onnx.save(m, sys.argv[2])`;
  execFileSync(PYTHON, ['-c', code, join(FIXTURES, file), out, JSON.stringify(fill)], { stdio: 'inherit' });
  return out;
}

/** The viewer's next crop tensor (what the network is fed: the enhancer's test hook) and its fill radius. */
async function crop(
  model: string,
  engine: string,
): Promise<{ crop: Crop; radius: number; info: Record<string, unknown> }> {
  const v: ViewerHandle = await openViewer({ assets: [ply], model, query: { size: '128x128', shadows: '0', engine } });
  try {
    await v.page.evaluate((c) => window.pointlift.setCamera(c), CAMERA);
    const cropped = await nextCrop(v, 30_000);
    const got = await v.page.evaluate(() => {
      const e = window.pointlift.viewer.getEnhancer() as unknown as {
        fillRadii: number[];
        fill: unknown;
        inputChannels: number;
        name: string;
      };
      const person = window.pointlift.state().people[0];
      const cam = window.pointlift.viewer.camera;
      return {
        radius: e.fillRadii[0] ?? 0,
        info: {
          name: e.name,
          fill: e.fill,
          inputChannels: e.inputChannels,
          params: window.pointlift.getParams(),
          bounds: person.bounds,
          density: person.densityScale,
          eye: cam.position.toArray(),
          focal: (cam.projectionMatrix.elements[5] * 128) / 2,
        },
      };
    });
    expect(v.errors).toEqual([]);
    return { crop: cropped, ...got };
  } finally {
    await v.close();
  }
}

/** Python: fill_holes of the 4-channel crop `raw` at radius r, and fill_radius(close, edge_px(...)) of `info`. */
function reference(raw: Crop, r: number, info: Record<string, unknown>): { filled: Float32Array; radius: number } {
  writeFileSync(join(dir, 'raw.f32'), new Float32Array(raw.data));
  const code = `
import json, sys
import numpy as np, torch
from pointlift.splat.fill import edge_px, fill_holes, fill_radius
from pointlift.splat.params import SplatParams
h, w, r = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
x = torch.from_numpy(np.fromfile(sys.argv[1] + "/raw.f32", dtype=np.float32).reshape(1, 4, h, w))
fill_holes(x, r).numpy().astype(np.float32).tofile(sys.argv[1] + "/filled.f32")
i = json.loads(sys.argv[5])
centre = (np.asarray(i["bounds"]["min"]) + np.asarray(i["bounds"]["max"])) / 2
dist = float(np.linalg.norm(centre - np.asarray(i["eye"])))
print(fill_radius(${CLOSE}, edge_px(SplatParams.from_dict(i["params"]), dist, i["density"], i["focal"])))`;
  const radius = Number(
    execFileSync(PYTHON, ['-c', code, dir, String(raw.h), String(raw.w), String(r), JSON.stringify(info)], {
      encoding: 'utf8',
    }),
  );
  const b = readFileSync(join(dir, 'filled.f32'));
  return { filled: new Float32Array(b.buffer, b.byteOffset, b.byteLength / 4), radius };
}

/** Max abs difference over the first `c` channels of two NCHW crops of `n` pixels, and the pixels that differ at all. */
function compare(a: ArrayLike<number>, b: ArrayLike<number>, c: number, n: number) {
  let max = 0,
    moved = 0;
  for (let p = 0; p < n; p++) {
    let any = false;
    for (let ch = 0; ch < c; ch++) {
      const d = Math.abs(a[ch * n + p] - b[ch * n + p]);
      if (!(d <= max)) max = Number.isNaN(d) ? Infinity : d;
      if (d > 0) any = true;
    }
    if (any) moved++;
  }
  return { max, moved };
}

beforeAll(() => {
  fixtures();
  dir = tmpDir();
  ply = writeTmp('person.ply', writePly(mannequin(8000, 7)), dir);
});
afterAll(() => cleanupTmp());

describe('the hole fill in the viewer', () => {
  let raw: Crop;
  let plain: Awaited<ReturnType<typeof crop>>;
  beforeAll(async () => {
    plain = await crop(join(FIXTURES, 'fast_code.onnx'), 'gl'); // no fill: the crop as drawn
    raw = plain.crop;
  }, 120_000);

  it('a model without fill: the crop is the splat image (has holes; no radius)', async () => {
    expect(plain.info.fill).toBeNull();
    expect(plain.radius).toBe(0);
    expect([raw.c, raw.h, raw.w]).toEqual([4, 64, 64]);
    const n = raw.h * raw.w;
    let covered = 0;
    for (let p = 0; p < n; p++) if (raw.data[3 * n + p] > 0) covered++;
    expect(covered).toBeGreaterThan(200);
    expect(covered).toBeLessThan(n);
  });

  for (const [file, engine] of [
    ['fast_code.onnx', 'gl'],
    ['fast_code.onnx', 'ort-wasm'],
    ['fast_visible.onnx', 'gl'], // an RGB graph: cropped with the code for the fill, fed RGB
  ] as const) {
    it(`${file} with fill, engine=${engine}: the crop fed to the network is fill_holes of it`, async () => {
      const got = await crop(withFill(file, { close: CLOSE }), engine);
      expect(got.info.fill).toEqual({ close: CLOSE });
      expect(got.info.name).toMatch(new RegExp(`\\(${engine}\\)$`));
      const channels = file === 'fast_code.onnx' ? 4 : 3;
      expect(got.info.inputChannels).toBe(channels);
      expect([got.crop.c, got.crop.h, got.crop.w]).toEqual([channels, raw.h, raw.w]);
      expect(got.crop.rect).toEqual(raw.rect);
      const ref = reference(raw, got.radius, got.info);
      console.log(`fill in the viewer (${file}, ${engine}): radius ${got.radius} (Python ${ref.radius})`);
      expect(got.radius).toBe(ref.radius);
      expect(got.radius).toBeGreaterThanOrEqual(2);
      const n = raw.h * raw.w;
      const vsRef = compare(got.crop.data, ref.filled, channels, n);
      const vsRaw = compare(got.crop.data, raw.data, channels, n);
      console.log(`  max abs diff to fill_holes ${vsRef.max.toExponential(2)}; ${vsRaw.moved} px filled`);
      expect(vsRef.max).toBeLessThanOrEqual(TOL);
      expect(vsRaw.moved).toBeGreaterThan(20); // it did fill
    });
  }
});

it('a fill the viewer cannot apply: `pointlift view` refuses the model with one line', async () => {
  await expect(startServer([ply], withFill('fast_code.onnx', { close: 0 }))).rejects.toThrow(
    /exited \(2\).*fill.*positive close/s,
  );
});
