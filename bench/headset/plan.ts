/**
 * The browser gl engine's own plan of a network, as JSON: one entry per shader pass with
 * the texels it shades, fetches and writes and the multiply-adds it does (bench/headset_cost.py
 * turns them into milliseconds per device).
 *
 *   node plan.mjs MODEL.onnx SIZE MAX_TEXTURE_SIZE      (bundled from this file by headset_cost.py)
 *
 * The model is decoded and planned by web/src/nn/onnx.ts and graph.ts (planGraph, with its
 * fusions); activation layouts come from web/src/nn/gl/tensor.ts (layoutFor). The passes per
 * step are those of GlEngine.passesFor in web/src/nn/gl/engine.ts (conv weights in textures,
 * the default), the fetch counts those of the shader bodies in web/src/nn/gl/shaders.ts: a change
 * there must be mirrored in passesOf() below.
 */
import { readFileSync } from 'node:fs';
import { holeFillOf, readMetadata } from '../../web/src/model/metadata';
import { LEVELS } from '../../web/src/nn/fill';
import { type Act, type Step, planGraph } from '../../web/src/nn/graph';
import { decodeModel } from '../../web/src/nn/onnx';
import { layoutFor } from '../../web/src/nn/gl/tensor';

const REDUCE_BLOCK = 8; // engine.ts

interface Pass {
  label: string;
  out: { c: number; h: number; w: number };
  /** fragments shaded: the whole output texture (tiles past C/4 groups are drawn too, and zeroed) */
  texels: number;
  /** texelFetch calls from activations, and from constant textures (weights, bias, scale) */
  fetchAct: number;
  fetchConst: number;
  /** texels of the activation textures read (each read once from memory, if the caches hold the reuse) */
  srcTexels: number;
  /** texels of the constant textures (RGBA32F always) */
  constTexels: number;
  /** multiply-adds as the shader does them (mat4 x vec4 per tap and input group, padding lanes included) */
  shaderMacs: number;
  /** multiply-adds of the network itself (ONNX semantics) */
  macs: number;
  /** texels written in the precision's format, when not all of `texels` (the fill's R8 masks) */
  outTexels?: number;
  /** bytes moved in textures whose format is fixed whatever the precision (the fill's R8 masks, RGBA32F levels) */
  fixedBytes?: number;
}

const texelsOf = (a: { c: number; h: number; w: number }, max: number) => {
  const l = layoutFor(a.c, a.h, a.w, max);
  return l.texW * l.texH;
};

function pass(label: string, out: Act | { c: number; h: number; w: number }, ins: Act[], max: number,
  perTexel: { act: number; konst?: number; macs?: number }, constTexels = 0, macs = 0): Pass {
  const texels = texelsOf(out, max);
  return {
    label, out: { c: out.c, h: out.h, w: out.w }, texels,
    fetchAct: texels * perTexel.act, fetchConst: texels * (perTexel.konst ?? 0),
    srcTexels: ins.reduce((s, a) => s + texelsOf(a, max), 0), constTexels,
    shaderMacs: texels * (perTexel.macs ?? 0), macs,
  };
}

/** The passes GlEngine.passesFor emits for one step, with what each one costs. */
function passesOf(s: Step, max: number): Pass[] {
  const c4 = (c: number) => Math.ceil(c / 4);
  switch (s.op) {
    case 'conv': {
      const oc = s.y.c, ic = s.x.c, ocg = oc / s.group, icg = ic / s.group, taps = s.kh * s.kw;
      // input groups per output group: all of them, or those of its conv group (engine.convWeights)
      let ign = c4(ic);
      if (s.group > 1) {
        ign = 0;
        for (let og = 0; og < c4(oc); og++) {
          const start = Math.floor((Math.floor((og * 4) / ocg) * icg) / 4);
          const end = Math.ceil(((Math.floor((Math.min(oc, og * 4 + 4) - 1) / ocg) + 1) * icg) / 4);
          ign = Math.max(ign, end - start);
        }
      }
      const weightTexels = taps * 4 * c4(oc) * ign + c4(oc);
      const trueMacs = oc * icg * taps * s.y.h * s.y.w;
      return [pass(`Conv${s.kh}x${s.kw}`, s.y, [s.x], max,
        { act: ign * taps, konst: ign * taps * 4 + 1, macs: ign * taps * 16 }, weightTexels, trueMacs)];
    }
    case 'unary': return [pass(s.act.fn, s.y, [s.x], max, { act: 1 })];
    case 'binary':
      return [pass(s.fn, s.y, s.b ? [s.a, s.b] : [s.a], max, { act: s.b ? 2 : 1, konst: s.b ? 0 : 1 },
        s.b ? 0 : c4(s.a.c), s.y.c * s.y.h * s.y.w)];
    case 'concat': {
      const whole = s.xs.every((x) => x.c % 4 === 0);
      return [pass('Concat', s.y, s.xs, max, { act: whole ? 1 : 4 })];
    }
    case 'pad': return [pass('Pad', s.y, [s.x], max, { act: 1 })];
    case 'resize': return [pass('Resize', s.y, [s.x], max, { act: s.mode === 'nearest' ? 1 : 4 })];
    case 'depthToSpace': return [pass('DepthToSpace', s.y, [s.x], max, { act: 4 })];
    case 'spaceToDepth': return [pass('SpaceToDepth', s.y, [s.x], max, { act: 4 })];
    case 'affine':
      return [pass('BatchNormalization', s.y, [s.x], max, { act: 1, konst: 2 }, 2 * c4(s.x.c), s.x.c * s.x.h * s.x.w)];
    case 'instanceNorm': {
      // hierarchical block sums down to 1×1 per channel: Σx, then Σ(x − mean)², then the apply pass
      const out: Pass[] = [];
      const chain = (label: string, extra: number) => {
        let cur = { c: s.x.c, h: s.x.h, w: s.x.w };
        let first = true;
        do {
          const next = { c: cur.c, h: Math.ceil(cur.h / REDUCE_BLOCK), w: Math.ceil(cur.w / REDUCE_BLOCK) };
          const srcs = [{ id: -1, ...cur }];
          out.push(pass(first ? label : 'ReduceSum', next, srcs as Act[], max,
            { act: REDUCE_BLOCK * REDUCE_BLOCK + (first ? extra : 0) }));
          cur = next;
          first = false;
        } while (cur.h > 1 || cur.w > 1);
      };
      chain('ReduceSum', 0);
      chain('ReduceVar', 1);
      out.push(pass('InstanceNormalization', s.y, [s.x], max, { act: 3, konst: 2 }, 2 * c4(s.x.c),
        2 * s.x.c * s.x.h * s.x.w));
      return out;
    }
  }
}

