#!/usr/bin/env node
/**
 * Browser half of bench/web_loading.py: opens the viewer at URL (served with the clouds as
 * its scene.json assets) in headless Chromium and loads each asset alone through the loading
 * worker, reporting the worker's ms per stage (download, parse, normalise, kNN grid, normals,
 * spacing), the wall time and the frames the page drew meanwhile. Prints one JSON object.
 *   node web/bench/loading.mjs URL
 */
import { launchBrowser } from './browser.mjs';

const url = process.argv[2];
const { ctx, close } = await launchBrowser({ ignoreGpuBlocklist: false });
try {
  const page = await ctx.newPage();
  await page.goto(`${url}?scene=none&gui=0&shadows=0&size=64x48&mode=points`);
  await page.waitForFunction(() => window.pointlift?.ready === true, null, { timeout: 60000 });
  const scene = await page.evaluate(async () => (await fetch('scene.json')).json());
  const rows = [];
  for (const asset of scene.assets) {
    rows.push(await page.evaluate(async (asset) => {
      const api = window.pointlift;
      const frames = api.state().frames;
      const t0 = performance.now();
      await api.loadScene({ assets: [asset] });
      const wall = performance.now() - t0;
      const cloud = api.loader.sources[0].buffers.cloud;
      return { name: asset.name, points: cloud.count, wallMs: wall, framesDuring: api.state().frames - frames,
        estimated: cloud.normalsEstimated, ...cloud.timings };
    }, asset));
  }
  console.log(JSON.stringify({ rows }));
} finally {
  await close();
}
