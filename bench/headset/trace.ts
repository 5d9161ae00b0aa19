/**
 * The gl engine's real passes, traced: GlEngine (web/src/nn/gl/engine.ts) compiles and runs a
 * network against a recording stand-in for WebGL2, and the trace (every program's GLSL, every
 * texture's size and format, every draw with its bound textures and target) is written as JSON
 * for bench/gpu/gl_engine.py to replay on a real GPU through EGL (moderngl). Texture contents are
 * not recorded: timing does not depend on them, and the replay fills them with random values.
 *
 * Given FILL_RADIUS, a model with a hole fill (metadata `fill`) has its passes (web/src/nn/fill.ts) traced
 * first, on a crop with its splat code at that closing radius, as the viewer runs them before the network
 * (their uniforms are not recorded: the GPU replay traces the network alone).
 *
 *   node trace.mjs MODEL.onnx SIZE float32|float16 [FILL_RADIUS] > trace.json   (bundled by bench/headset_cost.py)
 */
import { readFileSync } from 'node:fs';
import { holeFillOf, readMetadata } from '../../web/src/model/metadata';
import { FillPasses } from '../../web/src/nn/fill';
import { GlEngine } from '../../web/src/nn/gl/engine';
import { decodeModel } from '../../web/src/nn/onnx';

interface Obj { id: number; kind: string }
interface Tex { id: number; w: number; h: number; format: string }
interface Prog { id: number; fs: string; units: Record<string, number> }
interface Draw { prog: number; target: number; viewport: number[]; units: [number, number][] }

const PARAMS: Record<string, unknown> = {
  MAX_TEXTURE_SIZE: 16384, MAX_UNIFORM_BLOCK_SIZE: 65536, UNIFORM_BUFFER_OFFSET_ALIGNMENT: 256,
};

