#!/usr/bin/env node
/**
 * Browser half of bench/viewer.py: opens the viewer at URL in headless Chromium and
 * times adaptive splats vs vanilla THREE.Points, side by side in one run, at several
 * point counts and for 1 vs 30 people. Prints one JSON object on stdout.
 *   node web/bench/viewer.mjs URL [--quick] [--size WxH]
 */
import { join } from 'node:path';
import { launchBrowser } from './browser.mjs';

const url = process.argv[2];
const quick = process.argv.includes('--quick');
const sizeArg = process.argv[process.argv.indexOf('--size') + 1];
const [W, H] = (process.argv.includes('--size') ? sizeArg : '640x480').split('x').map(Number);
const { ctx, close } = await launchBrowser();
try {
  const page = await ctx.newPage();
  await page.goto(`${url}?scene=none&gui=0&shadows=0&size=${W}x${H}`);
  await page.waitForFunction(() => window.pointlift?.ready === true, null, { timeout: 60000 });
  const gl = await page.evaluate(() => {
    const g = window.pointlift.viewer.renderer.getContext();
    const ext = g.getExtension('WEBGL_debug_renderer_info');
    return ext ? g.getParameter(ext.UNMASKED_RENDERER_WEBGL) : g.getParameter(g.RENDERER);
  });
  const counts = quick ? [10000, 100000] : [10000, 100000, 1000000];
  const cases = [...counts.map((n) => ({ points: n, people: 1 })), { points: 10000, people: 30 }];
  const rows = [];
  for (const c of cases) {
    const result = { count: c.points, people: c.people, modes: {} };
    for (const mode of ['splat', 'instanced', 'points']) {
      result.modes[mode] = await page.evaluate(({ c, mode, quick }) => {
        const api = window.pointlift;
        api.setLooping(false);
        api.loadSynthetic(c.points, c.people);
        api.setMode(mode);
        // the paper's view: one person at 2 m; the crowd seen from behind its first row
        if (c.people === 1) api.setCamera({ eye: [0, 1.2, 2.0], target: [0, 0.9, 0] });
        else api.setCamera({ eye: [0, 1.7, 3.0], target: [0, 0.9, -2.0] });
        return api.timeFrames(quick ? 5 : 20, 2, quick ? 2000 : 6000);
      }, { c, mode, quick });
    }
    rows.push(result);
    process.stderr.write(`${c.people} x ${c.points}: ${Object.entries(result.modes).map(([m, r]) => `${m} ${r.medianMs.toFixed(1)} ms`).join(', ')}\n`);
  }
  console.log(JSON.stringify({ gl, width: W, height: H, rows }));
} finally {
  await close();
}
