/**
 * Screenshot of the viewer for the README (docs/images/viewer.png).
 *
 *   .venv/bin/pointlift view demo/person.ply --port 8765 &
 *   node docs/screenshot.mjs [URL] [OUT.png]
 *
 * Drives headless Debian Chromium (SwiftShader WebGL2) with web/node_modules'
 * playwright-core, waits for the first scene, places the camera with the
 * viewer's test API (window.pointlift) and saves a 960x600 screenshot.
 */
import { mkdtempSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const require = createRequire(new URL('../web/package.json', import.meta.url));
const { chromium } = require('playwright-core');

const url = process.argv[2] ?? 'http://127.0.0.1:8765/?xr-emulator=quest3';
const out = process.argv[3] ?? 'docs/images/viewer.png';
const profile = mkdtempSync(join(tmpdir(), 'pointlift-shot-'));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: '/usr/bin/chromium', headless: true, viewport: { width: 960, height: 600 },
  args: ['--no-sandbox', '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--no-first-run', '--disable-quic', '--disable-dev-shm-usage', '--use-angle=swiftshader',
    '--enable-unsafe-swiftshader'],
});
try {
  const page = context.pages()[0] ?? await context.newPage();
  await page.goto(url);
  await page.waitForFunction(() => window.pointlift?.ready, null, { timeout: 120_000 });
  await page.evaluate(() => window.pointlift.setCamera({ eye: [1.2, 1.3, 2.4], target: [0, 0.95, 0] }));
  await page.waitForTimeout(3000);   // let the stats overlay settle
  await page.screenshot({ path: out });
  console.log(`wrote ${out}`);
} finally {
  await context.close();
  rmSync(profile, { recursive: true, force: true });
}