/**
 * The hole fill's passes (FillPasses.run, web/src/nn/fill.ts) on a size² crop at closing radius r, in its
 * order: three 1-D grows into R8 masks, LEVELS pulls and LEVELS - 1 pushes over RGBA32F levels, the apply
 * pass. A grow stops at the first covered tap: its fetches are the worst case, 2r + 1 per texel.
 */
function fillPasses(size: number, r: number): Pass[] {
  const taps = 2 * r + 1;
  const crop = { w: size, h: size };
  const levels: { w: number; h: number }[] = [];
  for (let l = 1, w = size, h = size; l <= LEVELS; l++) {
    w = Math.ceil(w / 2);
    h = Math.ceil(h / 2);
    levels.push({ w, h });
  }
  const n = (t: { w: number; h: number }) => t.w * t.h;
  const full = n(crop);
  const fill = (label: string, at: { w: number; h: number }, c: number, fetch: number, src: number, out: number,
    fixedBytes: number): Pass => ({
    label, out: { c, h: at.h, w: at.w }, texels: n(at), fetchAct: n(at) * fetch, fetchConst: 0,
    srcTexels: src, constTexels: 0, shaderMacs: 0, macs: 0, outTexels: out, fixedBytes,
  });
  const passes = [
    fill('Fill grow', crop, 1, taps, full, 0, full), // the crop's code -> an R8 mask
    fill('Fill grow', crop, 1, taps, 0, 0, 2 * full), // mask -> mask
    fill('Fill grow', crop, 1, taps, 0, 0, 2 * full),
  ];
  levels.forEach((at, i) => { // halvings: the crop's (rgb·w, w), then each level's, -> RGBA32F
    passes.push(fill('Fill pull', at, 4, 4, i ? 0 : full, 0, 16 * ((i ? n(levels[i - 1]) : 0) + n(at))));
  });
  for (let l = LEVELS - 1; l >= 1; l--) { // level l's (c, w) and the coarser colour -> level l's colour
    const at = levels[l - 1];
    passes.push(fill('Fill push', at, 4, 5, 0, 0, 16 * (2 * n(at) + n(levels[l]))));
  }
  // the crop, the last mask's column and level 1's colour -> the filled crop
  passes.push(fill('Fill apply', crop, 4, 1 + taps + 4, full, full, full + 16 * n(levels[0])));
  return passes;
}

function main(): void {
  const [file, sizeArg, maxArg, radiusArg] = process.argv.slice(2);
  if (!file || !sizeArg) throw new Error('usage: node plan.mjs MODEL.onnx SIZE [MAX_TEXTURE_SIZE [FILL_RADIUS]]');
  const size = Number(sizeArg), max = Number(maxArg ?? 16384), radius = Number(radiusArg ?? 1);
  const bytes = readFileSync(file);
  const model = decodeModel(bytes);
  const plan = planGraph(model, size, size);
  const passes = plan.steps.flatMap((s) => passesOf(s, max));
  // a model with a hole fill (metadata `fill`) has its passes run on each crop before the network's
  const fill = holeFillOf(readMetadata(bytes)) ? fillPasses(size, radius) : [];
  process.stdout.write(JSON.stringify({
    model: file, size, maxTextureSize: max, steps: plan.steps.length,
    input: { c: plan.input.c, h: plan.input.h, w: plan.input.w }, passes, fill, fillRadius: fill.length ? radius : 0,
  }) + '\n');
}

main();
