#!/usr/bin/env node
/**
 * Frame time of flat vs bent splats (SplatParams.bend) on patches of each size asked for
 * (SplatParams.patch), each at every dome asked for (SplatParams.dome; none: the default),
 * on the expanded and instanced draw paths, one person of 10 k and
 * 100 k points at 2 m, headless Chromium on
 * SwiftShader like viewer.mjs (whose flags and timing it reuses). Serve web/dist first:
 *   .venv/bin/python -c "from pointlift.serve import *; make_server(Site(default_dist()), port=8765).serve_forever()" &
 *   node web/bench/bent.mjs http://127.0.0.1:8765/ [--counts 10000,100000] [--patches 2,3,4] [--domes 0,0.5]
 * Prints one JSON object on stdout, a line per case on stderr.
 */
import { launchBrowser } from './browser.mjs';

const url = process.argv[2];
const arg = (name, fallback) => (process.argv.includes(name) ? process.argv[process.argv.indexOf(name) + 1] : fallback);
const counts = arg('--counts', '10000,100000').split(',').map(Number);
const patches = arg('--patches', '4').split(',').map(Number);
const domes = arg('--domes', '').split(',').filter(Boolean).map(Number);
// flat squares (the plain 2 x 2 square whatever the patch), then bent on each patch; each at every dome
const shapes = [{ bend: false, patch: 4 }, ...patches.map((patch) => ({ bend: true, patch }))];
const splats = shapes.flatMap((s) => (domes.length ? domes.map((dome) => ({ ...s, dome })) : [s]));
const { ctx, close } = await launchBrowser();
try {
  const page = await ctx.newPage();
  await page.goto(`${url}?scene=none&gui=0&shadows=0&size=640x480`);
  await page.waitForFunction(() => window.pointlift?.ready === true, null, { timeout: 60000 });
  const rows = [];
  for (const count of counts) {
    for (const splat of splats) {
      for (const mode of ['splat', 'instanced']) {
        const r = await page.evaluate(({ count, splat, mode }) => {
          const api = window.pointlift;
          api.setLooping(false);
          api.loadSynthetic(count, 1);
          api.setParams(splat);
          api.setMode(mode);
          api.setCamera({ eye: [0, 1.2, 2.0], target: [0, 0.9, 0] });
          return api.timeFrames(20, 2, 6000);
        }, { count, splat, mode });
        rows.push({ count, ...splat, mode, ...r });
        const domed = splat.dome === undefined ? '' : `, dome ${splat.dome}`;
        process.stderr.write(`${count} points, bend ${splat.bend}, patch ${splat.patch}${domed}, ${mode}: ${r.medianMs.toFixed(1)} ms (${r.frames} frames)\n`);
      }
    }
  }
  console.log(JSON.stringify({ rows }));
} finally {
  await close();
}
