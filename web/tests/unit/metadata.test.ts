/** ONNX metadata_props read in TS equal model_meta.read_metadata's. */
import { describe, expect, it } from 'vitest';
import { readMetadata, splatParamsOf } from '../../src/model/metadata';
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
});
