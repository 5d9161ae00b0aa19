#!/usr/bin/env node
/**
 * Browser half of bench/web_density.py: opens the viewer at URL (served with the sampled
 * clouds as its scene.json assets) in headless Chromium, loads each cloud alone and draws it
 * from every camera of JOB.json with each SplatParams variant of it, at JOB's size. Each
 * frame comes back as a packed bit mask (row 0 = top, 8 pixels per byte, first pixel in the
 * high bit: numpy's unpackbits) of the pixels that are not the background colour. Writes
 * OUT.json: per cloud its points, spacing, density scale and bounds as the viewer has them,
 * and the masks by variant and view.
 *   node web/bench/density.mjs URL JOB.json OUT.json
 * JOB = {width, height, tol, variants: {label: SplatParams}, views: [{eye, target, fov}], mins: {name: [x, y, z]}}
 * mins: each cloud's lowest corner as Python reads the file; should the viewer place the cloud
 * elsewhere, the cameras move with it (and OUT reports the offset).
 */
import { readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { launchBrowser } from './browser.mjs';

const [url, jobPath, outPath] = process.argv.slice(2);
const job = JSON.parse(readFileSync(jobPath, 'utf8'));
const { ctx, close } = await launchBrowser();
try {
  const page = await ctx.newPage();
  await page.goto(`${url}?scene=none&gui=0&shadows=0&size=${job.width}x${job.height}`);
  await page.waitForFunction(() => window.pointlift?.ready === true, null, { timeout: 60000 });
  const gl = await page.evaluate(() => {
    const g = window.pointlift.viewer.renderer.getContext();
    const ext = g.getExtension('WEBGL_debug_renderer_info');
    return ext ? g.getParameter(ext.UNMASKED_RENDERER_WEBGL) : g.getParameter(g.RENDERER);
  });
  const scene = await page.evaluate(async () => (await fetch('scene.json')).json());
  const clouds = [];
  for (const asset of scene.assets) {
    const loaded = await page.evaluate(async ({ asset, job }) => {
      const api = window.pointlift;
      api.setLooping(false);
      api.setSize(job.width, job.height);
      const state = await api.loadScene({ assets: [asset] });
      return { errors: state.errors, person: state.people[0] };
    }, { asset, job });
    if (loaded.errors.length || !loaded.person) throw new Error(`${asset.name}: ${loaded.errors.join('; ') || 'not loaded'}`);
    const min = job.mins[asset.name];
    const offset = loaded.person.bounds.min.map((v, k) => v - min[k]);
    const shift = (a) => a.map((v, k) => v + offset[k]);
    const views = job.views.map((v) => ({ ...v, eye: shift(v.eye), target: shift(v.target) }));
    const masks = {};
    const t0 = Date.now();
    for (const [label, params] of Object.entries(job.variants)) {
      masks[label] = [];
      for (const view of views) {
        masks[label].push(await page.evaluate(({ params, view, tol }) => {
          const api = window.pointlift;
          api.setParams(params);
          api.setCamera(view);
          const px = api.viewer.capture();
          const bg = params.background.map((x) => Math.round(x * 255));
          const bits = new Uint8Array(Math.ceil((px.width * px.height) / 8));
          for (let i = 0, o = 0; i < px.width * px.height; i++, o += 4) {
            if (Math.abs(px.data[o] - bg[0]) > tol || Math.abs(px.data[o + 1] - bg[1]) > tol
              || Math.abs(px.data[o + 2] - bg[2]) > tol) bits[i >> 3] |= 0x80 >> (i & 7);
          }
          let s = '';
          for (let i = 0; i < bits.length; i += 0x8000) s += String.fromCharCode(...bits.subarray(i, i + 0x8000));
          return { width: px.width, height: px.height, bits: btoa(s) };
        }, { params, view, tol: job.tol }));
      }
    }
    const p = loaded.person;
    clouds.push({ name: asset.name, points: p.points, spacing: p.spacing, densityScale: p.densityScale, bounds: p.bounds, offset,
      seconds: (Date.now() - t0) / 1000, masks });
    process.stderr.write(`${asset.name}: ${p.points} points, ${((Date.now() - t0) / 1000).toFixed(1)} s\n`);
  }
  writeFileSync(outPath, JSON.stringify({ gl, clouds }));
} finally {
  await close();
}
