/**
 * Enhancement inside the real viewer (`pointlift view --model`, built web/dist):
 * the network changes exactly the centre tile, switches off live, runs in both
 * eyes of an emulated Quest 3 session, a 4-channel model (RGB + the splat code in
 * alpha) is fed the code exactly as the splat pass writes it, a model's reconstruction filter is
 * applied by the composite for both engines alike, and a model the gl engine
 * cannot run gives a message while the viewer keeps rendering splats (a corrupt file
 * never reaches it: `pointlift view` refuses it).
 */
import { execFileSync } from 'node:child_process';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { writePly } from '../../src/io/ply';
import { mannequin } from '../../src/scene/mannequin';
import {
  type Pixels,
  type ViewerHandle,
  cleanupTmp,
  decodePixels,
  enhancedPixels,
  foreground,
  nextCrop,
  openViewer,
  PYTHON,
  startServer,
  tmpDir,
  writeTmp,
} from './harness';
import { FIXTURES, fixtures } from './nn-helpers';

let ply: string;
const model = (file: string) => `${FIXTURES}/${file}`;
const CAMERA = {
  eye: [0, 0.9, 2.2] as [number, number, number],
  target: [0, 0.9, 0] as [number, number, number],
  fov: 50,
};

/** Pixels (x, y; row 0 = top) where a and b differ by more than `tol` in any channel. */
function changed(a: Pixels, b: Pixels, tol = 2, region?: { x0: number; x1: number; y0: number; y1: number }) {
  let inside = 0,
    outside = 0;
  for (let y = 0; y < a.height; y++) {
    for (let x = 0; x < a.width; x++) {
      const o = 4 * (y * a.width + x);
      const d = Math.max(
        Math.abs(a.data[o] - b.data[o]),
        Math.abs(a.data[o + 1] - b.data[o + 1]),
        Math.abs(a.data[o + 2] - b.data[o + 2]),
      );
      if (d <= tol) continue;
      if (!region || (x >= region.x0 && x < region.x1 && y >= region.y0 && y < region.y1)) inside++;
      else outside++;
    }
  }
  return { inside, outside };
}

beforeAll(() => {
  fixtures();
  ply = writeTmp('person.ply', writePly(mannequin(8000, 7)));
});
afterAll(() => cleanupTmp());

describe('enhancement in the viewer (gl engine, fast network)', () => {
  let v: ViewerHandle;
  beforeAll(async () => {
    v = await openViewer({
      assets: [ply],
      model: model('fast_visible.onnx'),
      query: { size: '128x128', shadows: '0', engine: 'gl' },
    });
    await v.page.evaluate((c) => window.pointlift.setCamera(c), CAMERA);
  });
  afterAll(async () => {
    await v?.close();
  });

  it('enhances the centre tile only, and switches off live', async () => {
    const name = await v.page.evaluate(() => window.pointlift.viewer.getEnhancer()?.name ?? null);
    expect(name).toMatch(/ \(gl\)$/);
    const on = await v.pixels();
    await v.page.evaluate(() => window.pointlift.setEnhancement(false));
    const off = await v.pixels();
    await v.page.evaluate(() => window.pointlift.setEnhancement(true));
    const again = await v.pixels();
    expect(foreground(off).count).toBeGreaterThan(200); // the person is there
    // the model's tile is 64: the crop is the 64×64 centre of the 128×128 frame
    const d = changed(on, off, 2, { x0: 32, x1: 96, y0: 32, y1: 96 });
    expect(d.inside).toBeGreaterThan(200);
    expect(d.outside).toBe(0);
    expect(changed(on, again).inside).toBe(0); // deterministic frame to frame
    const line = await v.page.evaluate(() =>
      (window.pointlift.viewer.getEnhancer() as unknown as { statsLine(): string }).statsLine(),
    );
    expect(line).toMatch(/enhance \d+\.\d ms per eye \(gl, centre, 1 crop\)/);
    // the live stats overlay shows it
    await v.page.waitForFunction(
      () => document.getElementById('stats')?.textContent?.includes('ms per eye (gl'),
      null,
      { timeout: 10_000 },
    );
    expect(v.errors).toEqual([]);
  });

  it('crops around the person in people mode', async () => {
    await v.page.evaluate(() => {
      (window.pointlift.viewer.getEnhancer() as unknown as { crop: string }).crop = 'people';
    });
    const on = await v.pixels();
    await v.page.evaluate(() => window.pointlift.setEnhancement(false));
    const off = await v.pixels();
    await v.page.evaluate(() => window.pointlift.setEnhancement(true));
    const fg = foreground(off).box!;
    const d = changed(on, off);
    expect(d.inside).toBeGreaterThan(200);
    // the changed pixels lie around the person (a fixed-size model gets a tile centred on its box)
    const cx = (fg.minX + fg.maxX) / 2,
      cy = (fg.minY + fg.maxY) / 2;
    const box = { x0: Math.round(cx - 40), x1: Math.round(cx + 40), y0: Math.round(cy - 40), y1: Math.round(cy + 40) };
    expect(changed(on, off, 2, box).outside).toBe(0);
    expect(v.errors).toEqual([]);
  });
});

