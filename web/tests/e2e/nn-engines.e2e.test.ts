/**
 * The gl and ort-wasm engines against Python onnxruntime on fixed inputs, for
 * the real `fast` and `paper` networks (opset 17 and 9; `fast_code` takes the splat
 * code as a 4th input channel) and the op-coverage networks of tests/fixtures/web_nn.py.
 */
import type { Page } from 'playwright-core';
import type { ViteDevServer } from 'vite';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { type Index, devServer, fixtureUrl, fixtures, nnPage } from './nn-helpers';

const TOL = { gl: 2e-3, 'gl-ubo': 2e-3, 'ort-wasm': 1e-4 } as const;

let index: Index;
let server: ViteDevServer;
let base: string;
let page: Page;
let close: () => Promise<void>;

beforeAll(async () => {
  index = fixtures();
  ({ server, base } = await devServer());
  ({ page, close } = await nnPage(base));
});

afterAll(async () => {
  await close?.();
  await server?.close();
});

async function run(caseName: string, engine: keyof typeof TOL) {
  const c = index.cases.find((k) => k.name === caseName)!;
  expect(c, caseName).toBeTruthy();
  const args = [
    fixtureUrl(base, c.onnx),
    fixtureUrl(base, c.input),
    fixtureUrl(base, c.output),
    c.inputShape,
    engine,
  ] as const;
  return page.evaluate(async (a) => {
    const t = (window as unknown as { nnTest: { runCase: (...x: unknown[]) => Promise<Record<string, number>> } })
      .nnTest;
    return t.runCase(...a);
  }, args);
}

const CASES = [
  'fast',
  'fast_visible',
  'paper',
  'fast_opset9',
  'fast_coarse',
  'paper_opset9',
  'ops_conv',
  'ops_resize',
  'ops_resize_opset9',
  'ops_shuffle',
  'fast_code', // 4 channels in (RGB + splat code) and out
  'fast_smooth', // a reconstruction filter (metadata): the engine's output through the viewer's composite pass
];

describe('gl engine matches onnxruntime', () => {
  for (const name of CASES) {
    it(name, async () => {
      const r = await run(name, 'gl');
      console.log(`gl ${name}: max abs diff ${r.maxDiff.toExponential(2)}`);
      expect(r.maxDiff).toBeLessThanOrEqual(TOL.gl);
    });
  }
});

describe('gl engine with conv weights in uniform blocks', () => {
  for (const name of ['paper', 'ops_conv']) {
    it(name, async () => {
      const r = await run(name, 'gl-ubo');
      console.log(`gl-ubo ${name}: max abs diff ${r.maxDiff.toExponential(2)}`);
      expect(r.maxDiff).toBeLessThanOrEqual(TOL['gl-ubo']);
    });
  }
});

describe('ort-wasm engine matches onnxruntime', () => {
  for (const name of ['fast', 'fast_coarse', 'paper', 'fast_code', 'fast_smooth']) {
    it(name, async () => {
      const r = await run(name, 'ort-wasm');
      console.log(`ort-wasm ${name}: max abs diff ${r.maxDiff.toExponential(2)}`);
      expect(r.kind).toBe('ort-wasm');
      expect(r.maxDiff).toBeLessThanOrEqual(TOL['ort-wasm']);
    });
  }
});
