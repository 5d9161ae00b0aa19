/**
 * e2e harness: the real server (`pointlift view`), headless Debian Chromium
 * (SwiftShader WebGL2), the built viewer (web/dist), and `window.pointlift`.
 *
 *   import { openViewer } from './harness';
 *   const v = await openViewer({ assets: ['/tmp/x/person.ply'], model: '/tmp/m.onnx',
 *                                query: { size: '128x128', shadows: '0', gui: '0' } });
 *   await v.page.evaluate(() => window.pointlift.setCamera({ eye: [0, 1, 3], target: [0, 1, 0] }));
 *   const img = await v.pixels();          // { width, height, data: Uint8Array RGBA, row 0 = top }
 *   expect(v.errors).toEqual([]);          // page errors and console.error lines seen so far
 *   await v.close();                       // browser, profile dir and server all gone
 *
 * Pieces, for tests that need only some of it:
 *   startServer(assets, model?)  -> { url, close }   `.venv/bin/pointlift view ... --port 0`
 *   launchBrowser(args?)         -> { context, close }  fresh profile dir, CHROMIUM_ARGS
 *   decodePixels(json)           -> pixels from the API's base64 form
 *   writeTmp(name, bytes) / tmpDir()  files for the server to serve (removed by cleanupTmp())
 * openViewer waits until `window.pointlift.ready` (the first scene is on screen).
 * The viewer must be built first (`make setup`, or `npm run build` in web/).
 */
import { spawn, type ChildProcess } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium, type BrowserContext, type Page } from 'playwright-core';

export const WEB = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
export const REPO = resolve(WEB, '..');
export const PYTHON = resolve(REPO, '.venv/bin/python');
export const CHROMIUM = '/usr/bin/chromium';
export const CHROMIUM_ARGS = [
  '--no-sandbox',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--no-first-run',
  '--disable-quic',
  '--disable-dev-shm-usage',
  '--use-angle=swiftshader',
  '--enable-unsafe-swiftshader',
];

export interface PixelsJson {
  width: number;
  height: number;
  data: string;
}
export interface Pixels {
  width: number;
  height: number;
  data: Uint8Array;
}

export function decodePixels(p: PixelsJson): Pixels {
  return { width: p.width, height: p.height, data: new Uint8Array(Buffer.from(p.data, 'base64')) };
}

const tmpDirs: string[] = [];
/** A fresh temporary folder (removed by cleanupTmp). */
export function tmpDir(prefix = 'pointlift-e2e-'): string {
  const d = mkdtempSync(join(tmpdir(), prefix));
  tmpDirs.push(d);
  return d;
}
export function writeTmp(name: string, bytes: Uint8Array | string, dir = tmpDir()): string {
  const p = join(dir, name);
  writeFileSync(p, bytes);
  return p;
}
export function cleanupTmp() {
  for (const d of tmpDirs.splice(0)) rmSync(d, { recursive: true, force: true });
}

export interface ServerHandle {
  url: string;
  process: ChildProcess;
  close: () => Promise<void>;
}

// servers still running when the test process ends (a timed-out hook never calls close)
const running = new Set<ChildProcess>();
process.on('exit', () => {
  for (const c of running) c.kill('SIGTERM');
});

/** Start `pointlift view ASSETS [--model M] --port 0`; resolves with its URL once it listens. */
export function startServer(assets: string[] = [], model?: string, extra: string[] = []): Promise<ServerHandle> {
  const bin = resolve(REPO, '.venv/bin/pointlift');
  if (!existsSync(resolve(WEB, 'dist/index.html'))) throw new Error('web/dist is missing: run `npm run build` in web/');
  const args = ['view', ...assets, '--port', '0', ...(model ? ['--model', model] : []), ...extra];
  const child = spawn(bin, args, {
    stdio: ['ignore', 'pipe', 'pipe'],
    env: { ...process.env, POINTLIFT_WEB_DIST: resolve(WEB, 'dist') },
  });
  running.add(child);
  child.once('exit', () => running.delete(child));
  return new Promise((resolvePromise, reject) => {
    let out = '';
    const timer = setTimeout(() => {
      child.kill();
      reject(new Error(`pointlift view did not start: ${out}`));
    }, 30_000);
    const onData = (b: Buffer) => {
      out += b.toString();
      const m = out.match(/on (https?:\/\/[^\s]+\/)/);
      if (m) {
        clearTimeout(timer);
        resolvePromise({
          url: m[1],
          process: child,
          close: () =>
            new Promise((r) => {
              if (child.exitCode !== null) return r();
              child.once('exit', () => r());
              child.kill('SIGTERM');
            }),
        });
      }
    };
    child.stdout.on('data', onData);
    child.stderr.on('data', (b: Buffer) => {
      out += b.toString();
    });
    child.once('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`pointlift view exited (${code}): ${out}`));
    });
  });
}

/** Headless chromium on a fresh profile dir (removed on close). */
export async function launchBrowser(
  extraArgs: string[] = [],
): Promise<{ context: BrowserContext; close: () => Promise<void> }> {
  const dir = mkdtempSync(join(tmpdir(), 'pointlift-chromium-'));
  const context = await chromium.launchPersistentContext(dir, {
    executablePath: CHROMIUM,
    headless: true,
    args: [...CHROMIUM_ARGS, ...extraArgs],
    viewport: { width: 800, height: 600 },
  });
  return {
    context,
    close: async () => {
      await context.close();
      rmSync(dir, { recursive: true, force: true });
    },
  };
}