describe('enhancement in the viewer with onnxruntime-web (wasm)', () => {
  let v: ViewerHandle;
  beforeAll(async () => {
    v = await openViewer({
      assets: [ply],
      model: model('fast_visible.onnx'),
      query: { size: '128x128', shadows: '0', engine: 'ort-wasm' },
    });
    await v.page.evaluate((c) => window.pointlift.setCamera(c), CAMERA);
  });
  afterAll(async () => {
    await v?.close();
  });

  it('composites the asynchronous result into the centre tile', async () => {
    const name = await v.page.evaluate(() => window.pointlift.viewer.getEnhancer()?.name ?? null);
    expect(name).toMatch(/\(ort-wasm\)$/);
    await v.page.evaluate(() => window.pointlift.setEnhancement(false));
    const off = await v.pixels();
    await v.page.evaluate(() => window.pointlift.setEnhancement(true));
    const on = await enhancedPixels(v, 30_000); // after the network's first run
    const d = changed(on, off, 2, { x0: 32, x1: 96, y0: 32, y1: 96 });
    expect(d.inside).toBeGreaterThan(200);
    expect(d.outside).toBe(0);
    expect(v.errors).toEqual([]);
  });

  it('runs threaded WASM from the one runtime copy under ort/', async () => {
    const { isolated, urls } = await v.page.evaluate(() => ({
      isolated: globalThis.crossOriginIsolated,
      urls: performance
        .getEntriesByType('resource')
        .map((e) => new URL(e.name).pathname)
        .filter((p) => p.includes('ort-wasm')),
    }));
    expect(isolated).toBe(true); // COOP/COEP from the server: ort runs with threads
    expect(urls).toContain('/ort/ort-wasm-simd-threaded.jsep.wasm');
    expect(urls.every((p) => p.startsWith('/ort/'))).toBe(true);
  });
});

