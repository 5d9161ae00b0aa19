/**
 * From a decoded ONNX graph to a flat list of image ops with static shapes.
 *
 * Given the input size, every value is either a small CPU constant (weights,
 * shape arithmetic: Shape/Gather/Concat/… are folded here, as exporters with
 * dynamic H×W emit them for Pad and Resize) or an activation of shape
 * [1, C, H, W] that an engine keeps on the GPU. The result is engine-neutral:
 * the gl engine turns each Step into shader passes. Anything the GPU path
 * cannot run raises UnsupportedOpError naming the op and node.
 */
import { type Graph, type Model, type Node, type Tensor, DataType } from './onnx';

export class UnsupportedOpError extends Error {
  constructor(
    readonly op: string,
    readonly node: string,
    detail = '',
  ) {
    super(`unsupported ONNX op ${op}${node ? ` (node ${node})` : ''}${detail ? `: ${detail}` : ''}`);
    this.name = 'UnsupportedOpError';
  }
}

/** A CPU constant (any rank). */
export interface Const {
  dims: number[];
  data: Float32Array | Float64Array | Int32Array;
}

/** An activation held by the engine: batch 1, NCHW. */
export interface Act {
  id: number;
  c: number;
  h: number;
  w: number;
}

export type Activation =
  | { fn: 'relu' }
  | { fn: 'sigmoid' }
  | { fn: 'tanh' }
  | { fn: 'identity' }
  | { fn: 'clip'; min: number; max: number }
  | { fn: 'leakyrelu'; alpha: number };

export type PadMode = 'constant' | 'reflect' | 'edge';

export type Step =
  | {
      op: 'conv';
      x: Act;
      y: Act;
      weight: Float32Array;
      bias: Float32Array | null;
      kh: number;
      kw: number;
      stride: [number, number];
      dilation: [number, number];
      group: number;
      /** [top, left, bottom, right] of the input, in `padMode` (conv's own zero padding or a fused Pad) */
      pads: [number, number, number, number];
      padMode: PadMode;
      padValue: number;
      act: Activation;
    }
  | { op: 'unary'; x: Act; y: Act; act: Activation }
  | {
      op: 'binary';
      fn: 'add' | 'sub' | 'mul' | 'div';
      a: Act;
      b: Act | null;
      /** per-channel constant operand (length C, broadcast over H×W) when b is null */
      bConst: Float32Array | null;
      constFirst: boolean;
      y: Act;
      act: Activation;
    }
  | { op: 'concat'; xs: Act[]; y: Act }
  | { op: 'pad'; x: Act; y: Act; pads: [number, number, number, number]; mode: PadMode; value: number }
  | {
      op: 'resize';
      x: Act;
      y: Act;
      mode: 'nearest' | 'linear';
      coord: string;
      nearest: string;
      scaleH: number;
      scaleW: number;
    }
  | { op: 'depthToSpace'; x: Act; y: Act; block: number; mode: 'DCR' | 'CRD' }
  | { op: 'spaceToDepth'; x: Act; y: Act; block: number; mode: 'DCR' | 'CRD' }
  | { op: 'instanceNorm'; x: Act; y: Act; scale: Float32Array; bias: Float32Array; eps: number; act: Activation }
  | { op: 'affine'; x: Act; y: Act; scale: Float32Array; bias: Float32Array; act: Activation };

export interface Plan {
  input: Act;
  output: Act;
  inputName: string;
  outputName: string;
  steps: Step[];
  /** activation id -> index of the last step reading it (for freeing textures early) */
  lastUse: Map<number, number>;
}

type Value =
  | { kind: 'const'; t: Const }
  | { kind: 'act'; a: Act }
  // a rank-6 view of an activation (pixel (un)shuffle written as Reshape/Transpose/Reshape)
  | { kind: 'view'; src: Act; pre: number[]; perm: number[] | null; post: number[] };

const numel = (dims: number[]) => dims.reduce((a, b) => a * b, 1);

function attrInt(node: Node, name: string, dflt: number): number {
  const v = node.attrs.get(name);
  return typeof v === 'number' ? v : dflt;
}
function attrFloat(node: Node, name: string, dflt: number): number {
  const v = node.attrs.get(name);
  return typeof v === 'number' ? v : dflt;
}
function attrInts(node: Node, name: string): number[] | null {
  const v = node.attrs.get(name);
  return Array.isArray(v) ? (v as number[]) : null;
}
function attrStr(node: Node, name: string, dflt: string): string {
  const v = node.attrs.get(name);
  return typeof v === 'string' ? v : dflt;
}

function nodeLabel(node: Node): string {
  return node.name || node.outputs[0] || '';
}

/**
 * Build the plan for an input of `channels` × H×W (3: RGB; 4: RGB + splat code, the model
 * metadata's `input_channels`); the graph's fixed dimensions must match where it has them.
 */
