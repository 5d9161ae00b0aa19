/** ONNX metadata_props read in TS equal model_meta.read_metadata's. */
import { describe, expect, it } from 'vitest';
import {
  INT_KEYS,
  LAYOUTS,
  OnnxError,
  type OutputFilter,
  dataChannelsOf,
  filterSigma,
  holeFillOf,
  inputChannelsOf,
  outputFilterOf,
  readMetadata,
  splatParamsOf,
  trainedPoints,
} from '../../src/model/metadata';
import { parseSplatParams } from '../../src/splat/params';
import { V, vectorFile } from './vectors';

/** A ModelProto of ir_version, an empty graph and these metadata_props (field 14: key 1, value 2). */
function withMetadata(props: Record<string, string>): Uint8Array {
  const varint = (n: number) => {
    const out: number[] = [];
    do {
      out.push((n & 0x7f) | (n > 0x7f ? 0x80 : 0));
      n >>>= 7;
    } while (n);
    return out;
  };
  const len = (field: number, bytes: number[]) => [...varint(field * 8 + 2), ...varint(bytes.length), ...bytes];
  const str = (field: number, s: string) => len(field, [...new TextEncoder().encode(s)]);
  const entries = Object.entries(props).flatMap(([k, v]) => len(14, [...str(1, k), ...str(2, v)]));
  return Uint8Array.from([8, 8, ...len(7, []), ...entries]); // ir_version 8, an empty graph
}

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

  it('reads input_channels as an int, 3 when absent (older files), as read_metadata does', () => {
    expect(INT_KEYS.has('pointlift.input_channels')).toBe(true);
    expect(V.model.metadata.input_channels).toBe(3); // Python writes it for every export
    const absent = readMetadata(withMetadata({ 'pointlift.arch': 'fast', 'pointlift.layout': LAYOUTS[3] }));
    expect(absent.input_channels).toBe(3);
    expect(inputChannelsOf(absent)).toBe(3);
    const four = readMetadata(withMetadata({ 'pointlift.input_channels': '4', 'pointlift.layout': LAYOUTS[4] }));
    expect(four.input_channels).toBe(4);
    expect(inputChannelsOf(four)).toBe(4);
    expect(inputChannelsOf({})).toBe(3);
    expect(readMetadata(withMetadata({ 'pointlift.input_channels': ' +4 ' })).input_channels).toBe(4); // int(' +4 ')
  });

  it('has the two layouts of model_meta.LAYOUTS', () => {
    expect(LAYOUTS).toEqual({ 3: 'NCHW float32 RGB [0,1]', 4: 'NCHW float32 RGBA [0,1], A = splat code' });
  });

  it('refuses an input_channels that is not an int, or not 3 or 4, with a clear message', () => {
    for (const bad of ['four', '4.5', '4px', '', '0x4'])
      expect(() => readMetadata(withMetadata({ 'pointlift.input_channels': bad })), bad).toThrow(
        /pointlift\.input_channels is not an integer/,
      );
    for (const n of ['1', '2', '5', '0', '-3']) {
      const meta = readMetadata(withMetadata({ 'pointlift.input_channels': n }));
      expect(meta.input_channels).toBe(Number(n));
      expect(() => inputChannelsOf(meta)).toThrow(OnnxError);
      expect(() => inputChannelsOf(meta)).toThrow(
        new RegExp(`input_channels is ${n}: the viewer runs models of 3 \\(RGB\\) or 4 \\(RGB \\+ splat code\\)`),
      );
    }
    expect(() => inputChannelsOf({ input_channels: '4' })).toThrow(/input_channels is "4"/); // not parsed: not an int
  });

  it('refuses a layout that names the other channel count; other layout strings pass', () => {
    expect(() => inputChannelsOf({ input_channels: 3, layout: LAYOUTS[4] })).toThrow(/contradicts.*input_channels 3/);
    expect(() => inputChannelsOf({ layout: LAYOUTS[4] })).toThrow(/contradicts/); // absent: 3
    expect(() => inputChannelsOf({ input_channels: 4, layout: LAYOUTS[3] })).toThrow(/contradicts.*input_channels 4/);
    expect(inputChannelsOf({ input_channels: 4, layout: 'NCHW float32, hand-written' })).toBe(4);
  });

  it('gives the points a model was trained at: a count, or the geometric middle of a range', () => {
    expect(trainedPoints({ points: 100000, fraction: 0.1 })).toBe(100000);
    expect(trainedPoints({ range: [10000, 300000] })).toBe(54772);
    expect(trainedPoints({ fraction: 0.1 })).toBeNaN();
    expect(trainedPoints(undefined)).toBeNaN();
  });

  it('reads the reconstruction filter (JSON), none when absent, and refuses one it cannot apply', () => {
    const spec = { sigma: 1, coverage: 'splat code' };
    const meta = readMetadata(withMetadata({ 'pointlift.filter': JSON.stringify(spec) }));
    expect(outputFilterOf(meta)).toEqual(spec);
    expect(dataChannelsOf(meta)).toBe(4); // the graph's RGB and the splat code the filter reads
    const plain = readMetadata(withMetadata({}));
    expect(outputFilterOf(plain)).toBeNull();
    expect(dataChannelsOf(plain)).toBe(3);
    for (const bad of [
      { sigma: 0, coverage: 'splat code' },
      { sigma: 1 },
      { sigma: '1', coverage: 'splat code' },
      { sigma: 1, coverage: 'colour' },
      7,
    ]) {
      expect(() => outputFilterOf({ filter: bad }), JSON.stringify(bad)).toThrow(/pointlift\.filter .*positive sigma/);
    }
  });

  it('reads a filter whose sigma follows the distance, refuses bad knots, and reads sigma as Python does', () => {
    const knots: [number, number][] = [
      [1, 0.75],
      [2, 0.5],
    ];
    expect(outputFilterOf({ filter: { sigma: knots, coverage: 'splat code' } })).toEqual({
      sigma: knots,
      coverage: 'splat code',
    });
    for (const bad of [
      [],
      [
        [2, 0.5],
        [1, 0.75],
      ],
      [
        [1, 0.75],
        [1, 0.5],
      ],
      [[1, 0]],
      [[1]],
      [[1, '0.5']],
      [1, 0.5],
    ]) {
      expect(() => outputFilterOf({ filter: { sigma: bad, coverage: 'splat code' } }), JSON.stringify(bad)).toThrow(
        /pointlift\.filter .*knots/,
      );
    }
    const cases: { sigma: OutputFilter['sigma']; dist: number; px: number }[] = V.filter_sigma;
    const seen = new Set<number>();
    for (const c of cases) {
      expect(filterSigma(c.sigma, c.dist), JSON.stringify(c)).toBeCloseTo(c.px, 12);
      seen.add(c.px);
    }
    expect(seen.size).toBeGreaterThan(4); // held, on a knot, between knots: the cases reach several sigmas
    expect(filterSigma(knots, Number.NaN)).toBe(0.75); // no person: the nearest knot's
  });

  it('reads the hole fill (JSON), none when absent, and refuses one it cannot apply', () => {
    const meta = readMetadata(withMetadata({ 'pointlift.fill': JSON.stringify({ close: 0.15 }) }));
    expect(meta.fill).toEqual({ close: 0.15 });
    expect(holeFillOf(meta)).toEqual({ close: 0.15 });
    expect(dataChannelsOf(meta)).toBe(4); // an RGB graph, but the fill reads the splat code (model_meta.data_channels)
    expect(dataChannelsOf({ ...meta, input_channels: 4 })).toBe(4);
    expect(holeFillOf(readMetadata(withMetadata({})))).toBeNull();
    expect(holeFillOf({ fill: null })).toBeNull();
    for (const bad of [
      { close: 0 },
      { close: -0.1 },
      { close: '0.15' },
      { close: 1e3 }, // model_meta._good_fill's bound
      { close: 0.15, radius: 3 },
      {},
      [0.15],
      0.15,
      true,
    ]) {
      expect(() => holeFillOf({ fill: bad }), JSON.stringify(bad)).toThrow(OnnxError);
      expect(() => holeFillOf({ fill: bad }), JSON.stringify(bad)).toThrow(
        /^model metadata pointlift\.fill is .*positive close/,
      );
    }
    // NaN and Infinity are not JSON: readMetadata refuses them before holeFillOf sees them
    expect(() => readMetadata(withMetadata({ 'pointlift.fill': '{"close": NaN}' }))).toThrow(/not valid JSON/);
    expect(() => holeFillOf({ fill: { close: Number.POSITIVE_INFINITY } })).toThrow(/positive close/);
  });
});
