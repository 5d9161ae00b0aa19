/**
 * engine=auto: build every engine this browser offers, time each on the real
 * tile and keep the fastest (on a CPU-only WebGL such as SwiftShader ort-wasm
 * wins by far; on a real GPU the gl engine should).
 *
 * Candidates: gl (always: the enhancer cannot exist without WebGL2 float render
 * targets), ort-webgpu when navigator.gpu gives an adapter, ort-wasm. Each gets
 * one warm-up run (compiles shaders / kernels) and TIMED_RUNS timed runs, each
 * bracketed by GPU syncs the way the per-eye ms are measured without timer
 * queries. The ort runs include what a frame pays to leave WebGL: the crop
 * read-back and the upload of the result. A candidate whose warm-up exceeds
 * SLOW_FIRST_RUN_MS is not timed further (its warm-up ms stand for it), which
 * caps the probe at a few seconds.
 */
import { type GlEngine, syncGpu } from './gl/engine';
import { OrtEngine, hasWebGpu } from './ort/engine';

export type ProbedEngine = 'gl' | 'ort-webgpu' | 'ort-wasm';

export interface ProbeResult {
  engine: ProbedEngine;
  /** ms of the warm-up run (null when the engine could not be built or run) */
  firstMs: number | null;
  /** mean ms of the timed runs (null when skipped: failed, or a too slow warm-up) */
  ms: number | null;
  /** why the engine was not timed, if it was not */
  note?: string;
}

export interface EngineProbe {
  chosen: ProbedEngine;
  candidates: ProbeResult[];
  /** wall ms of the whole probe */
  totalMs: number;
}

export const TIMED_RUNS = 3;
export const SLOW_FIRST_RUN_MS = 2000;

/** One run of a candidate on a tile×tile input; resolves when the GPU is done with it. */
type Runner = () => Promise<void> | void;

async function time(run: Runner): Promise<number> {
  const t0 = performance.now();
  await run();
  return performance.now() - t0;
}

/** Warm up and time one candidate. */
async function probe(engine: ProbedEngine, run: Runner): Promise<ProbeResult> {
  const firstMs = await time(run);
  if (firstMs > SLOW_FIRST_RUN_MS) {
    return {
      engine,
      firstMs,
      ms: null,
      note: `warm-up took ${firstMs.toFixed(0)} ms (> ${SLOW_FIRST_RUN_MS}); not timed further`,
    };
  }
  let sum = 0;
  for (let i = 0; i < TIMED_RUNS; i++) sum += await time(run);
  return { engine, firstMs, ms: sum / TIMED_RUNS };
}

/** Lower is better: the timed mean, else (all slow) the warm-up; failures last. */
function score(r: ProbeResult): number {
  if (r.ms !== null) return r.ms;
  if (r.firstMs !== null) return 1e9 + r.firstMs;
  return Infinity;
}

/**
 * Time the candidates and return the winner: `ort` is the winning ort engine
 * (the other ort engines are disposed), null when gl won. The gl engine's
 * network is released when it loses (its texture pool stays: the crop and
 * composite passes of every engine use it). Throws when no candidate can run
 * the model, with each candidate's reason.
 */
export async function chooseEngine(
  glEngine: GlEngine,
  model: Uint8Array,
  tile: number,
): Promise<{ ort: OrtEngine | null; probe: EngineProbe }> {
  const gl = glEngine.gl,
    pool = glEngine.pool;
  const t0 = performance.now();
  const results: ProbeResult[] = [];
  const orts = new Map<ProbedEngine, OrtEngine>();
  const input = pool.acquire(glEngine.inputChannels, tile, tile, glEngine.maxSize);
  try {
    // the pool's texture holds whatever was there: clear it so every engine sees the same (black) tile
    // (with a 4-channel model, its splat code is 0 too: all background)
    gl.bindFramebuffer(gl.FRAMEBUFFER, input.fbo);
    gl.viewport(0, 0, input.texW, input.texH);
    gl.disable(gl.SCISSOR_TEST);
    gl.colorMask(true, true, true, true);
    gl.clearColor(0, 0, 0, 0);
    gl.clear(gl.COLOR_BUFFER_BIT);

    try {
      glEngine.prepare(tile, tile); // throws naming an unsupported op
      results.push(
        await probe('gl', () => {
          gl.bindFramebuffer(gl.FRAMEBUFFER, input.fbo);
          syncGpu(gl); // nothing earlier is counted
          glEngine.run(input);
          syncGpu(gl); // run() leaves its output bound
        }),
      );
    } catch (err) {
      results.push({ engine: 'gl', firstMs: null, ms: null, note: (err as Error).message });
    }

    const ortKinds: ProbedEngine[] = (await hasWebGpu()) ? ['ort-webgpu', 'ort-wasm'] : ['ort-wasm'];
    for (const kind of ortKinds) {
      try {
        const ort = await OrtEngine.create(model, {
          backend: kind === 'ort-webgpu' ? 'webgpu' : 'wasm',
          warmup: null,
          inputChannels: glEngine.inputChannels,
        });
        orts.set(kind, ort);
        results.push(
          await probe(kind, async () => {
            gl.bindFramebuffer(gl.FRAMEBUFFER, input.fbo);
            syncGpu(gl);
            const y = await ort.run(glEngine.read(input), tile, tile);
            const out = glEngine.upload(y.data, y.c, y.h, y.w);
            gl.bindFramebuffer(gl.FRAMEBUFFER, out.fbo);
            syncGpu(gl);
            pool.release(out);
          }),
        );
      } catch (err) {
        results.push({ engine: kind, firstMs: null, ms: null, note: (err as Error).message });
      }
    }
  } catch (err) {
    for (const o of orts.values()) o.dispose();
    throw err;
  } finally {
    pool.release(input);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  const best = results.reduce((a, b) => (score(b) < score(a) ? b : a));
  if (score(best) === Infinity) {
    for (const o of orts.values()) o.dispose();
    throw new Error(`no engine can run this model: ${results.map((r) => `${r.engine}: ${r.note}`).join('; ')}`);
  }
  for (const [kind, o] of orts) if (kind !== best.engine) o.dispose();
  if (best.engine !== 'gl') glEngine.releaseNetwork();
  return {
    ort: best.engine === 'gl' ? null : orts.get(best.engine)!,
    probe: { chosen: best.engine, candidates: results, totalMs: performance.now() - t0 },
  };
}

/** "gl 12.3, ort-wasm 0.8 ms" (a skipped candidate: its warm-up ms with "first", or "failed"). */
export function probeSummary(p: EngineProbe): string {
  return (
    p.candidates
      .map(
        (r) =>
          `${r.engine} ${
            r.ms !== null ? r.ms.toFixed(1) : r.firstMs !== null ? `${r.firstMs.toFixed(0)} first` : 'failed'
          }`,
      )
      .join(', ') + ' ms'
  );
}