export function planGraph(model: Model, height: number, width: number, channels = 3): Plan {
  const g: Graph = model.graph;
  const opset = model.opsets.get('') ?? 9;
  const values = new Map<string, Value>();
  for (const [name, t] of g.initializers) values.set(name, { kind: 'const', t });
  const realInputs = g.inputs.filter((i) => !g.initializers.has(i.name));
  if (realInputs.length !== 1) {
    throw new UnsupportedOpError(
      'graph',
      '',
      `the model has ${realInputs.length} inputs; the viewer needs one image input`,
    );
  }
  if (g.outputs.length < 1) throw new UnsupportedOpError('graph', '', 'the model has no output');
  const inp = realInputs[0];
  if (inp.elemType && inp.elemType !== DataType.FLOAT) {
    throw new UnsupportedOpError('graph', '', `input ${inp.name} is not float32`);
  }
  const shape = inp.shape;
  if (shape) {
    const want = [1, channels, height, width];
    if (shape.length !== 4)
      throw new UnsupportedOpError('graph', '', `input ${inp.name} has rank ${shape.length}, expected NCHW`);
    if (typeof shape[1] === 'number' && shape[1] > 0 && shape[1] !== channels)
      throw new UnsupportedOpError(
        'graph',
        '',
        `input ${inp.name} has ${shape[1]} channels, not the ${channels} of the model's metadata (input_channels)`,
      );
    shape.forEach((d, i) => {
      if (typeof d === 'number' && d > 0 && d !== want[i]) {
        throw new UnsupportedOpError('graph', '', `input ${inp.name} is fixed to [${shape}], not [${want}]`);
      }
    });
  }
  let nextId = 0;
  const newAct = (c: number, h: number, w: number): Act => ({ id: nextId++, c, h, w });
  const input = newAct(channels, height, width);
  values.set(inp.name, { kind: 'act', a: input });
  const steps: Step[] = [];

  for (const node of g.nodes) {
    if (node.domain && node.domain !== 'ai.onnx') {
      throw new UnsupportedOpError(`${node.domain}.${node.opType}`, nodeLabel(node));
    }
    const ins = node.inputs.map((n) => (n === '' ? null : (values.get(n) ?? null)));
    node.inputs.forEach((n, i) => {
      if (n !== '' && !ins[i])
        throw new UnsupportedOpError(node.opType, nodeLabel(node), `input ${n} is not defined before use`);
    });
    const outs = evalNode(node, ins, opset, newAct, steps);
    outs.forEach((v, i) => {
      if (node.outputs[i]) values.set(node.outputs[i], v);
    });
  }

  const outName = g.outputs[0].name;
  const out = values.get(outName);
  if (out?.kind !== 'act')
    throw new UnsupportedOpError('graph', '', `output ${outName} is not an image computed from the input`);
  const plan: Plan = { input, output: out.a, inputName: inp.name, outputName: outName, steps, lastUse: new Map() };
  fuse(plan);
  computeLastUse(plan);
  return plan;
}

// ---------------------------------------------------------------------------
// per-node evaluation
// ---------------------------------------------------------------------------

type NewAct = (c: number, h: number, w: number) => Act;

