/**
 * Helpers of the nn browser tests: the Python-written test vectors, a Vite dev
 * server for the engine test page, and headless Debian Chromium.
 */
import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { type BrowserContext, type Page, chromium } from 'playwright-core';
import { type ViteDevServer, createServer } from 'vite';
import { isolateEverything } from '../../isolation.mjs';

export const WEB = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
export const REPO = resolve(WEB, '..');
export const FIXTURES = resolve(REPO, '.cache/web-nn');

export interface Case {
  name: string;
  arch: string;
  opset: number;
  onnx: string;
  input: string;
  output: string;
  inputShape: number[];
  outputShape: number[];
  ops: string[];
  nodes: number;
  initializers: number;
  params: number;
  metadata: Record<string, string>;
}
export interface Index {
  size: number;
  cases: Case[];
  bad: { unsupported: string; unsupportedOp: string; corrupt: string };
}

/** Write (or reuse) the test vectors with the repository's Python. */
export function fixtures(): Index {
  const py = resolve(REPO, '.venv/bin/python');
  execFileSync(py, [resolve(REPO, 'tests/fixtures/web_nn.py'), FIXTURES], { stdio: ['ignore', 'ignore', 'inherit'] });
  return JSON.parse(readFileSync(resolve(FIXTURES, 'index.json'), 'utf8')) as Index;
}

/** URL under which the dev server serves a fixture file. */
export const fixtureUrl = (base: string, file: string) => `${base}/@fs${resolve(FIXTURES, file)}`;

export async function devServer(): Promise<{ server: ViteDevServer; base: string }> {
  const server = await createServer({
    configFile: resolve(WEB, 'vite.config.ts'),
    root: WEB,
    logLevel: 'error',
    server: { host: '127.0.0.1', port: 0, strictPort: false, hmr: false },
    // COOP/COEP on every dev response (workers of threaded WASM need COEP too), as the Python server does
    plugins: [isolateEverything('nn-test-isolation')],
  });
  await server.listen();
  const addr = server.httpServer!.address();
  const port = typeof addr === 'object' && addr ? addr.port : 0;
  return { server, base: `http://127.0.0.1:${port}` };
}

export const CHROMIUM_ARGS = [
  '--no-sandbox',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--no-first-run',
  '--disable-quic',
  '--disable-dev-shm-usage',
  '--enable-unsafe-swiftshader',
  '--ignore-gpu-blocklist',
];

export async function browser(extraArgs: string[] = []): Promise<{ ctx: BrowserContext; close: () => Promise<void> }> {
  const dir = mkdtempSync(resolve(tmpdir(), 'pointlift-nn-'));
  const ctx = await chromium.launchPersistentContext(dir, {
    executablePath: '/usr/bin/chromium',
    headless: true,
    args: [...CHROMIUM_ARGS, ...extraArgs],
  });
  return {
    ctx,
    close: async () => {
      await ctx.close();
      rmSync(dir, { recursive: true, force: true });
    },
  };
}

/** tests/e2e/nn-page.html of the dev server at `base` in a fresh Chromium, once its test API is ready. */
export async function nnPage(base: string): Promise<{ page: Page; close: () => Promise<void> }> {
  const b = await browser();
  const page = await b.ctx.newPage();
  page.on('pageerror', (e) => console.error('page error:', e.message));
  await page.goto(`${base}/tests/e2e/nn-page.html`);
  await page.waitForFunction(() => (window as unknown as { nnTest?: { ready: boolean } }).nnTest?.ready);
  return { page, close: b.close };
}
