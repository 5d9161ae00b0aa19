/**
 * The headless Chromium every browser bench here drives: SwiftShader WebGL2, a throwaway
 * profile, nothing fetched from outside. `close()` ends it and removes the profile.
 */
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';

export async function launchBrowser({ ignoreGpuBlocklist = true } = {}) {
  const args = ['--no-sandbox', '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--no-first-run', '--disable-quic', '--disable-dev-shm-usage', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
    ...(ignoreGpuBlocklist ? ['--ignore-gpu-blocklist'] : [])];
  const dir = mkdtempSync(join(tmpdir(), 'pointlift-bench-'));
  const ctx = await chromium.launchPersistentContext(dir, { executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', headless: true, args });
  const close = async () => {
    await ctx.close();
    rmSync(dir, { recursive: true, force: true });
  };
  return { ctx, close };
}
