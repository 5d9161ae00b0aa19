/**
 * Loading: a broken PLY is a message in the page while the viewer keeps rendering
 * the good one; a PLY sequence plays, pauses, seeks and advances frames; the
 * stress scene places many people.
 */
import { mkdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { writePly } from '../../src/io/ply';
import { mannequin } from '../../src/scene/mannequin';
import type { CloudData } from '../../src/io/cloud';
import { cleanupTmp, foreground, openViewer, tmpDir, writeTmp, type ViewerHandle } from './harness';

const shifted = (c: CloudData, dx: number): CloudData => {
  const positions = c.positions.slice();
  for (let i = 0; i < c.count; i++) positions[3 * i] += dx;
  return { ...c, positions };
};

describe('broken PLY', () => {
  let v: ViewerHandle;
  beforeAll(async () => {
    const dir = tmpDir();
    const good = writeTmp('good.ply', writePly(mannequin(8000, 1)), dir);
    const bytes = readFileSync(good);
    const broken = writeTmp('broken.ply', bytes.subarray(0, bytes.length - 5000), dir);
    const liar = writeTmp('liar.ply', 'this is not a point cloud', dir);
    v = await openViewer({ assets: [good, broken, liar], query: { size: '64x64', shadows: '0' } });
  });
  afterAll(async () => {
    await v?.close();
  });

  it('shows one message per bad file and keeps rendering the good one', async () => {
    const state = await v.page.evaluate(() => window.pointlift.state());
    expect(state.people.map((p) => p.name)).toEqual(['good.ply']);
    expect(state.errors).toHaveLength(2);
    expect(state.errors.find((e) => e.startsWith('broken.ply: truncated binary body'))).toBeTruthy();
    expect(state.errors.find((e) => e.startsWith('liar.ply: not a PLY file'))).toBeTruthy();
    const shown = await v.page.locator('#messages .msg').allTextContents();
    expect(shown.some((t) => t.includes('broken.ply'))).toBe(true);
    // the frame loop is still running and the good person is drawn
    // (a deadline, not a fixed wait: a loaded 2-core machine may take longer than 0.4 s for a frame)
    const before = state.frames;
    await v.page.waitForFunction((b) => window.pointlift.state().frames > b, before, { timeout: 10000 });
    await v.page.evaluate(() => window.pointlift.setCamera({ eye: [0, 0.9, 3], target: [0, 0.9, 0] }));
    expect(foreground(await v.pixels()).count).toBeGreaterThan(100);
    expect(v.errors).toEqual([]);
  });
});

describe('PLY sequence', () => {
  let v: ViewerHandle;
  beforeAll(async () => {
    const dir = join(tmpDir(), 'walk');
    mkdirSync(dir);
    const base = mannequin(5000, 2);
    // the person steps 0.6 m to the right per frame: every frame looks different
    for (let i = 0; i < 4; i++) writeTmp(`frame_${i}.ply`, writePly(shifted(base, -0.9 + 0.6 * i)), dir);
    v = await openViewer({ assets: [dir], query: { size: '96x64', shadows: '0' } });
    await v.page.waitForFunction(() => window.pointlift.state().sequences[0]?.loaded === 4);
  });
  afterAll(async () => {
    await v?.close();
    cleanupTmp();
  });

  it('plays and advances frames', async () => {
    // 10 fps: a frame advances the playhead by at most dt (clamped to 0.1 s) x fps = 1 frame, so slow
    // SwiftShader frames (bent splats: ~0.1-0.2 s) cannot alias to 0, 2, 0, 2 of the 4-frame loop
    await v.page.evaluate(() => window.pointlift.sequence({ fps: 10, loop: true, play: true }));
    const seen = new Set<number>();
    for (let i = 0; i < 30 && seen.size < 3; i++) {
      seen.add((await v.page.evaluate(() => window.pointlift.state())).people[0].frame as number);
      await v.page.waitForTimeout(60);
    }
    expect(seen.size).toBeGreaterThanOrEqual(3);
  });

  it('pauses, seeks, and draws the frame it shows', async () => {
    await v.page.evaluate(() => window.pointlift.setCamera({ eye: [0, 0.9, 4], target: [0, 0.9, 0] }));
    const centreX = async (frame: number) => {
      const seq = await v.page.evaluate((f) => window.pointlift.sequence({ play: false, seek: f }), frame);
      expect(seq[0]).toMatchObject({ index: frame, playing: false });
      const box = foreground(await v.pixels()).box!;
      return (box.minX + box.maxX) / 2;
    };
    const x0 = await centreX(0);
    const x3 = await centreX(3);
    expect(x3 - x0).toBeGreaterThan(20); // 1.8 m to the right at 4 m
    await v.page.waitForTimeout(200);
    expect((await v.page.evaluate(() => window.pointlift.state())).people[0].frame).toBe(3); // paused
    expect(v.errors).toEqual([]);
  });
});

describe('stress scene', () => {
  let v: ViewerHandle;
  beforeAll(async () => {
    const ply = writeTmp('p.ply', writePly(mannequin(300, 4))); // SwiftShader: ~20 us per splat
    v = await openViewer({ assets: [ply], query: { size: '64x64', count: '12' } });
  });
  afterAll(async () => {
    await v?.close();
    cleanupTmp();
  });

  it('?count=12 places twelve people, half of them walking', async () => {
    const state = await v.page.evaluate(() => window.pointlift.state());
    expect(state.people).toHaveLength(12);
    expect(state.points).toBe(3600);
    const pos = () => v.page.evaluate(() => window.pointlift.viewer.people.map((p) => p.object.position.toArray()));
    const a = await pos();
    const f0 = (await v.page.evaluate(() => window.pointlift.state())).frames;
    await v.page.waitForFunction((f) => window.pointlift.state().frames > f + 2, f0);
    const b = await pos();
    const moved = a.filter((p, i) => Math.hypot(p[0] - b[i][0], p[2] - b[i][2]) > 1e-4).length;
    expect(moved).toBe(6);
    // the stats count whole people's points (blob shadows are not points)
    const drawn = (await v.page.evaluate(() => window.pointlift.stats())).points;
    expect(drawn).toBeGreaterThan(0);
    expect(drawn).toBeLessThanOrEqual(3600);
    expect(drawn % 300).toBe(0);
  });
});
