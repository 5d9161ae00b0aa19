#!/usr/bin/env node
/**
 * Browser side of bench/web_nn.py: one headless Chromium, the engine test page
 * (nn-page.html on a Vite dev server), every (model, engine) pair timed in the
 * same run. Prints one JSON object on the last line of stdout.
 *
 *   node tests/e2e/nn-bench.mjs '{"models": {"fast": "/abs/fast.onnx"}, "engines": ["gl", "ort-wasm"],
 *                                "size": 720, "repeats": 3, "timeoutMs": 120000, "fill": [1, 3, 6]}'
 * With "fill" (radii): also rows for the crop pass and the hole fill (src/nn/fill.ts) at each radius on a
 * size² crop, engine "gl passes" (nn-page.ts passesCase).
 */
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { createServer } from 'vite';
import { isolateEverything } from '../../isolation.mjs';

const WEB = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
const cfg = JSON.parse(process.argv[2] ?? '{}');
const ARGS = [
  '--no-sandbox',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--no-first-run',
  '--disable-quic',
  '--disable-dev-shm-usage',
  '--enable-unsafe-swiftshader',
  '--ignore-gpu-blocklist',
  '--enable-unsafe-webgpu',
  ...(cfg.browserArgs ?? []),
];

const T0 = Date.now();
const log = (m) => process.stderr.write(`[${((Date.now() - T0) / 1000).toFixed(1)} s] ${m}\n`);
const server = await createServer({
  configFile: resolve(WEB, 'vite.config.ts'),
  root: WEB,
  logLevel: 'error',
  server: { host: '127.0.0.1', port: 0, hmr: false },
  plugins: [isolateEverything('nn-bench-isolation')],
});
await server.listen();
const base = `http://127.0.0.1:${server.httpServer.address().port}`;
const dir = mkdtempSync(resolve(tmpdir(), 'pointlift-nn-bench-'));
const ctx = await chromium.launchPersistentContext(dir, {
  executablePath: cfg.chromium ?? '/usr/bin/chromium',
  headless: true,
  args: ARGS,
});
log('server and browser up');
const results = [];
let page = null;

async function freshPage() {
  if (page) await page.close().catch(() => {});
  page = await ctx.newPage();
  await page.goto(`${base}/tests/e2e/nn-page.html`);
  await page.waitForFunction(() => window.nnTest?.ready);
}

try {
  const info = await (async () => {
    await freshPage();
    return page.evaluate(async () => {
      const gl = document.createElement('canvas').getContext('webgl2');
      const dbg = gl?.getExtension('WEBGL_debug_renderer_info');
      const adapter = navigator.gpu ? await navigator.gpu.requestAdapter().catch(() => null) : null;
      return {
        webgl: gl ? gl.getParameter(dbg ? dbg.UNMASKED_RENDERER_WEBGL : gl.RENDERER) : null,
        webgpu: adapter ? adapter.info?.description || adapter.info?.vendor || 'adapter' : null,
        isolated: crossOriginIsolated,
        threads: navigator.hardwareConcurrency,
      };
    });
  })();
  log('page ready');
  for (const engine of cfg.engines ?? ['gl', 'ort-wasm']) {
    for (const [name, file] of Object.entries(cfg.models ?? {})) {
      const shape = [1, 3, cfg.size ?? 720, cfg.size ?? 720];
      const url = `${base}/@fs${file}`;
      const t0 = Date.now();
      try {
        const r = await Promise.race([
          page.evaluate(
            ([u, s, e, n, p]) => window.nnTest.runCase(u, '', null, s, e, n, p),
            [url, shape, engine, cfg.repeats ?? 3, !!cfg.profile],
          ),
          new Promise((_, rej) =>
            setTimeout(
              () => rej(new Error(`did not finish in ${cfg.timeoutMs ?? 120000} ms`)),
              cfg.timeoutMs ?? 120000,
            ),
          ),
        ]);
        results.push({ model: name, engine, ...r });
      } catch (err) {
        results.push({
          model: name,
          engine,
          error: String(err.message ?? err).split('\n')[0],
          wallMs: Date.now() - t0,
        });
        await freshPage(); // a hung or broken engine must not take the next case with it
      }
      log(`${name} ${engine}: ${JSON.stringify(results.at(-1)).slice(0, 200)}`);
    }
  }
  if (cfg.fill?.length) {
    const size = cfg.size ?? 720;
    const ms = await page.evaluate(
      ([n, r, k]) => window.nnTest.passesCase(n, r, k),
      [size, cfg.fill, cfg.repeats ?? 5],
    );
    for (const [pass, m] of Object.entries(ms))
      results.push({ model: `${pass} pass`, engine: 'gl passes', size, ms: m });
    log(`passes: ${JSON.stringify(ms)}`);
  }
  console.log(JSON.stringify({ info, results }));
  log('done');
} finally {
  // closing can stall on open keep-alive connections; never let it hold the benchmark
  const timeout = new Promise((r) => setTimeout(r, 10_000));
  await Promise.race([ctx.close(), timeout]);
  await Promise.race([server.close(), timeout]);
  rmSync(dir, { recursive: true, force: true });
  process.exit(0);
}