function evalNode(node: Node, ins: (Value | null)[], opset: number, newAct: NewAct, steps: Step[]): Value[] {
  const op = node.opType;
  const label = nodeLabel(node);
  const unsupported = (detail = ''): never => {
    throw new UnsupportedOpError(op, label, detail);
  };
  const allConst = ins.every((v) => v === null || v.kind === 'const');

  if (op === 'Constant') return [{ kind: 'const', t: constantValue(node) ?? unsupported('no value attribute') }];
  if (op === 'Identity' || op === 'Dropout') return [ins[0]!];
  if (op === 'Shape') {
    const v = ins[0]!;
    const dims = v.kind === 'const' ? v.t.dims : v.kind === 'act' ? [1, v.a.c, v.a.h, v.a.w] : v.post;
    let start = attrInt(node, 'start', 0),
      end = attrInt(node, 'end', dims.length);
    if (start < 0) start += dims.length;
    if (end < 0) end += dims.length;
    const sel = dims.slice(Math.max(0, start), Math.min(dims.length, end));
    return [{ kind: 'const', t: { dims: [sel.length], data: Float64Array.from(sel) } }];
  }
  if (allConst && CPU_OPS[op]) {
    return [
      {
        kind: 'const',
        t: CPU_OPS[op](
          node,
          ins.map((v) => (v ? (v as { t: Const }).t : null)),
          opset,
        ),
      },
    ];
  }

  const act = (i: number): Act => {
    const v = ins[i];
    if (v?.kind !== 'act') unsupported(`input ${i} must be an image tensor`);
    return (v as { a: Act }).a;
  };
  const cst = (i: number): Const | null => {
    const v = ins[i];
    if (!v) return null;
    if (v.kind !== 'const') unsupported(`input ${i} must be a constant`);
    return (v as { t: Const }).t;
  };
  const push = (s: Step): Value[] => {
    steps.push(s);
    return [{ kind: 'act', a: s.y }];
  };

  switch (op) {
    case 'Conv': {
      const x = act(0),
        w = cst(1)!,
        b = cst(2);
      if (w.dims.length !== 4) unsupported('only 2-D convolution');
      const [oc, icg, kh, kw] = w.dims;
      const group = attrInt(node, 'group', 1);
      if (icg * group !== x.c) unsupported(`weight expects ${icg * group} input channels, got ${x.c}`);
      if (oc % group) unsupported('output channels not divisible by group');
      const strides = attrInts(node, 'strides') ?? [1, 1];
      const dil = attrInts(node, 'dilations') ?? [1, 1];
      let pads = attrInts(node, 'pads') ?? [0, 0, 0, 0];
      const autoPad = attrStr(node, 'auto_pad', 'NOTSET');
      if (autoPad === 'SAME_UPPER' || autoPad === 'SAME_LOWER') {
        pads = samePads(x.h, x.w, kh, kw, strides, dil, autoPad === 'SAME_LOWER');
      } else if (autoPad === 'VALID') pads = [0, 0, 0, 0];
      const ekh = (kh - 1) * dil[0] + 1,
        ekw = (kw - 1) * dil[1] + 1;
      const oh = Math.floor((x.h + pads[0] + pads[2] - ekh) / strides[0]) + 1;
      const ow = Math.floor((x.w + pads[1] + pads[3] - ekw) / strides[1]) + 1;
      if (oh < 1 || ow < 1) unsupported(`output would be empty for a ${x.h}×${x.w} input`);
      return push({
        op: 'conv',
        x,
        y: newAct(oc, oh, ow),
        weight: toF32(w.data),
        bias: b ? toF32(b.data) : null,
        kh,
        kw,
        stride: [strides[0], strides[1]],
        dilation: [dil[0], dil[1]],
        group,
        pads: [pads[0], pads[1], pads[2], pads[3]],
        padMode: 'constant',
        padValue: 0,
        act: { fn: 'identity' },
      });
    }
    case 'Relu':
    case 'Sigmoid':
    case 'Tanh':
    case 'LeakyRelu':
    case 'Clip': {
      const x = act(0);
      let a: Activation;
      if (op === 'Clip') {
        let min = -Infinity,
          max = Infinity;
        if (opset < 11) {
          min = attrFloat(node, 'min', -3.4028234663852886e38);
          max = attrFloat(node, 'max', 3.4028234663852886e38);
        } else {
          const lo = cst(1),
            hi = cst(2);
          if (lo) min = lo.data[0];
          if (hi) max = hi.data[0];
        }
        a = { fn: 'clip', min, max };
      } else if (op === 'LeakyRelu') a = { fn: 'leakyrelu', alpha: attrFloat(node, 'alpha', 0.01) };
      else a = { fn: op.toLowerCase() as 'relu' | 'sigmoid' | 'tanh' };
      return push({ op: 'unary', x, y: newAct(x.c, x.h, x.w), act: a });
    }
    case 'Add':
    case 'Sub':
    case 'Mul':
    case 'Div': {
      const fn = op.toLowerCase() as 'add' | 'sub' | 'mul' | 'div';
      const [va, vb] = ins;
      if (va?.kind === 'act' && vb?.kind === 'act') {
        const a = va.a,
          b = vb.a;
        if (a.c !== b.c || a.h !== b.h || a.w !== b.w)
          unsupported(`shapes [${a.c},${a.h},${a.w}] and [${b.c},${b.h},${b.w}] differ`);
        return push({
          op: 'binary',
          fn,
          a,
          b,
          bConst: null,
          constFirst: false,
          y: newAct(a.c, a.h, a.w),
          act: { fn: 'identity' },
        });
      }
      const constFirst = va?.kind === 'const';
      const a = constFirst ? act(1) : act(0);
      const k = constFirst ? cst(0)! : cst(1)!;
      return push({
        op: 'binary',
        fn,
        a,
        b: null,
        bConst: perChannel(k, a.c) ?? unsupported(`constant of shape [${k.dims}] does not broadcast per channel`),
        constFirst,
        y: newAct(a.c, a.h, a.w),
        act: { fn: 'identity' },
      });
    }
    case 'Concat': {
      let axis = attrInt(node, 'axis', 1);
      if (axis < 0) axis += 4;
      if (axis !== 1) unsupported('only channel concatenation (axis 1)');
      const xs = ins.map((_, i) => act(i));
      const h = xs[0].h,
        w = xs[0].w;
      if (xs.some((x) => x.h !== h || x.w !== w)) unsupported('inputs differ in size');
      return push({
        op: 'concat',
        xs,
        y: newAct(
          xs.reduce((s, x) => s + x.c, 0),
          h,
          w,
        ),
      });
    }
    case 'Pad': {
      const x = act(0);
      const mode = attrStr(node, 'mode', 'constant');
      if (mode !== 'constant' && mode !== 'reflect' && mode !== 'edge') unsupported(`mode ${mode}`);
      let pads: number[];
      let value = 0;
      if (opset < 11) {
        pads = attrInts(node, 'pads') ?? [];
        value = attrFloat(node, 'value', 0);
      } else {
        pads = Array.from(cst(1)?.data ?? []);
        const cv = cst(2);
        if (cv?.data.length) value = cv.data[0];
        if (ins[3]) unsupported('the axes input');
      }
      if (pads.length !== 8) unsupported(`pads of length ${pads.length}`);
      if (pads[0] || pads[1] || pads[4] || pads[5]) unsupported('padding of batch or channels');
      const [t, l, b, r] = [pads[2], pads[3], pads[6], pads[7]];
      if (t < 0 || l < 0 || b < 0 || r < 0) unsupported('negative pads (cropping)');
      if (mode === 'reflect' && (Math.max(t, b) >= x.h || Math.max(l, r) >= x.w))
        unsupported('reflect pad larger than the image');
      return push({
        op: 'pad',
        x,
        y: newAct(x.c, x.h + t + b, x.w + l + r),
        pads: [t, l, b, r],
        mode: mode as PadMode,
        value,
      });
    }
    case 'Resize':
    case 'Upsample': {
      const x = act(0);
      let mode = attrStr(node, 'mode', 'nearest');
      if (mode === 'bilinear') mode = 'linear';
      if (mode !== 'nearest' && mode !== 'linear') unsupported(`mode ${mode}`);
      let coord = 'asymmetric',
        nearest = 'floor';
      let scales: Const | null = null,
        sizes: Const | null = null;
      if (op === 'Upsample' || opset < 11) {
        // Upsample-7 carries scales as an attribute; Upsample-9 and Resize-10 as input 1
        const sa = node.attrs.get('scales');
        scales = Array.isArray(sa) ? { dims: [4], data: Float32Array.from(sa as number[]) } : cst(1);
        nearest = 'floor';
      } else {
        coord = attrStr(node, 'coordinate_transformation_mode', 'half_pixel');
        nearest = attrStr(node, 'nearest_mode', 'round_prefer_floor');
        scales = cst(2);
        sizes = cst(3);
        if (node.attrs.has('axes')) unsupported('the axes attribute');
        if (attrInt(node, 'antialias', 0)) unsupported('antialias');
        const keep = attrStr(node, 'keep_aspect_ratio_policy', 'stretch');
        if (keep !== 'stretch') unsupported(`keep_aspect_ratio_policy ${keep}`);
        if (coord === 'tf_crop_and_resize') unsupported('coordinate mode tf_crop_and_resize');
      }
      let oh: number, ow: number, sh: number, sw: number;
      if (scales && scales.data.length === 4) {
        if (scales.data[0] !== 1 || scales.data[1] !== 1) unsupported('resizing batch or channels');
        sh = scales.data[2];
        sw = scales.data[3];
        oh = Math.floor(x.h * sh);
        ow = Math.floor(x.w * sw);
      } else if (sizes && sizes.data.length === 4) {
        if (sizes.data[0] !== 1 || sizes.data[1] !== x.c) unsupported('resizing batch or channels');
        oh = sizes.data[2];
        ow = sizes.data[3];
        sh = oh / x.h;
        sw = ow / x.w;
      } else return unsupported('needs constant 4-D scales or sizes');
      if (oh < 1 || ow < 1) unsupported('empty output');
      return push({
        op: 'resize',
        x,
        y: newAct(x.c, oh, ow),
        mode: mode as 'nearest' | 'linear',
        coord,
        nearest,
        scaleH: sh,
        scaleW: sw,
      });
    }
    case 'DepthToSpace': {
      const x = act(0),
        b = attrInt(node, 'blocksize', 0);
      const mode = attrStr(node, 'mode', 'DCR');
      if (b < 1 || x.c % (b * b)) unsupported(`blocksize ${b} for ${x.c} channels`);
      if (mode !== 'DCR' && mode !== 'CRD') unsupported(`mode ${mode}`);
      return push({
        op: 'depthToSpace',
        x,
        y: newAct(x.c / (b * b), x.h * b, x.w * b),
        block: b,
        mode: mode as 'DCR' | 'CRD',
      });
    }
    case 'SpaceToDepth': {
      const x = act(0),
        b = attrInt(node, 'blocksize', 0);
      if (b < 1 || x.h % b || x.w % b) unsupported(`blocksize ${b} does not divide ${x.h}×${x.w}`);
      return push({ op: 'spaceToDepth', x, y: newAct(x.c * b * b, x.h / b, x.w / b), block: b, mode: 'DCR' });
    }
    case 'InstanceNormalization': {
      const x = act(0),
        s = cst(1)!,
        b = cst(2)!;
      if (s.data.length !== x.c || b.data.length !== x.c) unsupported('scale/bias length differs from channels');
      return push({
        op: 'instanceNorm',
        x,
        y: newAct(x.c, x.h, x.w),
        scale: toF32(s.data),
        bias: toF32(b.data),
        eps: attrFloat(node, 'epsilon', 1e-5),
        act: { fn: 'identity' },
      });
    }
    case 'BatchNormalization': {
      const x = act(0),
        [s, b, m, v] = [cst(1)!, cst(2)!, cst(3)!, cst(4)!];
      const eps = attrFloat(node, 'epsilon', 1e-5);
      const scale = new Float32Array(x.c),
        bias = new Float32Array(x.c);
      for (let c = 0; c < x.c; c++) {
        scale[c] = s.data[c] / Math.sqrt(v.data[c] + eps);
        bias[c] = b.data[c] - m.data[c] * scale[c];
      }
      return push({ op: 'affine', x, y: newAct(x.c, x.h, x.w), scale, bias, act: { fn: 'identity' } });
    }
    case 'Reshape':
    case 'Transpose':
    case 'Flatten':
    case 'Squeeze':
    case 'Unsqueeze':
      return [viewOp(node, ins, opset, newAct, steps, unsupported)];
    default:
      return unsupported();
  }
}

