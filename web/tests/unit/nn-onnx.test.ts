/**
 * The ONNX protobuf decoder and the graph planner: against models written by
 * Python onnx (tests/fixtures/web_nn.py) and against hand-encoded protobuf
 * bytes for the wire-format corners (negative and huge int64, packed and
 * unpacked repeats, raw_data vs float_data, truncation).
 */
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { beforeAll, describe, expect, it } from 'vitest';
import { UnsupportedOpError, planGraph } from '../../src/nn/graph';
import { OnnxError, decodeModel, readMetadataProps } from '../../src/nn/onnx';
import { LAYOUTS, inputChannelsOf, readMetadata } from '../../src/model/metadata';
import { FIXTURES, type Index, fixtures } from '../e2e/nn-helpers';

let index: Index;
const file = (name: string) => new Uint8Array(readFileSync(resolve(FIXTURES, name)));

beforeAll(() => {
  index = fixtures();
}, 120_000);

// --- a tiny protobuf writer for hand-made messages --------------------------
function varint(v: bigint): number[] {
  let u = BigInt.asUintN(64, v);
  const out: number[] = [];
  do {
    let b = Number(u & 0x7fn);
    u >>= 7n;
    if (u) b |= 0x80;
    out.push(b);
  } while (u);
  return out;
}
const tag = (field: number, wire: number) => varint(BigInt(field * 8 + wire));
const vField = (field: number, v: number | bigint) => [...tag(field, 0), ...varint(BigInt(v))];
const lenField = (field: number, bytes: number[]) => [...tag(field, 2), ...varint(BigInt(bytes.length)), ...bytes];
const strField = (field: number, s: string) => lenField(field, [...new TextEncoder().encode(s)]);
const f32Bytes = (xs: number[]) => [...new Uint8Array(Float32Array.from(xs).buffer)];
const packed = (xs: (number | bigint)[]) => xs.flatMap((x) => varint(BigInt(x)));

function model(graph: number[], extra: number[] = []): Uint8Array {
  return Uint8Array.from([
    ...vField(1, 8),
    ...lenField(7, graph),
    ...lenField(8, [...strField(1, ''), ...vField(2, 17)]),
    ...extra,
  ]);
}

describe('decodeModel on Python-written models', () => {
  it('reads nodes, initializers, opset and shapes like onnx does', () => {
    for (const c of index.cases) {
      const m = decodeModel(file(c.onnx));
      expect(m.graph.nodes.length, c.name).toBe(c.nodes);
      expect(m.graph.initializers.size, c.name).toBe(c.initializers);
      expect(new Set(m.graph.nodes.map((n) => n.opType)), c.name).toEqual(new Set(c.ops));
      expect(m.opsets.get(''), c.name).toBe(c.opset);
      let params = 0;
      for (const t of m.graph.initializers.values()) {
        expect(t.data.length).toBe(t.dims.reduce((a, b) => a * b, 1));
        params += t.data.length;
      }
      expect(params, c.name).toBe(c.params);
      const input = m.graph.inputs.find((i) => !m.graph.initializers.has(i.name))!;
      expect(input.shape?.length).toBe(4);
      // the graph's channels: the metadata's input_channels (a filter model is fed its splat code beside them)
      const channels = c.metadata['pointlift.input_channels'];
      expect(input.shape?.[1], c.name).toBe(channels ? Number(channels) : c.inputShape[1]);
    }
  });

  it('readMetadata decodes pointlift.* keys like model_meta.read_metadata', () => {
    const fast = index.cases.find((c) => c.name === 'fast')!;
    const meta = readMetadata(file(fast.onnx));
    expect(meta.arch).toBe('fast');
    expect(meta.tile).toBe(index.size);
    expect(meta.stride).toBe(Number(fast.metadata['pointlift.stride']));
    expect(meta.splat).toEqual(JSON.parse(fast.metadata['pointlift.splat']));
    expect(meta.layout).toBe('NCHW float32 RGB [0,1]');
    expect(meta.input_channels).toBe(3);
    expect(Object.fromEntries(readMetadataProps(file(fast.onnx)))).toEqual(fast.metadata);
  });

  it('reads a 4-channel model’s input_channels and layout (RGB + splat code)', () => {
    const code = index.cases.find((c) => c.name === 'fast_code')!;
    const meta = readMetadata(file(code.onnx));
    expect(meta.input_channels).toBe(4);
    expect(meta.layout).toBe(LAYOUTS[4]);
    expect(inputChannelsOf(meta)).toBe(4);
    expect(code.inputShape[1]).toBe(4);
  });
});

