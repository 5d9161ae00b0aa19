/**
 * engine=auto (the default) in the real viewer: while the model loads every
 * available engine is timed on the tile, the fastest is kept and reported with
 * each candidate's ms, and the frame it enhances differs from the splats.
 */
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { writePly } from '../../src/io/ply';
import { mannequin } from '../../src/scene/mannequin';
import {
  type Pixels,
  type ViewerHandle,
  cleanupTmp,
  enhancedPixels,
  foreground,
  openViewer,
  writeTmp,
} from './harness';
import { FIXTURES, fixtures } from './nn-helpers';

interface Probe {
  chosen: string;
  candidates: { engine: string; firstMs: number | null; ms: number | null; note?: string }[];
  totalMs: number;
}

const CAMERA = {
  eye: [0, 0.9, 2.2] as [number, number, number],
  target: [0, 0.9, 0] as [number, number, number],
  fov: 50,
};

/** Pixels that differ by more than 2 in any channel. */
function changedCount(a: Pixels, b: Pixels): number {
  let n = 0;
  for (let o = 0; o < a.data.length; o += 4) {
    if (
      Math.max(
        Math.abs(a.data[o] - b.data[o]),
        Math.abs(a.data[o + 1] - b.data[o + 1]),
        Math.abs(a.data[o + 2] - b.data[o + 2]),
      ) > 2
    )
      n++;
  }
  return n;
}

let v: ViewerHandle;
beforeAll(async () => {
  fixtures();
  const ply = writeTmp('person.ply', writePly(mannequin(8000, 7)));
  // no ?engine=: auto is the default
  v = await openViewer({
    assets: [ply],
    model: `${FIXTURES}/fast_visible.onnx`,
    query: { size: '128x128', shadows: '0' },
  });
  await v.page.evaluate((c) => window.pointlift.setCamera(c), CAMERA);
});
afterAll(async () => {
  await v?.close();
  cleanupTmp();
});

describe('engine=auto', () => {
  it('times the candidates, keeps the fastest and still enhances', async () => {
    const { name, probe, line } = await v.page.evaluate(() => {
      const e = window.pointlift.viewer.getEnhancer() as unknown as {
        name: string;
        engineProbe: Probe | null;
        statsLine(): string;
      } | null;
      return { name: e?.name ?? null, probe: e?.engineProbe ?? null, line: e?.statsLine() ?? '' };
    });
    expect(probe).not.toBeNull();
    const engines = probe!.candidates.map((c) => c.engine);
    expect(engines).toEqual(expect.arrayContaining(['gl', 'ort-wasm'])); // ort-webgpu only with an adapter
    expect(engines).toContain(probe!.chosen);
    for (const c of probe!.candidates) {
      expect(Number.isFinite(c.firstMs), `${c.engine}: ${c.note}`).toBe(true);
      // timed, or its warm-up was too slow to bother
      if (c.ms === null) expect(c.note).toMatch(/warm-up/);
      else expect(c.ms).toBeGreaterThan(0);
    }
    // the winner has the lowest timed mean
    const timed = probe!.candidates.filter((c) => c.ms !== null);
    if (timed.length) expect(probe!.chosen).toBe(timed.reduce((a, b) => (b.ms! < a.ms! ? b : a)).engine);
    expect(name).toContain(`(${probe!.chosen})`);
    expect(line).toMatch(new RegExp(`\\(${probe!.chosen}, centre, \\d+ crops?\\); auto: gl [\\d.]+`));
    console.log(`engine=auto on this browser: ${line}; probe ${probe!.totalMs.toFixed(0)} ms`);

    await v.page.evaluate(() => window.pointlift.setEnhancement(false));
    const off = await v.pixels();
    expect(foreground(off).count).toBeGreaterThan(200);
    await v.page.evaluate(() => window.pointlift.setEnhancement(true));
    const on = await enhancedPixels(v); // after the network's first run
    expect(changedCount(on, off)).toBeGreaterThan(200);
    expect(v.errors).toEqual([]);
  });
});