/**
 * Pixel (un)shuffle as exporters write it: reshapes (Reshape/Unsqueeze/Squeeze/Flatten)
 * that split H and W, one Transpose, reshapes back to [1, C', H', W']. Reshapes only
 * reinterpret a row-major tensor, so a view keeps the dims before the transpose (`pre`),
 * the perm and the current dims (`post`); the final 4-D reshape becomes a space/depth step.
 */
function viewOp(
  node: Node,
  ins: (Value | null)[],
  opset: number,
  newAct: NewAct,
  steps: Step[],
  unsupported: (d?: string) => never,
): Value {
  const v = ins[0]!;
  if (v.kind === 'const') return unsupported('bad graph');
  const srcAct = v.kind === 'act' ? v.a : v.src;
  const cur = v.kind === 'act' ? [1, v.a.c, v.a.h, v.a.w] : v.post;
  const same = (d: number[]) => d.length === 4 && d.join(',') === [1, srcAct.c, srcAct.h, srcAct.w].join(',');
  if (node.opType === 'Transpose') {
    const perm = attrInts(node, 'perm') ?? cur.map((_, i) => cur.length - 1 - i);
    if (perm.every((p, i) => p === i)) return v;
    if (v.kind === 'act' || v.perm) return unsupported('transposes of images other than pixel (un)shuffle');
    return { kind: 'view', src: srcAct, pre: cur, perm, post: perm.map((p) => cur[p]) };
  }
  const rest = ins.slice(1).map((x) => {
    if (x && x.kind !== 'const') unsupported('needs constant shape/axes');
    return x ? (x as { t: Const }).t : null;
  });
  const dims = CPU_OPS[node.opType](node, [{ dims: cur, data: new Float32Array(0) }, ...rest], opset).dims;
  if (numel(dims) !== numel(cur)) unsupported(`reshape of [${cur}] to [${dims}]`);
  if (v.kind === 'act' || !v.perm) {
    if (same(dims)) return { kind: 'act', a: srcAct };
    return { kind: 'view', src: srcAct, pre: dims, perm: null, post: dims };
  }
  if (dims.length === 4) {
    const s = matchShuffle(srcAct, v.pre, v.perm, dims);
    if (!s)
      return unsupported(
        `reshape/transpose pattern [${v.pre}] perm [${v.perm}] → [${dims}] is not a pixel (un)shuffle`,
      );
    const step = s(newAct);
    steps.push(step);
    return { kind: 'act', a: step.y };
  }
  return { kind: 'view', src: srcAct, pre: v.pre, perm: v.perm, post: dims };
}

