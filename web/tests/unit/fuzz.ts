/**
 * The fast-check engine of the viewer's reader fuzzers: byte mutations of small valid files
 * (bit flips, inserted and cut bytes, 32-bit integers and header tokens of interest, truncation,
 * duplicated lines) and one runner with the fixed seeded budget of `make test` or, with
 * POINTLIFT_FUZZ_MINUTES set (`make fuzz`), a time budget.
 */
import fc from 'fast-check';
import { expect } from 'vitest';

const enc = new TextEncoder();
const INTS = [0, 1, -1, 255, 65535, 2 ** 31 - 1, 2 ** 31, -(2 ** 31), 2 ** 32 - 1];

type Mutation = { kind: number; pos: number; value: number; bytes: Uint8Array };
const mutation = fc.record({
  kind: fc.integer({ min: 0, max: 6 }),
  pos: fc.nat(),
  value: fc.integer({ min: 0, max: 1 << 30 }),
  bytes: fc.uint8Array({ minLength: 1, maxLength: 8 }),
});

function mutate(seed: Uint8Array, ms: Mutation[], tokens: string[]): ArrayBuffer {
  let data = Array.from(seed);
  for (const m of ms) {
    const pos = data.length ? m.pos % data.length : 0;
    switch (m.kind) {
      case 0:
        if (data.length) data[pos] ^= 1 << (m.value % 8);
        break;
      case 1:
        data.splice(pos, 0, ...m.bytes);
        break;
      case 2:
        data.splice(pos, 1 + (m.value % 32));
        break;
      case 3: {
        // a 32-bit integer of interest, little endian
        const v = INTS[m.value % INTS.length] >>> 0;
        for (let k = 0; k < 4; k++) data[pos + k] = (v >>> (8 * k)) & 255;
        break;
      }
      case 4: {
        // replace the token at pos with one of interest
        let a = pos;
        while (a < data.length && data[a] <= 32) a++;
        let b = a;
        while (b < data.length && data[b] > 32) b++;
        data.splice(a, b - a, ...enc.encode(tokens[m.value % tokens.length]));
        break;
      }
      case 5:
        data = data.slice(0, pos);
        break;
      default: {
        // duplicate a line
        const end = data.indexOf(10, pos);
        data.splice(pos, 0, ...data.slice(pos, end < 0 ? data.length : end + 1));
      }
    }
  }
  return Uint8Array.from(data.map((x) => x & 255)).buffer;
}

export const FUZZ_MINUTES = Number(process.env.POINTLIFT_FUZZ_MINUTES ?? 0);
/** vitest's time limit of a fuzz test: the budget and a minute to spare. */
export const FUZZ_TIMEOUT = FUZZ_MINUTES > 0 ? FUZZ_MINUTES * 60_000 + 60_000 : 60_000;

/** Run `check` on mutations of `seeds` (3000 seeded runs, or FUZZ_MINUTES of random ones); returns the count. */
export function fuzz(name: string, seeds: Uint8Array[], tokens: string[], check: (b: ArrayBuffer) => void): number {
  let runs = 0;
  fc.assert(
    fc.property(fc.nat({ max: seeds.length - 1 }), fc.array(mutation, { minLength: 1, maxLength: 6 }), (s, ms) => {
      runs++;
      check(mutate(seeds[s], ms, tokens));
    }),
    FUZZ_MINUTES > 0
      ? {
          seed: Date.now() % 2 ** 31,
          numRuns: Number.MAX_SAFE_INTEGER,
          interruptAfterTimeLimit: FUZZ_MINUTES * 60_000,
          markInterruptAsFailure: false,
        }
      : { seed: 20261216, numRuns: 3000 },
  );
  if (FUZZ_MINUTES > 0) console.log(`fuzz ${name} (TypeScript): ${runs} executions in ${FUZZ_MINUTES} min, no failure`);
  expect(runs).toBeGreaterThanOrEqual(FUZZ_MINUTES > 0 ? 1 : 3000);
  return runs;
}
