/**
 * Hostile PLY files in the viewer's reader: the reproducers of the hardening issue (each a PlyError,
 * one line naming the file, nothing allocated for counts the body cannot hold) and fast-check
 * mutations of small valid files. The fuzz budget is fixed and seeded here; `make fuzz` sets
 * POINTLIFT_FUZZ_MINUTES for a long run.
 */
import { describe, expect, it } from 'vitest';
import { MAX_COUNT, parsePly, PlyError, writePly } from '../../src/io/ply';
import { FUZZ_TIMEOUT, fuzz } from './fuzz';

const enc = new TextEncoder();
const concat = (...parts: Uint8Array[]): ArrayBuffer => {
  const out = new Uint8Array(parts.reduce((s, p) => s + p.length, 0));
  let o = 0;
  for (const p of parts) {
    out.set(p, o);
    o += p.length;
  }
  return out.buffer;
};
const ply = (header: string[], body: Uint8Array | string = '', fmt = 'ascii'): ArrayBuffer =>
  concat(
    enc.encode(['ply', `format ${fmt} 1.0`, ...header, 'end_header', ''].join('\n')),
    typeof body === 'string' ? enc.encode(body) : body,
  );
const XYZ = ['property float x', 'property float y', 'property float z'];
const LE = 'binary_little_endian';

const refuses = (buffer: ArrayBuffer, problem: RegExp) => {
  let error: unknown = null;
  try {
    parsePly(buffer, 'bad.ply');
  } catch (e) {
    error = e;
  }
  expect(error).toBeInstanceOf(PlyError);
  const message = (error as Error).message;
  expect(message.startsWith('bad.ply: ')).toBe(true);
  expect(message).not.toContain('\n');
  expect(message).toMatch(problem);
};

describe("PLY reader on the issue's reproducers", () => {
  it('an element of 10^10 items before the vertices: refused at once, not skipped item by item', () => {
    refuses(
      ply(['element junk 10000000000', 'property uchar a', 'element vertex 1', ...XYZ], new Uint8Array(13), LE),
      new RegExp(`limit is ${MAX_COUNT}`),
    );
    // under the limit but more than the body holds: the skip is one bounds check
    refuses(
      ply(['element junk 2000000000', 'property uchar a', 'element vertex 1', ...XYZ], new Uint8Array(13), LE),
      /truncated binary body in element 'junk'/,
    );
    refuses(
      ply(['element junk 2000000000', 'property list uchar int a', 'element vertex 1', ...XYZ], new Uint8Array(13), LE),
      /truncated binary body in element 'junk'/,
    );
  });

  it('element vertex 2147483648 is a PlyError, not a RangeError', () => {
    refuses(ply(['element vertex 2147483648', ...XYZ], new Uint8Array(12), LE), /limit is 2147483647/);
  });

  it('10^9 vertices on a 12-byte body: truncation reported before allocating', () => {
    refuses(ply(['element vertex 1000000000', ...XYZ], new Uint8Array(12), LE), /needs 12000000000 bytes/);
    refuses(ply(['element vertex 1000000000', ...XYZ], '0 0 0\n'), /body is too short/);
    // the bound is exact: the shortest body of 2 vertices (no newline after the last) still parses
    expect(parsePly(ply(['element vertex 2', ...XYZ], '0 0 0\n1 1 1'), 'ok.ply').count).toBe(2);
  });

  it('a negative list count is a PlyError, not a DataView RangeError', () => {
    const body = new Uint8Array(1 + 12 + 12);
    body[0] = 0xff; // char -1
    refuses(
      ply(['element face 1', 'property list char int vertex_indices', 'element vertex 1', ...XYZ], body, LE),
      /negative list length -1/,
    );
  });

  it('1e39 (finite as a double, Infinity as float32) is refused, as are NaN colours', () => {
    refuses(ply(['element vertex 1', ...XYZ], '1e39 0 0\n'), /NaN or Inf coordinates/);
    const d = new DataView(new ArrayBuffer(24));
    d.setFloat64(0, 1e300, true);
    refuses(
      ply(
        ['element vertex 1', 'property double x', 'property double y', 'property double z'],
        new Uint8Array(d.buffer),
        LE,
      ),
      /NaN or Inf coordinates/,
    );
    refuses(
      ply(
        ['element vertex 1', ...XYZ, 'property float red', 'property float green', 'property float blue'],
        '0 0 0 nan 0.5 0.5\n',
      ),
      /NaN or Inf colours/,
    );
  });

  it('duplicate properties and elements, and counts that are not whole numbers', () => {
    refuses(ply(['element vertex 1', 'property float x', ...XYZ], '0 0 0 0\n'), /occurs twice/);
    refuses(ply(['element vertex 1', ...XYZ, 'element vertex 1', ...XYZ], '0 0 0\n0 0 0\n'), /declared twice/);
    refuses(ply(['element vertex 1e3', ...XYZ], '0 0 0\n'), /bad PLY header line 3/);
  });
});

// --- fuzzing ------------------------------------------------------------------------------------------------------
const cloud = (n: number) => {
  const positions = new Float32Array(3 * n),
    colors = new Float32Array(3 * n),
    normals = new Float32Array(3 * n);
  for (let i = 0; i < 3 * n; i++) {
    positions[i] = (i % 7) / 7;
    colors[i] = (i % 5) / 4;
    normals[i] = i % 3 === 2 ? 1 : 0;
  }
  return { count: n, positions, colors, normals };
};
const SEEDS: Uint8Array[] = [
  writePly(cloud(4)),
  writePly({ ...cloud(3), normals: null }),
  new Uint8Array(
    ply(
      ['element vertex 3', ...XYZ, 'property uchar red', 'property uchar green', 'property uchar blue'],
      '0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n',
    ),
  ),
  new Uint8Array(
    ply(
      ['element face 1', 'property list uchar int vertex_indices', 'element vertex 2', ...XYZ],
      new Uint8Array(concat(Uint8Array.of(1, 0, 0, 0, 0), new Uint8Array(24))),
      LE,
    ),
  ),
  new Uint8Array(ply(['element vertex 2', ...XYZ], new Uint8Array(24), 'binary_big_endian')),
];
const TOKENS = [
  '0',
  '-1',
  '1e39',
  'nan',
  'inf',
  '4294967295',
  '2147483648',
  '99999999999999999999',
  'list',
  'uchar',
  'char',
  'int',
  'uint',
  'double',
  'vertex',
  'face',
  'element',
  'property',
  'x',
  'red',
  'end_header',
  '\n',
  '',
];

describe('PLY reader under fast-check', () => {
  it(
    'every mutated file parses to finite points or fails with a one-line PlyError',
    () => {
      fuzz('ply', SEEDS, TOKENS, (buffer) => {
        try {
          const c = parsePly(buffer, 'fuzz.ply');
          expect(c.positions.length).toBe(3 * c.count);
          expect(c.colors.length).toBe(3 * c.count);
          expect(c.positions.every(Number.isFinite) && c.colors.every(Number.isFinite)).toBe(true);
        } catch (e) {
          if (!(e instanceof PlyError)) throw e;
          expect(e.message.startsWith('fuzz.ply: ') && !e.message.includes('\n')).toBe(true);
        }
      });
    },
    FUZZ_TIMEOUT,
  );
});