/** The space/depth step equal to reshape(src→d6) · transpose(perm) · reshape(→out), or null. */
function matchShuffle(src: Act, d6: number[], perm: number[], out: number[]): ((n: NewAct) => Step) | null {
  if (d6.length !== 6 || d6[0] !== 1 || out[0] !== 1) return null;
  const [, a, b, c, d, e] = d6;
  const p = perm.join(',');
  // depth-to-space: [1, C, b, b, H, W] perm 0,1,4,2,5,3 (CRD) or [1, b, b, C, H, W] perm 0,3,4,1,5,2 (DCR)
  if (
    p === '0,1,4,2,5,3' &&
    b === c &&
    d === src.h &&
    e === src.w &&
    a * b * b === src.c &&
    out.join(',') === [1, a, src.h * b, src.w * b].join(',')
  ) {
    return (n) => ({ op: 'depthToSpace', x: src, y: n(a, src.h * b, src.w * b), block: b, mode: 'CRD' });
  }
  if (
    p === '0,3,4,1,5,2' &&
    a === b &&
    d === src.h &&
    e === src.w &&
    a * a * c === src.c &&
    out.join(',') === [1, c, src.h * a, src.w * a].join(',')
  ) {
    return (n) => ({ op: 'depthToSpace', x: src, y: n(c, src.h * a, src.w * a), block: a, mode: 'DCR' });
  }
  // space-to-depth: [1, C, H/b, b, W/b, b] perm 0,1,3,5,2,4 (CRD, torch pixel_unshuffle) or 0,3,5,1,2,4 (DCR)
  if (c === e && a === src.c && b * c === src.h && d * e === src.w) {
    const shape = [1, a * c * c, b, d].join(',');
    if (p === '0,1,3,5,2,4' && out.join(',') === shape) {
      return (n) => ({ op: 'spaceToDepth', x: src, y: n(a * c * c, b, d), block: c, mode: 'CRD' });
    }
    if (p === '0,3,5,1,2,4' && out.join(',') === shape) {
      return (n) => ({ op: 'spaceToDepth', x: src, y: n(a * c * c, b, d), block: c, mode: 'DCR' });
    }
  }
  return null;
}