export interface ViewerOptions {
  assets?: string[];
  model?: string;
  /** more `pointlift view` arguments, e.g. ['--up', '-y'] */
  serverArgs?: string[];
  /** URL query parameters, e.g. { size: '128x128', shadows: '0', gui: '0', count: '3', 'xr-emulator': 'quest3' } */
  query?: Record<string, string>;
  browserArgs?: string[];
  /** ms to wait for window.pointlift.ready (default 60 s) */
  timeout?: number;
}

export interface ViewerHandle {
  url: string;
  page: Page;
  context: BrowserContext;
  server: ServerHandle;
  /** page errors and console.error messages seen so far */
  errors: string[];
  /** every console line, for debugging */
  console: string[];
  /** render one frame and read it back */
  pixels: () => Promise<Pixels>;
  close: () => Promise<void>;
}

/** Server + browser + page on the viewer, ready (`window.pointlift.ready`). */
export async function openViewer(opts: ViewerOptions = {}): Promise<ViewerHandle> {
  const server = await startServer(opts.assets ?? [], opts.model, opts.serverArgs);
  let browser: Awaited<ReturnType<typeof launchBrowser>> | null = null;
  try {
    browser = await launchBrowser(opts.browserArgs);
    const page = await browser.context.newPage();
    const errors: string[] = [];
    const lines: string[] = [];
    page.on('pageerror', (e) => errors.push(`pageerror: ${e.message}`));
    page.on('console', (m) => {
      lines.push(`${m.type()}: ${m.text()}`);
      if (m.type() === 'error') errors.push(m.text());
    });
    const query = new URLSearchParams({ gui: '0', ...(opts.query ?? {}) }).toString();
    const url = `${server.url}?${query}`;
    await page.goto(url);
    try {
      await page.waitForFunction(
        () => (window as unknown as { pointlift?: { ready: boolean } }).pointlift?.ready === true,
        null,
        { timeout: opts.timeout ?? 60_000 },
      );
    } catch (err) {
      throw new Error(`viewer not ready at ${url}: ${(err as Error).message}\n${[...errors, ...lines].join('\n')}`);
    }
    const b = browser;
    return {
      url,
      page,
      context: b.context,
      server,
      errors,
      console: lines,
      pixels: async () => decodePixels(await page.evaluate(() => window.pointlift.readPixels())),
      close: async () => {
        await b.close();
        await server.close();
      },
    };
  } catch (err) {
    await browser?.close();
    await server.close();
    throw err;
  }
}

/**
 * The first frame the network has enhanced: renders one (an ort engine starts its asynchronous
 * run on it), waits until the enhancer has timed a run, and reads the next frame back.
 */
export async function enhancedPixels(v: ViewerHandle, timeout = 20_000): Promise<Pixels> {
  await v.pixels();
  await v.page.waitForFunction(
    () => (window.pointlift.viewer.getEnhancer() as unknown as { msPerEye: number[] }).msPerEye[0] > 0,
    null,
    { timeout },
  );
  return v.pixels();
}

/** Pixels that differ from `bg` (RGB, 0-255) by more than `tol` in any channel. */
export function foreground(p: Pixels, bg: [number, number, number] = [255, 255, 255], tol = 8) {
  let count = 0,
    minX = Infinity,
    minY = Infinity,
    maxX = -1,
    maxY = -1;
  for (let y = 0; y < p.height; y++) {
    for (let x = 0; x < p.width; x++) {
      const o = 4 * (y * p.width + x);
      if (
        Math.abs(p.data[o] - bg[0]) > tol ||
        Math.abs(p.data[o + 1] - bg[1]) > tol ||
        Math.abs(p.data[o + 2] - bg[2]) > tol
      ) {
        count++;
        if (x < minX) minX = x;
        if (x > maxX) maxX = x;
        if (y < minY) minY = y;
        if (y > maxY) maxY = y;
      }
    }
  }
  return { count, box: count ? { minX, minY, maxX, maxY } : null };
}

/** A crop tensor the network was fed (the enhancer's test hook `lastCrop`), as plain numbers. */
export interface Crop {
  c: number;
  h: number;
  w: number;
  rect: { x: number; y: number; w: number; h: number };
  data: number[];
}

/** The next crop tensor the network is fed. */
export async function nextCrop(v: ViewerHandle, timeout = 20_000): Promise<Crop> {
  await v.page.evaluate(() => {
    const e = window.pointlift.viewer.getEnhancer() as unknown as { captureCrop: boolean; lastCrop: unknown };
    e.lastCrop = null;
    e.captureCrop = true;
  });
  await v.pixels(); // a frame; an ort engine busy with an earlier run takes the crop a frame later
  await v.page.waitForFunction(
    () => (window.pointlift.viewer.getEnhancer() as unknown as { lastCrop: unknown }).lastCrop !== null,
    null,
    { timeout },
  );
  return v.page.evaluate(() => {
    const c = (window.pointlift.viewer.getEnhancer() as unknown as { lastCrop: Crop & { data: Float32Array } })
      .lastCrop;
    return { ...c, data: Array.from(c.data) };
  });
}