describe('enhancement in an emulated VR session', () => {
  let v: ViewerHandle;
  beforeAll(async () => {
    v = await openViewer({
      assets: [ply],
      model: model('fast_visible.onnx'),
      query: { size: '128x128', shadows: '0', 'xr-emulator': 'quest3', tile: '64' },
    });
  });
  afterAll(async () => {
    await v?.close();
  });

  it('enhances both eyes', async () => {
    await v.page.click('#enter-vr');
    await v.page.waitForFunction(() => window.pointlift.state().xr, null, { timeout: 30_000 });
    const read = async () => decodePixels(await v.page.evaluate(() => window.pointlift.readXRPixels()));
    // the default engine (auto) may be an asynchronous ort one: wait for a finished run in each eye
    await v.page.waitForFunction(
      () => {
        const ms = (window.pointlift.viewer.getEnhancer() as unknown as { msPerEye: number[] }).msPerEye;
        return ms.length === 2 && ms.every((m) => m > 0);
      },
      null,
      { timeout: 20_000 },
    );
    const on = await read();
    await v.page.evaluate(() => window.pointlift.setEnhancement(false));
    const off = await read();
    const half = on.width / 2;
    const left = changed(on, off, 2, { x0: 0, x1: half, y0: 0, y1: on.height });
    const right = changed(on, off, 2, { x0: half, x1: on.width, y0: 0, y1: on.height });
    expect(left.inside).toBeGreaterThan(200); // left eye changed…
    expect(right.inside).toBeGreaterThan(200); // …and the right eye
    const ms = await v.page.evaluate(
      () => (window.pointlift.viewer.getEnhancer() as unknown as { msPerEye: number[] }).msPerEye,
    );
    expect(ms.length).toBe(2);
    expect(v.errors).toEqual([]);
  });
});

// 4 channels in: RGB + the splat code (shaders/splat.frag: 1 at a point down to CODE_EDGE = 0.6 at the
// splat's edge, 0 where no splat is); 4 out, of which the viewer shows the first three
for (const engine of ['gl', 'auto'] as const) {
  describe(`a 4-channel model (RGB + splat code), engine=${engine}`, () => {
    let v: ViewerHandle;
    beforeAll(async () => {
      v = await openViewer({
        assets: [ply],
        model: model('fast_code.onnx'),
        query: { size: '128x128', shadows: '0', ...(engine === 'gl' ? { engine } : {}) },
      });
      await v.page.evaluate((c) => window.pointlift.setCamera(c), CAMERA);
    });
    afterAll(async () => {
      await v?.close();
    });

    it('feeds the network the splat code as channel 3, 0 on the background, and shows the first three channels', async () => {
      const info = await v.page.evaluate(() => {
        const e = window.pointlift.viewer.getEnhancer() as unknown as {
          name: string;
          inputChannels: number;
          engineProbe: { candidates: { engine: string; firstMs: number | null; note?: string }[] } | null;
        } | null;
        return e && { name: e.name, inputChannels: e.inputChannels, probe: e.engineProbe };
      });
      expect(info, (await v.page.evaluate(() => window.pointlift.state())).errors.join('\n')).not.toBeNull();
      expect(info!.inputChannels).toBe(4);
      if (engine === 'gl') expect(info!.name).toMatch(/ \(gl\)$/);
      else for (const c of info!.probe!.candidates) expect(c.firstMs, `${c.engine}: ${c.note}`).not.toBeNull();

      await v.page.evaluate(() => window.pointlift.setEnhancement(false));
      const off = await v.pixels(); // the splats as the user sees them
      await v.page.evaluate(() => window.pointlift.setEnhancement(true));
      expect(foreground(off).count).toBeGreaterThan(200);
      for (let o = 3; o < off.data.length; o += 4) expect(off.data[o]).toBe(255); // the canvas stays opaque

      const crop = await nextCrop(v);
      expect([crop.c, crop.h, crop.w]).toEqual([4, 64, 64]);
      const n = crop.h * crop.w;
      const bg = (await v.page.evaluate(() => window.pointlift.getParams().background)) as number[];
      const bg255 = bg.map((c) => Math.round(c * 255));
      let background = 0,
        covered = 0,
        worstRgb = 0;
      const codes = new Set<number>();
      for (let py = 0; py < crop.h; py++) {
        for (let px = 0; px < crop.w; px++) {
          const i = py * crop.w + px;
          const a = crop.data[3 * n + i];
          const rgb = [0, 1, 2].map((k) => crop.data[k * n + i]);
          // the same pixel of the frame the user sees (row 0 = top; the crop's rect is in GL pixels)
          const o = 4 * ((off.height - crop.rect.y - crop.rect.h + py) * off.width + crop.rect.x + px);
          const shown = [off.data[o], off.data[o + 1], off.data[o + 2]];
          worstRgb = Math.max(worstRgb, ...rgb.map((c, k) => Math.abs(c * 255 - shown[k])));
          if (a === 0) {
            background++;
            expect(
              rgb.map((c) => Math.round(c * 255)),
              `background at ${px},${py}`,
            ).toEqual(bg255);
          } else {
            covered++;
            codes.add(a);
            expect(a, `code at ${px},${py}`).toBeGreaterThanOrEqual(0.6 - 1e-3);
            expect(a).toBeLessThanOrEqual(1);
          }
          // a pixel that shows a splat is covered
          if (shown.some((c, k) => Math.abs(c - bg255[k]) > 2)) expect(a, `splat at ${px},${py}`).toBeGreaterThan(0);
        }
      }
      console.log(
        `engine=${engine}: crop ${background} background px (code 0), ${covered} splat px, ${codes.size} distinct codes`,
      );
      expect(background).toBeGreaterThan(200);
      expect(covered).toBeGreaterThan(200);
      expect(codes.size).toBeGreaterThan(3); // the code varies across a splat: not a mask
      expect(worstRgb).toBeLessThanOrEqual(1); // the crop's RGB is the splat image the user sees

      // the network's image (its first three of four channels) replaces exactly the centre tile
      const on = await enhancedPixels(v); // after the network's first run
      const d = changed(on, off, 2, { x0: 32, x1: 96, y0: 32, y1: 96 });
      expect(d.inside).toBeGreaterThan(200);
      expect(d.outside).toBe(0);
      for (let o = 3; o < on.data.length; o += 4) expect(on.data[o]).toBe(255);
      expect(v.errors).toEqual([]);
    });
  });
}