function reshapeDims(src: number[], target: number[], allowZero: boolean): number[] {
  const out = target.map((d, i) => (d === 0 && !allowZero ? src[i] : d));
  const known = out.filter((d) => d !== -1).reduce((a, b) => a * b, 1);
  const total = numel(src);
  return out.map((d) => (d === -1 ? total / known : d));
}

function samePads(h: number, w: number, kh: number, kw: number, s: number[], d: number[], lower: boolean): number[] {
  const one = (n: number, k: number, st: number, dl: number) => {
    const out = Math.ceil(n / st);
    const total = Math.max(0, (out - 1) * st + (k - 1) * dl + 1 - n);
    const small = Math.floor(total / 2);
    return lower ? [total - small, small] : [small, total - small];
  };
  const [t, b] = one(h, kh, s[0], d[0]),
    [l, r] = one(w, kw, s[1], d[1]);
  return [t, l, b, r];
}

function toF32(a: Float32Array | Float64Array | Int32Array): Float32Array {
  return a instanceof Float32Array ? a : Float32Array.from(a);
}

/** A constant broadcastable to [1, C, H, W] that varies at most per channel → length-C vector. */
function perChannel(k: Const, c: number): Float32Array | null {
  const n = k.data.length;
  if (n === 1) return new Float32Array(c).fill(k.data[0]);
  const dims = k.dims.slice();
  while (dims.length < 4) dims.unshift(1);
  if (dims.length === 4 && dims[0] === 1 && dims[1] === c && dims[2] === 1 && dims[3] === 1) return toF32(k.data);
  return null;
}

function constantValue(node: Node): Const | null {
  const t = node.attrs.get('value') as Tensor | undefined;
  if (t && typeof t === 'object' && 'dims' in t) return { dims: t.dims, data: t.data };
  const f = node.attrs.get('value_float'),
    i = node.attrs.get('value_int');
  if (typeof f === 'number') return { dims: [], data: Float64Array.of(f) };
  if (typeof i === 'number') return { dims: [], data: Float64Array.of(i) };
  const fs = node.attrs.get('value_floats'),
    is = node.attrs.get('value_ints');
  if (Array.isArray(fs)) return { dims: [fs.length], data: Float64Array.from(fs as number[]) };
  if (Array.isArray(is)) return { dims: [is.length], data: Float64Array.from(is as number[]) };
  return null;
}

// ---------------------------------------------------------------------------
// CPU constant folding (small tensors: shapes, pads, scales)
// ---------------------------------------------------------------------------

type CpuOp = (node: Node, ins: (Const | null)[], opset: number) => Const;

const f64 = (a: ArrayLike<number>) => Float64Array.from(a);

function strides(dims: number[]): number[] {
  const s = new Array(dims.length).fill(1);
  for (let i = dims.length - 2; i >= 0; i--) s[i] = s[i + 1] * dims[i + 1];
  return s;
}

function broadcast(a: Const, b: Const, f: (x: number, y: number) => number): Const {
  const rank = Math.max(a.dims.length, b.dims.length);
  const pad = (d: number[]) => [...new Array(rank - d.length).fill(1), ...d];
  const da = pad(a.dims),
    db = pad(b.dims);
  const dims = da.map((x, i) => {
    if (x !== db[i] && x !== 1 && db[i] !== 1) throw new Error(`shapes [${a.dims}] and [${b.dims}] do not broadcast`);
    return Math.max(x, db[i]);
  });
  const sa = strides(da),
    sb = strides(db),
    so = strides(dims);
  const n = numel(dims),
    out = new Float64Array(n);
  for (let i = 0; i < n; i++) {
    let ia = 0,
      ib = 0,
      r = i;
    for (let k = 0; k < rank; k++) {
      const q = Math.floor(r / so[k]);
      r -= q * so[k];
      if (da[k] > 1) ia += q * sa[k];
      if (db[k] > 1) ib += q * sb[k];
    }
    out[i] = f(a.data[ia], b.data[ib]);
  }
  return { dims, data: out };
}

function axesOf(node: Node, ins: (Const | null)[], opset: number, from13: boolean): number[] {
  const a = from13 && opset >= 13 ? ins[1] : null;
  return a ? Array.from(a.data) : (attrInts(node, 'axes') ?? []);
}

