/**
 * The hole fill (src/nn/fill.ts, model metadata `fill`) against Python splat.fill.fill_holes: the viewer's GL
 * passes on a real splat image (a sparse mannequin drawn by the Python renderer, odd width and height so the
 * pull-push pyramid's lone last rows and columns count) at radii 1, 3 and 6, into a 4- and a 3-channel crop.
 */
import { execFileSync } from 'node:child_process';
import { mkdirSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import type { Page } from 'playwright-core';
import type { ViteDevServer } from 'vite';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { writePly } from '../../src/io/ply';
import { mannequin } from '../../src/scene/mannequin';
import { defaultSplatParams } from '../../src/splat/params';
import { PYTHON } from './harness';
import { REPO, devServer, nnPage } from './nn-helpers';

const W = 193,
  H = 250;
const RADII = [1, 3, 6];
// Float32 on both sides; the masks are exact (integer logic), so only the pull-push arithmetic differs: the order
// of a block's sum and the bilinear weights' rounding, ~1e-7 on colours in [0, 1]. 1e-4 leaves room for that and
// for a GPU's division, and is far below what one wrong mask pixel or block (>= 1e-2) would show.
const TOL = 1e-4;

let dir: string;
let server: ViteDevServer;
let base: string;
let page: Page;
let close: () => Promise<void>;
interface Ref {
  shape: [number, number];
  covered: number;
  border: number;
  gaps: Record<string, number>;
}
let ref: Ref & { cut: Ref };
// a window whose border cuts through the torso: off-crop pixels count as neither covered nor uncovered
const CUT = [70, 165, 60, 131];

// served by the dev server (its fs.allow is the repository): under the ignored .cache, not /tmp
const url = (file: string) => `${base}/@fs${join(dir, file)}`;

beforeAll(async () => {
  mkdirSync(resolve(REPO, '.cache'), { recursive: true });
  dir = mkdtempSync(resolve(REPO, '.cache/web-fill-'));
  const ply = join(dir, 'person.ply');
  writeFileSync(ply, writePly(mannequin(10000, 5)));
  const job = {
    ply,
    dir,
    width: W,
    height: H,
    eye: [0.3, 1.1, 2.0],
    target: [0, 0.95, 0],
    fov: 50,
    // small splats, no density scaling: holes between the splats of a sparse cloud
    params: { ...defaultSplatParams(), law: 'poly', c: 0.014, d: 0, e: 0, spacing: 0 },
    radii: RADII,
    cut: CUT,
  };
  writeFileSync(join(dir, 'job.json'), JSON.stringify(job));
  ref = JSON.parse(
    execFileSync(PYTHON, [resolve(__dirname, 'fill_ref.py'), join(dir, 'job.json')], {
      encoding: 'utf8',
      stdio: ['ignore', 'pipe', 'inherit'],
    }),
  );
  ({ server, base } = await devServer());
  ({ page, close } = await nnPage(base));
});

afterAll(async () => {
  await close?.();
  await server?.close();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

type FillResult = { r: number; maxDiff: number; meanDiff: number; filled: number; lane3: number };
function fillCase(radii: number[], channels: 3 | 4, prefix = '', h = H, w = W): Promise<FillResult[]> {
  const args = [
    url(`${prefix}input.f32`),
    radii.map((r) => url(`${prefix}fill_${r}.f32`)),
    radii,
    h,
    w,
    channels,
  ] as const;
  return page.evaluate(async (a) => {
    const t = (window as unknown as { nnTest: { fillCase: (...x: unknown[]) => Promise<FillResult[]> } }).nnTest;
    return t.fillCase(...a);
  }, args);
}

describe('hole fill matches splat.fill.fill_holes', () => {
  it('the splat image has holes that a larger radius closes more of', () => {
    console.log(`fill reference: ${ref.covered} covered px, gaps ${JSON.stringify(ref.gaps)}`);
    expect(ref.covered).toBeGreaterThan(0.05 * W * H);
    expect(ref.gaps[1]).toBeGreaterThan(20);
    expect(ref.gaps[1]).toBeLessThan(ref.gaps[3]);
    expect(ref.gaps[3]).toBeLessThan(ref.gaps[6]);
  });

  it('into a 4-channel crop (RGB + the code, unchanged) at radii 1, 3 and 6', async () => {
    const res = await fillCase(RADII, 4);
    for (const r of res) {
      console.log(`fill r=${r.r}: max abs diff ${r.maxDiff.toExponential(2)}, ${r.filled} px filled`);
      expect(r.maxDiff, `r=${r.r}`).toBeLessThanOrEqual(TOL);
      // the pixels the fill changed are the gaps (a gap's colour could only by chance stay the background's)
      expect(r.filled, `r=${r.r}`).toBeLessThanOrEqual(ref.gaps[r.r]);
      expect(r.filled, `r=${r.r}`).toBeGreaterThanOrEqual(0.98 * ref.gaps[r.r]);
    }
  });

  it('in a crop whose border cuts through the person (the erosion does not eat in from the border)', async () => {
    const [h, w] = ref.cut.shape;
    expect(ref.cut.border).toBeGreaterThan(10);
    const res = await fillCase(RADII, 4, 'cut_', h, w);
    for (const r of res) {
      console.log(`fill ${w}x${h} cut r=${r.r}: max abs diff ${r.maxDiff.toExponential(2)}, ${r.filled} px filled`);
      expect(r.maxDiff, `r=${r.r}`).toBeLessThanOrEqual(TOL);
      expect(r.filled, `r=${r.r}`).toBeGreaterThanOrEqual(0.98 * ref.cut.gaps[r.r]);
    }
  });

  it('into a 3-channel crop (an RGB model): the same colours, lane 3 kept 0', async () => {
    const [r] = await fillCase([3], 3);
    expect(r.maxDiff).toBeLessThanOrEqual(TOL);
    expect(r.lane3).toBe(0);
    expect(r.filled).toBeGreaterThan(0);
  });

  it('a wrong radius does not match (the test can fail)', async () => {
    const res = await page.evaluate(
      async (a) => {
        const t = (window as unknown as { nnTest: { fillCase: (...x: unknown[]) => Promise<FillResult[]> } }).nnTest;
        return t.fillCase(...a);
      },
      [url('input.f32'), [url('fill_3.f32')], [2], H, W, 4] as const,
    );
    expect(res[0].maxDiff).toBeGreaterThan(1e-2);
  });
});
