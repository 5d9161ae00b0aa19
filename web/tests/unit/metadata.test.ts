/** ONNX metadata_props read in TS equal model_meta.read_metadata's. */
import { describe, expect, it } from 'vitest';
import { readMetadata, splatParamsOf, trainedPoints } from '../../src/model/metadata';
import { parseSplatParams } from '../../src/splat/params';
import { V, vectorFile } from './vectors';

describe('model metadata', () => {
  it('matches Python read_metadata', () => {
    const meta = readMetadata(new Uint8Array(vectorFile(V.model.file)));
    expect(meta).toEqual(V.model.metadata);
    expect(splatParamsOf(meta)).toEqual(parseSplatParams(V.model.metadata.splat));
  });
  it('refuses bytes that are not a model', () => {
    expect(() => readMetadata(new TextEncoder().encode('ply\nformat ascii 1.0\n'))).toThrow();
    expect(() => readMetadata(new Uint8Array(vectorFile(V.model.file)).subarray(0, 20))).toThrow();
  });

  it('gives the points a model was trained at: a count, or the geometric middle of a range', () => {
    expect(trainedPoints({ points: 100000, fraction: 0.1 })).toBe(100000);
    expect(trainedPoints({ range: [10000, 300000] })).toBe(54772);
    expect(trainedPoints({ fraction: 0.1 })).toBeNaN();
    expect(trainedPoints(undefined)).toBeNaN();
  });
});