export const CPU_OPS: Record<string, CpuOp> = {
  Add: (_n, [a, b]) => broadcast(a!, b!, (x, y) => x + y),
  Sub: (_n, [a, b]) => broadcast(a!, b!, (x, y) => x - y),
  Mul: (_n, [a, b]) => broadcast(a!, b!, (x, y) => x * y),
  // integer tensors divide with truncation (shape arithmetic); floats divide exactly
  Div: (_n, [a, b]) =>
    broadcast(a!, b!, a!.data instanceof Float32Array ? (x, y) => x / y : (x, y) => Math.trunc(x / y)),
  Floor: (_n, [a]) => ({ dims: a!.dims, data: f64(a!.data).map(Math.floor) }),
  Ceil: (_n, [a]) => ({ dims: a!.dims, data: f64(a!.data).map(Math.ceil) }),
  Neg: (_n, [a]) => ({ dims: a!.dims, data: f64(a!.data).map((x) => -x) }),
  Sqrt: (_n, [a]) => ({ dims: a!.dims, data: f64(a!.data).map(Math.sqrt) }),
  Cast: (node, [a]) => {
    const to = attrInt(node, 'to', DataType.FLOAT);
    if (to === DataType.FLOAT || to === DataType.DOUBLE || to === DataType.FLOAT16)
      return { dims: a!.dims, data: Float32Array.from(a!.data) };
    return { dims: a!.dims, data: f64(a!.data).map(Math.trunc) };
  },
  Identity: (_n, [a]) => a!,
  ConstantOfShape: (node, [shape]) => {
    const dims = Array.from(shape!.data);
    const t = node.attrs.get('value') as Tensor | undefined;
    const v = t && 'data' in t ? t.data[0] : 0;
    const data = t && t.dataType === DataType.FLOAT ? new Float32Array(numel(dims)) : new Float64Array(numel(dims));
    return { dims, data: data.fill(v) };
  },
  Range: (_n, [s, l, d]) => {
    const out: number[] = [];
    for (let v = s!.data[0]; d!.data[0] > 0 ? v < l!.data[0] : v > l!.data[0]; v += d!.data[0]) out.push(v);
    return { dims: [out.length], data: f64(out) };
  },
  Unsqueeze: (node, ins, opset) => {
    const a = ins[0]!;
    const axes = axesOf(node, ins, opset, true);
    const rank = a.dims.length + axes.length;
    const norm = axes.map((x) => (x < 0 ? x + rank : x));
    const dims: number[] = [];
    let k = 0;
    for (let i = 0; i < rank; i++) dims.push(norm.includes(i) ? 1 : a.dims[k++]);
    return { dims, data: a.data };
  },
  Squeeze: (node, ins, opset) => {
    const a = ins[0]!;
    const axes = axesOf(node, ins, opset, true).map((x) => (x < 0 ? x + a.dims.length : x));
    const dims = a.dims.filter((d, i) => (axes.length ? !axes.includes(i) : d !== 1));
    return { dims, data: a.data };
  },
  Reshape: (node, [a, s]) => ({
    dims: reshapeDims(a!.dims, Array.from(s!.data), attrInt(node, 'allowzero', 0) === 1),
    data: a!.data,
  }),
  Flatten: (node, [a]) => {
    let axis = attrInt(node, 'axis', 1);
    if (axis < 0) axis += a!.dims.length;
    return { dims: [numel(a!.dims.slice(0, axis)), numel(a!.dims.slice(axis))], data: a!.data };
  },
  Concat: (node, ins) => {
    const ts = ins.filter((t): t is Const => !!t);
    const rank = ts[0].dims.length;
    let axis = attrInt(node, 'axis', 0);
    if (axis < 0) axis += rank;
    const outer = numel(ts[0].dims.slice(0, axis));
    const dims = ts[0].dims.slice();
    dims[axis] = ts.reduce((s, t) => s + t.dims[axis], 0);
    const out: number[] = [];
    for (let o = 0; o < outer; o++) {
      for (const t of ts) {
        const inner = numel(t.dims.slice(axis));
        for (let i = 0; i < inner; i++) out.push(t.data[o * inner + i]);
      }
    }
    return { dims, data: ts[0].data instanceof Float32Array ? Float32Array.from(out) : f64(out) };
  },
  Gather: (node, [a, idx]) => {
    let axis = attrInt(node, 'axis', 0);
    if (axis < 0) axis += a!.dims.length;
    const outer = numel(a!.dims.slice(0, axis)),
      n = a!.dims[axis],
      inner = numel(a!.dims.slice(axis + 1));
    const out: number[] = [];
    for (let o = 0; o < outer; o++) {
      for (const raw of idx!.data) {
        const j = raw < 0 ? raw + n : raw;
        for (let i = 0; i < inner; i++) out.push(a!.data[(o * n + j) * inner + i]);
      }
    }
    const dims = [...a!.dims.slice(0, axis), ...idx!.dims, ...a!.dims.slice(axis + 1)];
    return { dims, data: a!.data instanceof Float32Array ? Float32Array.from(out) : f64(out) };
  },
  Slice: (node, ins, opset) => {
    const a = ins[0]!;
    let starts: number[], ends: number[], axes: number[] | null, steps: number[] | null;
    if (opset < 10) {
      starts = attrInts(node, 'starts')!;
      ends = attrInts(node, 'ends')!;
      axes = attrInts(node, 'axes');
      steps = null;
    } else {
      starts = Array.from(ins[1]!.data);
      ends = Array.from(ins[2]!.data);
      axes = ins[3] ? Array.from(ins[3].data) : null;
      steps = ins[4] ? Array.from(ins[4].data) : null;
    }
    const rank = a.dims.length;
    const ax = (axes ?? starts.map((_, i) => i)).map((x) => (x < 0 ? x + rank : x));
    const lo = a.dims.map(() => 0),
      hi = a.dims.slice(),
      st = a.dims.map(() => 1);
    ax.forEach((axis, i) => {
      const n = a.dims[axis],
        step = steps ? steps[i] : 1;
      const clamp = (v: number, neg: boolean) => {
        if (v < 0) v += n;
        return step > 0 ? Math.min(Math.max(v, 0), n) : Math.min(Math.max(v, neg ? -1 : 0), n - 1);
      };
      lo[axis] = clamp(starts[i], false);
      hi[axis] = clamp(ends[i], true);
      st[axis] = step;
    });
    const dims = a.dims.map((_, k) => Math.max(0, Math.ceil((hi[k] - lo[k]) / st[k])));
    const sa = strides(a.dims),
      so = strides(dims),
      n = numel(dims),
      out = new Float64Array(n);
    for (let i = 0; i < n; i++) {
      let r = i,
        src = 0;
      for (let k = 0; k < rank; k++) {
        const q = Math.floor(r / so[k]);
        r -= q * so[k];
        src += (lo[k] + q * st[k]) * sa[k];
      }
      out[i] = a.data[src];
    }
    return { dims, data: a.data instanceof Float32Array ? Float32Array.from(out) : out };
  },
  Transpose: (node, [a]) => {
    const rank = a!.dims.length;
    const perm = attrInts(node, 'perm') ?? a!.dims.map((_, i) => rank - 1 - i);
    const dims = perm.map((p) => a!.dims[p]);
    const sa = strides(a!.dims),
      so = strides(dims),
      n = numel(dims),
      out = new Float64Array(n);
    for (let i = 0; i < n; i++) {
      let r = i,
        src = 0;
      for (let k = 0; k < rank; k++) {
        const q = Math.floor(r / so[k]);
        r -= q * so[k];
        src += q * sa[perm[k]];
      }
      out[i] = a!.data[src];
    }
    return { dims, data: a!.data instanceof Float32Array ? Float32Array.from(out) : out };
  },
};

