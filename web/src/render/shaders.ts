/**
 * The splat GLSL from the repository's shaders/ folder, compiled as GLSL ES 3.00.
 *
 * Exactly what src/pointlift/shaders.py does for dialect 'es300': the header, then
 * `#define`s, then the body with `#include "file"` lines expanded recursively.
 * Defines are written into the source here, never through three's `defines`.
 */
import lighting from '../../../shaders/lighting.glsl?raw';
import splatFrag from '../../../shaders/splat.frag?raw';
import splatVert from '../../../shaders/splat.vert?raw';

export const ES300_HEADER = '#version 300 es\nprecision highp float;\nprecision highp int;\n';

export const SHADER_FILES: Record<string, string> = {
  'splat.vert': splatVert,
  'splat.frag': splatFrag,
  'lighting.glsl': lighting,
};

// same pattern as shaders.py (re.M): identical expansion, blank lines included
const INCLUDE = /^\s*#include\s+"([^"]+)"\s*$/gm;

function expand(name: string, seen: Set<string>): string {
  if (seen.has(name)) throw new Error(`shaders/${name}: recursive #include`);
  const text = SHADER_FILES[name];
  if (text === undefined) throw new Error(`shaders/${name}: not bundled`);
  const inner = new Set(seen).add(name);
  return text.replace(INCLUDE, (_m, file: string) => expand(file, inner));
}

/**
 * For three.js: the same source without its `#version` line, which three writes
 * itself (first, before its SHADER_NAME defines) given `glslVersion: GLSL3`.
 */
export function threeShaderSource(name: string, defines: Record<string, string | number> = {}): string {
  return shaderSource(name, defines).slice('#version 300 es\n'.length);
}

/** Full GLSL ES 3.00 source of shaders/NAME with defines and includes expanded. */
export function shaderSource(name: string, defines: Record<string, string | number> = {}): string {
  const body = expand(name, new Set());
  const lines = Object.entries(defines)
    .map(([k, v]) => `#define ${k} ${v}\n`)
    .join('');
  return ES300_HEADER + lines + body;
}
