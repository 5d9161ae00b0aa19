/** The web compiles exactly the GLSL Python builds (same header, includes, defines). */
import { describe, expect, it } from 'vitest';
import { shaderSource, threeShaderSource } from '../../src/render/shaders';
import { V } from './vectors';

describe('shaders', () => {
  it('match shader_source(name, "es300")', () => {
    for (const name of Object.keys(V.shaders)) expect(shaderSource(name)).toBe(V.shaders[name]);
    expect(shaderSource('splat.vert', { SKINNING: 1 })).toBe(V.shaders_skinning['splat.vert']);
  });
  it('three gets them without the #version line (it writes it first)', () => {
    expect(threeShaderSource('splat.frag')).toBe(V.shaders['splat.frag'].replace('#version 300 es\n', ''));
  });
});