// ---------------------------------------------------------------------------
// fusion: fewer passes over the image (each pass is a full read + write)
// ---------------------------------------------------------------------------

function readers(plan: Plan): Map<number, number> {
  const count = new Map<number, number>();
  const see = (a: Act | null) => {
    if (a) count.set(a.id, (count.get(a.id) ?? 0) + 1);
  };
  for (const s of plan.steps) for (const a of stepInputs(s)) see(a);
  see(plan.output); // the output is read by the caller
  return count;
}

export function stepInputs(s: Step): Act[] {
  switch (s.op) {
    case 'binary':
      return s.b ? [s.a, s.b] : [s.a];
    case 'concat':
      return s.xs;
    default:
      return [s.x];
  }
}

function fuse(plan: Plan): void {
  let changed = true;
  while (changed) {
    changed = false;
    const count = readers(plan);
    const producer = new Map<number, number>();
    plan.steps.forEach((s, i) => {
      producer.set(s.y.id, i);
    });
    for (let i = 0; i < plan.steps.length && !changed; i++) {
      const s = plan.steps[i];
      // Pad (single reader) → Conv with no padding of its own: the conv reads through the pad mapping
      if (s.op === 'conv' && s.pads.every((p) => p === 0)) {
        const pi = producer.get(s.x.id);
        const p = pi !== undefined ? plan.steps[pi] : null;
        if (p && p.op === 'pad' && count.get(p.y.id) === 1) {
          plan.steps[i] = { ...s, x: p.x, pads: p.pads, padMode: p.mode, padValue: p.value };
          plan.steps.splice(pi!, 1);
          changed = true;
          continue;
        }
      }
      // activation (single reader of its input) folded into the producer's output
      if (s.op === 'unary') {
        const pi = producer.get(s.x.id);
        const p = pi !== undefined ? plan.steps[pi] : null;
        if (p && count.get(p.y.id) === 1 && 'act' in p && p.op !== 'unary' && p.act.fn === 'identity') {
          plan.steps[pi!] = { ...p, y: s.y, act: s.act } as Step;
          plan.steps.splice(i, 1);
          changed = true;
        }
      }
    }
  }
}

function computeLastUse(plan: Plan): void {
  plan.steps.forEach((s, i) => {
    for (const a of stepInputs(s)) plan.lastUse.set(a.id, i);
  });
  plan.lastUse.set(plan.output.id, Infinity);
}
