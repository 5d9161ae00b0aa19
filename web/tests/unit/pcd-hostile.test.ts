/**
 * The viewer's PCD reader under fast-check: mutations of the valid test-vector files (ascii,
 * binary, LZF-compressed, organised with NaN holes, packed colours) either parse to finite
 * points with colours in [0, 1] or fail with a one-line PcdError naming the file.
 */
import { describe, expect, it } from 'vitest';
import { PcdError, parsePcd } from '../../src/io/pcd';
import { FUZZ_TIMEOUT, fuzz } from './fuzz';
import { V, vectorFile } from './vectors';

const SEEDS: Uint8Array[] = V.pcd.map((c: { file: string }) => new Uint8Array(vectorFile(c.file)));
const TOKENS = [
  '0',
  '1',
  '-1',
  '1e39',
  'nan',
  'inf',
  '4294967295',
  '2147483648',
  '99999999999999999999',
  'VERSION',
  'FIELDS',
  'SIZE',
  'TYPE',
  'COUNT',
  'WIDTH',
  'HEIGHT',
  'VIEWPOINT',
  'POINTS',
  'DATA',
  'ascii',
  'binary',
  'binary_compressed',
  'rgb',
  'rgba',
  'normal_x',
  'F',
  'U',
  'I',
  '8',
  '\n',
  '',
];

describe('PCD reader under fast-check', () => {
  it(
    'every mutated file parses to finite points or fails with a one-line PcdError',
    () => {
      expect(SEEDS.length).toBeGreaterThanOrEqual(5);
      fuzz('pcd', SEEDS, TOKENS, (buffer) => {
        try {
          const c = parsePcd(buffer, 'fuzz.pcd');
          expect(c.positions.length).toBe(3 * c.count);
          expect(c.colors.length).toBe(3 * c.count);
          expect(c.positions.every(Number.isFinite)).toBe(true);
          expect(c.colors.every((v) => v >= 0 && v <= 1)).toBe(true);
          if (c.normals) expect(c.normals.every(Number.isFinite)).toBe(true);
        } catch (e) {
          if (!(e instanceof PcdError)) throw e;
          expect(e.message.startsWith('fuzz.pcd: ') && !e.message.includes('\n')).toBe(true);
        }
      });
    },
    FUZZ_TIMEOUT,
  );
});