describe('decodeModel on hand-encoded bytes', () => {
  const tensor = (name: string, dims: number[], body: number[]) => [...packedDims(dims), ...strField(8, name), ...body];
  const packedDims = (dims: number[]) => lenField(1, packed(dims));

  it('decodes int64 edge values, packed and unpacked repeats, raw and typed data', () => {
    const INT64_MAX = 9223372036854775807n;
    const attrInts = [
      ...strField(1, 'ends'),
      ...vField(20, 7),
      ...vField(8, -1),
      ...vField(8, INT64_MAX),
      ...lenField(8, packed([-3, 5])),
    ];
    const attrF = [...strField(1, 'alpha'), ...vField(20, 1), ...tag(2, 5), ...f32Bytes([0.25])];
    const attrS = [...strField(1, 'mode'), ...vField(20, 3), ...strField(4, 'reflect')];
    const node = [
      ...strField(1, 'x'),
      ...strField(1, ''),
      ...strField(2, 'y'),
      ...strField(3, 'n0'),
      ...strField(4, 'Foo'),
      ...lenField(5, attrInts),
      ...lenField(5, attrF),
      ...lenField(5, attrS),
    ];
    const wRaw = tensor('w', [2, 2], [...vField(2, 1), ...lenField(9, f32Bytes([1, -2, 3.5, 4]))]);
    const wFloat = tensor('v', [3], [...vField(2, 1), ...lenField(4, f32Bytes([0.5, 1.5, -7]))]);
    const i64 = tensor('s', [2], [...vField(2, 7), ...vField(7, -5), ...vField(7, 1n << 40n)]);
    const dim = (v: number[]) => lenField(1, v);
    const shape = lenField(2, [...dim(vField(1, 1)), ...dim(strField(2, 'N')), ...dim(vField(1, 64))]);
    const input = [...strField(1, 'x'), ...lenField(2, lenField(1, [...vField(1, 1), ...shape]))];
    const graph = [
      ...lenField(1, node),
      ...lenField(5, wRaw),
      ...lenField(5, wFloat),
      ...lenField(5, i64),
      ...lenField(11, input),
    ];
    const meta = lenField(14, [...strField(1, 'pointlift.tile'), ...strField(2, '720')]);
    const m = decodeModel(model(graph, meta));
    const n = m.graph.nodes[0];
    expect(n.opType).toBe('Foo');
    expect(n.inputs).toEqual(['x', '']);
    expect(n.attrs.get('ends')).toEqual([-1, 2 ** 63, -3, 5]); // INT64_MAX, as the nearest double
    expect(n.attrs.get('alpha')).toBeCloseTo(0.25);
    expect(n.attrs.get('mode')).toBe('reflect');
    expect(Array.from(m.graph.initializers.get('w')!.data)).toEqual([1, -2, 3.5, 4]);
    expect(Array.from(m.graph.initializers.get('v')!.data)).toEqual([0.5, 1.5, -7]);
    expect(Array.from(m.graph.initializers.get('s')!.data)).toEqual([-5, 2 ** 40]);
    expect(m.graph.inputs[0].shape).toEqual([1, 'N', 64]);
    expect(m.opsets.get('')).toBe(17);
    expect(readMetadata(model(graph, meta)).tile).toBe(720);
  });

  it('rejects empty, truncated, garbage and inconsistent bytes with OnnxError', () => {
    const fast = file('fast.onnx');
    const bad = [
      new Uint8Array(0),
      fast.subarray(0, fast.length >> 1),
      file(index.bad.corrupt),
      Uint8Array.from({ length: 4096 }, (_, i) => (i * 2654435761) >>> 24),
      new TextEncoder().encode('<!doctype html><html>not a model</html>'),
      model(lenField(5, tensor('w', [3], [...vField(2, 1), ...lenField(9, f32Bytes([1, 2]))]))),
    ];
    for (const b of bad) expect(() => decodeModel(b)).toThrow(OnnxError);
    expect(() => decodeModel(new Uint8Array(0))).toThrow(/empty/);
  });
});

