/**
 * SplatMaterial: shaders/splat.vert + splat.frag as a three.js RawShaderMaterial.
 *
 * The shader's matrices and eye use three's built-in uniform names (modelMatrix,
 * viewMatrix, projectionMatrix, cameraPosition), which three sets for every
 * object and, in WebXR, for every eye. The size law and lighting uniforms come
 * from SplatParams exactly as src/pointlift/splat/render.py sets them.
 */
import { DoubleSide, GLSL3, LessDepth, Matrix4, RawShaderMaterial, Vector2, Vector3, type Texture } from 'three';
import type { SplatParams } from '../splat/params';
import { threeShaderSource } from './shaders';

export class SplatMaterial extends RawShaderMaterial {
  readonly skinning: boolean;

  constructor(params: SplatParams, skinning = false) {
    const defines: Record<string, number> = skinning ? { SKINNING: 1 } : {};
    super({
      glslVersion: GLSL3,
      vertexShader: threeShaderSource('splat.vert', defines),
      fragmentShader: threeShaderSource('splat.frag', defines),
      uniforms: {
        u_law: { value: 1 },
        u_lam: { value: 0 },
        u_clamp: { value: new Vector2() },
        u_poly: { value: new Vector3() },
        u_scale: { value: 1 },
        u_orient: { value: 0 },
        u_bend: { value: 1 },
        u_dome: { value: 0 },
        // per person: density_scale of its cloud (Materials.bindDensity sets it before each draw)
        u_density: { value: 1 },
        u_shape: { value: 0 },
        u_lighting: { value: 0 },
        u_lightDir: { value: new Vector3() },
        u_phong: { value: new Vector3() },
        boneTexture: { value: null },
        bindMatrix: { value: new Matrix4() },
        bindMatrixInverse: { value: new Matrix4() },
      },
      // the vertex shader culls back faces itself (and Python draws with culling off)
      side: DoubleSide,
      // '<' as render.py: on a depth tie the first splat drawn wins (three's default '<=' picks the last)
      depthFunc: LessDepth,
    });
    this.skinning = skinning;
    this.setParams(params);
  }

  setParams(p: SplatParams): void {
    const u = this.uniforms;
    u.u_law.value = p.law === 'inverse' ? 0 : 1;
    u.u_lam.value = p.lam;
    (u.u_clamp.value as Vector2).set(p.a, p.b);
    (u.u_poly.value as Vector3).set(p.c, p.d, p.e);
    u.u_scale.value = p.scale;
    u.u_orient.value = p.orient === 'normal' ? 0 : 1;
    u.u_bend.value = p.bend ? 1 : 0;
    u.u_dome.value = p.dome;
    u.u_shape.value = p.shape === 'square' ? 0 : 1;
    u.u_lighting.value = p.lighting ? 1 : 0;
    (u.u_lightDir.value as Vector3).set(...p.light_dir);
    (u.u_phong.value as Vector3).set(p.ambient, p.specular, p.shininess);
  }

  /** Bind a skeleton's bone texture and bind matrices (skinned humans). */
  setSkeleton(boneTexture: Texture | null, bindMatrix: Matrix4, bindMatrixInverse: Matrix4): void {
    this.uniforms.boneTexture.value = boneTexture;
    (this.uniforms.bindMatrix.value as Matrix4).copy(bindMatrix);
    (this.uniforms.bindMatrixInverse.value as Matrix4).copy(bindMatrixInverse);
  }
}