function recorder() {
  let next = 1;
  const make = (kind: string): Obj => ({ id: next++, kind });
  const textures = new Map<number, Tex>(), programs = new Map<number, Prog>(), draws: Draw[] = [];
  const shaders = new Map<number, string>(), attached = new Map<number, number[]>();
  const fboTex = new Map<number, number>(), units = new Map<number, number>();
  const locations = new Map<string, { prog: number; name: string }>();
  let boundTex = 0, boundFbo = 0, prog = 0, unit = 0, viewport = [0, 0, 0, 0];
  let vertex = '';
  const api: Record<string, (...a: any[]) => unknown> = {
    getExtension: () => ({}),
    getParameter: (p: string) => (p === 'FRAMEBUFFER_BINDING' ? (boundFbo ? { id: boundFbo } : null) : PARAMS[p] ?? 0),
    createVertexArray: () => make('vao'), bindVertexArray: () => undefined, deleteVertexArray: () => undefined,
    createShader: (type: string) => ({ ...make('shader'), type }),
    shaderSource: (s: Obj & { type: string }, src: string) => {
      shaders.set(s.id, src);
      if (s.type === 'VERTEX_SHADER') vertex = src;
    },
    compileShader: () => undefined, getShaderParameter: () => true, getShaderInfoLog: () => '',
    deleteShader: () => undefined,
    createProgram: () => make('program'),
    attachShader: (p: Obj, s: Obj) => attached.set(p.id, [...(attached.get(p.id) ?? []), s.id]),
    linkProgram: (p: Obj) => {
      const fs = (attached.get(p.id) ?? []).map((id) => shaders.get(id)!).find((src) => src !== vertex) ?? '';
      programs.set(p.id, { id: p.id, fs, units: {} });
    },
    getProgramParameter: () => true, getProgramInfoLog: () => '', deleteProgram: () => undefined,
    useProgram: (p: Obj | null) => { prog = p ? p.id : 0; },
    getUniformLocation: (p: Obj, name: string) => {
      const key = `${p.id}:${name}`;
      locations.set(key, { prog: p.id, name });
      return key;
    },
    uniform1f: () => undefined, uniform2i: () => undefined,
    uniform1i: (loc: string, v: number) => {
      const l = locations.get(loc)!;
      programs.get(l.prog)!.units[l.name] = v;
    },
    getUniformBlockIndex: () => 'INVALID_INDEX', uniformBlockBinding: () => undefined,
    createTexture: () => make('texture'),
    bindTexture: (_t: string, t: Obj | null) => {
      boundTex = t ? t.id : 0;
      units.set(unit, boundTex);
    },
    activeTexture: (u: string) => { unit = Number(String(u).replace('TEXTURE', '')) || 0; },
    texStorage2D: (_t: string, _l: number, format: string, w: number, h: number) => {
      textures.set(boundTex, { id: boundTex, w, h, format });
    },
    texImage2D: (_t: string, _l: number, format: string, w: number, h: number) => {
      textures.set(boundTex, { id: boundTex, w, h, format });
    },
    texSubImage2D: () => undefined, texParameteri: () => undefined, pixelStorei: () => undefined,
    deleteTexture: () => undefined,
    createFramebuffer: () => make('framebuffer'),
    bindFramebuffer: (_t: string, f: Obj | null) => { boundFbo = f ? f.id : 0; },
    framebufferTexture2D: (_t: string, _a: string, _tt: string, t: Obj) => fboTex.set(boundFbo, t.id),
    checkFramebufferStatus: () => 'FRAMEBUFFER_COMPLETE', deleteFramebuffer: () => undefined,
    createBuffer: () => make('buffer'), bindBuffer: () => undefined, bufferData: () => undefined,
    bindBufferRange: () => undefined, deleteBuffer: () => undefined,
    viewport: (x: number, y: number, w: number, h: number) => { viewport = [x, y, w, h]; },
    disable: () => undefined, colorMask: () => undefined,
    drawArrays: () => {
      const p = programs.get(prog)!;
      const bound = Object.values(p.units).map((u): [number, number] => [u, units.get(u) ?? 0]);
      draws.push({ prog, target: fboTex.get(boundFbo) ?? 0, viewport: [...viewport], units: bound });
    },
    finish: () => undefined, readPixels: () => undefined,
  };
  // enum names stand for themselves; anything the engine calls that is not above fails loudly
  const gl = new Proxy(api, {
    get(target, name: string) {
      if (name in target) return target[name];
      if (/^[A-Z0-9_]+$/.test(name)) return name;
      throw new Error(`trace.ts: the gl engine called gl.${name}, which the recorder does not know`);
    },
  });
  return { gl: gl as unknown as WebGL2RenderingContext, textures, programs, draws, vertex: () => vertex };
}

function main(): void {
  const [file, sizeArg, precision, radiusArg] = process.argv.slice(2);
  if (!file || !sizeArg) throw new Error('usage: node trace.mjs MODEL.onnx SIZE [float32|float16 [FILL_RADIUS]]');
  const size = Number(sizeArg);
  const rec = recorder();
  const format = (precision ?? 'float32') as 'float32' | 'float16';
  const bytes = readFileSync(file);
  const engine = new GlEngine(rec.gl, decodeModel(bytes), { precision: format });
  const fill = radiusArg && holeFillOf(readMetadata(bytes)) ? new FillPasses(rec.gl) : null;
  const input = engine.upload(new Float32Array(3 * size * size), 3, size, size);
  const crop = fill ? engine.upload(new Float32Array(4 * size * size), 4, size, size) : null;
  rec.draws.length = 0; // the uploads draw nothing; what follows is one crop's fill (if any) and network
  if (fill && crop) fill.run(crop, Number(radiusArg), input);
  const output = engine.run(input);
  process.stdout.write(JSON.stringify({
    model: file, size, precision: precision ?? 'float32', vertex: rec.vertex(),
    input: (input as unknown as { tex: Obj }).tex.id, output: (output as unknown as { tex: Obj }).tex.id,
    textures: [...rec.textures.values()], programs: [...rec.programs.values()], draws: rec.draws,
  }) + '\n');
}

main();