describe('planGraph', () => {
  const count = (steps: { op: string }[], op: string) => steps.filter((s) => s.op === op).length;

  it('folds the exporter’s shape arithmetic and fuses pads and activations (paper)', () => {
    for (const name of ['paper', 'paper_opset9']) {
      const plan = planGraph(decodeModel(file(`${name}.onnx`)), 64, 96);
      expect(count(plan.steps, 'conv'), name).toBe(16);
      expect(count(plan.steps, 'instanceNorm'), name).toBe(15);
      expect(count(plan.steps, 'resize'), name).toBe(2);
      expect(count(plan.steps, 'pad'), name).toBe(0); // every reflect pad fused into its conv
      expect(count(plan.steps, 'unary'), name).toBe(0); // relus fused, final clip fused
      expect([plan.output.c, plan.output.h, plan.output.w]).toEqual([3, 64, 96]);
    }
  });

  it('recognises space/depth ops, including torch’s Reshape/Transpose pixel unshuffle', () => {
    const fast = planGraph(decodeModel(file('fast.onnx')), 64, 64);
    // the fast net reads its input with an 8x8 and a 4x4 conv of stride 8 and 4 (no space-to-depth)
    const strided = fast.steps.flatMap((s) => (s.op === 'conv' && s.stride[0] > 1 ? [`${s.kh}/${s.stride[0]}`] : []));
    expect(strided.sort()).toEqual(['4/4', '8/8']);
    expect(count(fast.steps, 'spaceToDepth')).toBe(0);
    expect(count(fast.steps, 'depthToSpace')).toBe(2);
    const shuffle = planGraph(decodeModel(file('ops_shuffle.onnx')), 64, 64);
    const modes = shuffle.steps
      .filter((s) => s.op === 'spaceToDepth' || s.op === 'depthToSpace')
      .map((s) => `${s.op}:${(s as { mode: string }).mode}`)
      .sort();
    expect(modes).toEqual(['depthToSpace:CRD', 'depthToSpace:DCR', 'spaceToDepth:CRD', 'spaceToDepth:DCR']);
  });

  it('plans a 4-channel model (RGB + splat code) for 4 input channels, refuses it for 3', () => {
    const m = decodeModel(file('fast_code.onnx'));
    const plan = planGraph(m, 64, 64, 4);
    expect([plan.input.c, plan.output.c]).toEqual([4, 4]); // `fast` keeps its input's layout
    expect(() => planGraph(m, 64, 64)).toThrow(/has 4 channels, not the 3/);
    expect(() => planGraph(decodeModel(file('fast.onnx')), 64, 64, 4)).toThrow(/has 3 channels, not the 4/);
  });

  it('names the unsupported op and its node', () => {
    const m = decodeModel(file(index.bad.unsupported));
    expect(() => planGraph(m, 64, 64)).toThrow(UnsupportedOpError);
    expect(() => planGraph(m, 64, 64)).toThrow(/Softmax \(node .*Softmax/);
  });

  it('refuses a size the model is fixed against', () => {
    const m = decodeModel(file(index.bad.unsupported)); // exported with a static 64×64 input
    expect(() => planGraph(m, 32, 32)).toThrow(/fixed/);
  });
});