// a model whose graph leaves its reconstruction filter (metadata `filter`) to the composite pass
describe('a model with a reconstruction filter', () => {
  it('is filtered by the composite alike with the gl engine and with the asynchronous ort one', async () => {
    const shown: Record<string, Pixels> = {};
    let off: Pixels | null = null;
    for (const engine of ['gl', 'ort-wasm'] as const) {
      const v = await openViewer({
        assets: [ply],
        model: model('fast_smooth.onnx'),
        query: { size: '128x128', shadows: '0', engine },
      });
      try {
        const filter = await v.page.evaluate(
          () => (window.pointlift.viewer.getEnhancer() as unknown as { filter: unknown } | null)?.filter,
        );
        expect(filter, engine).toEqual({ sigma: 1, coverage: 'splat code' });
        await v.page.evaluate((c) => window.pointlift.setCamera(c), CAMERA);
        await v.page.evaluate(() => window.pointlift.setEnhancement(false));
        off = await v.pixels();
        await v.page.evaluate(() => window.pointlift.setEnhancement(true));
        shown[engine] = await enhancedPixels(v, 30_000);
        const d = changed(shown[engine], off, 2, { x0: 32, x1: 96, y0: 32, y1: 96 });
        expect(d.inside, engine).toBeGreaterThan(100); // the splats' texture, smoothed
        expect(d.outside, engine).toBe(0);
        expect(v.errors, engine).toEqual([]);
      } finally {
        await v.close();
      }
    }
    // one composite for both: the ort result is filtered with the coverage of the crop it was run on
    const d = changed(shown.gl, shown['ort-wasm'], 1);
    expect(d.inside + d.outside).toBe(0);
  });
});

// a filter whose sigma follows the person's distance (metadata `filter` sigma as [metres, px] knots)
describe('a model whose filter sigma follows the distance', () => {
  it("composites with the sigma at the nearest person's distance (model_meta.filter_sigma), with either engine", async () => {
    const knots = [
      [1, 1.2],
      [4, 0.3],
    ];
    const file = join(tmpDir(), 'fast_smooth_knots.onnx');
    const code = `
import json, sys, onnx
m = onnx.load(sys.argv[1])
for p in m.metadata_props:
    if p.key == "pointlift.filter":
        p.value = json.dumps({"sigma": json.loads(sys.argv[3]), "coverage": "splat code"})
onnx.save(m, sys.argv[2])`;
    execFileSync(PYTHON, ['-c', code, model('fast_smooth.onnx'), file, JSON.stringify(knots)], { stdio: 'inherit' });
    const shown: Record<string, Pixels> = {};
    for (const [name, engine, path] of [
      ['gl', 'gl', file],
      ['ort-wasm', 'ort-wasm', file],
      ['sigma 1', 'gl', model('fast_smooth.onnx')],
    ] as const) {
      const v = await openViewer({ assets: [ply], model: path, query: { size: '128x128', shadows: '0', engine } });
      try {
        await v.page.evaluate((c) => window.pointlift.setCamera(c), CAMERA);
        shown[name] = await enhancedPixels(v, 30_000);
        const got = await v.page.evaluate(() => {
          const e = window.pointlift.viewer.getEnhancer() as unknown as { filterSigmas: number[] };
          const b = window.pointlift.state().people[0].bounds;
          return { sigma: e.filterSigmas[0], bounds: b, eye: window.pointlift.viewer.camera.position.toArray() };
        });
        const want = Number(
          execFileSync(
            PYTHON,
            [
              '-c',
              `import json, sys, numpy as np
from pointlift.model_meta import filter_sigma
i = json.loads(sys.argv[1])
c = (np.asarray(i["bounds"]["min"]) + np.asarray(i["bounds"]["max"])) / 2
print(repr(filter_sigma(json.loads(sys.argv[2]), float(np.linalg.norm(c - np.asarray(i["eye"]))))))`,
              JSON.stringify(got),
              JSON.stringify(path === file ? knots : 1),
            ],
            { encoding: 'utf8' },
          ),
        );
        console.log(`filter sigma in the viewer (${name}): ${got.sigma} px (Python ${want})`);
        expect(got.sigma, name).toBeCloseTo(want, 6);
        if (path === file) expect(want > 0.3 && want < 1.2, name).toBe(true); // between the knots: the distance counts
        expect(v.errors, name).toEqual([]);
      } finally {
        await v.close();
      }
    }
    expect(changed(shown.gl, shown['ort-wasm'], 1).inside).toBe(0); // the async result composited alike
    expect(changed(shown.gl, shown['sigma 1'], 1).inside).toBeGreaterThan(50); // another sigma, another picture
  });
});

describe('models the viewer cannot enhance with', () => {
  // engine=gl: with auto, ort would run the op gl lacks
  it('a corrupt file: `pointlift view` refuses it with one line before serving anything', async () => {
    await expect(startServer([ply], model('bad_corrupt.onnx'))).rejects.toThrow(
      /exited \(2\).*bad_corrupt\.onnx: (not an|invalid) ONNX model/s,
    );
  });
  for (const [what, file, message, engine] of [
    ['an unsupported op', 'bad_unsupported.onnx', /Softmax/, 'gl'],
  ] as const) {
    it(`${what}: a message, and the splats keep rendering`, async () => {
      const v = await openViewer({ assets: [ply], model: model(file), query: { size: '96x96', shadows: '0', engine } });
      try {
        const state = await v.page.evaluate(() => window.pointlift.state());
        expect(state.errors.join('\n')).toMatch(message);
        expect(await v.page.evaluate(() => window.pointlift.viewer.getEnhancer())).toBeNull();
        await v.page.evaluate((c) => window.pointlift.setCamera(c), CAMERA);
        expect(foreground(await v.pixels()).count).toBeGreaterThan(100);
      } finally {
        await v.close();
      }
    });
  }
});
