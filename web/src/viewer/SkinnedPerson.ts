/**
 * SkinnedPerson: an animated, skinned glTF human as splats.
 *
 * Points are sampled once on the meshes' bind-pose surfaces (area-weighted,
 * seeded), each carrying its colour (texture x base colour x vertex colour; the
 * texture filtered over the sample's share of the surface, splat/footprint.ts), its
 * normal and barycentric skin weights (the 12 joint weights of the triangle's
 * corners, blended, top 4 kept and renormalised). Every frame the animation
 * mixer poses the skeleton and the vertex shader (splat.vert, `SKINNING`) skins
 * each point from three's bone texture: no CPU work per point. Drawn on expanded
 * patches, the fastest splat path (see render/SplatGeometry.ts), bent by each point's
 * curvature at the rest pose (measured once over all parts, world units).
 */
import {
  AnimationMixer,
  Group,
  Matrix3,
  Matrix4,
  Mesh,
  MeshBasicMaterial,
  Vector3,
  type AnimationAction,
  type AnimationClip,
  type BufferAttribute,
  type Material,
  type Object3D,
  type SkinnedMesh,
  type Texture,
} from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import * as SkeletonUtils from 'three/examples/jsm/utils/SkeletonUtils.js';
import type { CloudData } from '../io/cloud';
import type { Materials } from '../render/Materials';
import type { SkinData } from '../render/SplatGeometry';
import type { SplatMaterial } from '../render/SplatMaterial';
import { rng } from '../scene/mannequin';
import { pointCurvature } from '../splat/curvature';
import { footprintOf, mipChain, sampleMip, triangleLod } from '../splat/footprint';
import { cloudSpacing } from '../splat/spacing';
import { CloudBuffers } from './CloudBuffers';
import type { DrawMode, Person } from './Person';

interface SampledPart {
  meshName: string;
  buffers: CloudBuffers;
  skinned: boolean;
  count: number;
  positions: Float32Array;
}

export async function loadSkinnedPerson(
  url: string,
  name: string,
  materials: Materials,
  points: number,
  progress?: (f: number) => void,
): Promise<SkinnedPerson> {
  let gltf: Awaited<ReturnType<GLTFLoader['loadAsync']>>;
  try {
    gltf = await new GLTFLoader().loadAsync(url, (e) => {
      if (e.total) progress?.(0.8 * (e.loaded / e.total));
    });
  } catch (err) {
    progress?.(1);
    throw new Error(`${name}: not a loadable glTF/GLB (${(err as Error).message})`);
  }
  const root = gltf.scene;
  root.updateMatrixWorld(true);
  const meshes: Mesh[] = [];
  root.traverse((o) => {
    if ((o as Mesh).isMesh) meshes.push(o as Mesh);
  });
  if (!meshes.length) {
    progress?.(1);
    throw new Error(`${name}: no meshes in the file`);
  }
  const areas = meshes.map((m) => meshArea(m));
  const total = areas.reduce((s, a) => s + a, 0);
  let left = points;
  const parts: SampledPart[] = meshes.map((m, i) => {
    const n = i === meshes.length - 1 ? left : Math.round((points * areas[i]) / total);
    left -= n;
    return sampleMesh(m, n, 1 + i, footprintOf(total, points));
  });
  const world = worldSamples(meshes, parts);
  // curvature over all parts together (neighbours across seams), per world metre as the shader bends
  const curvature = pointCurvature(world.positions, world.normals);
  let o = 0;
  for (const p of parts) {
    p.buffers.cloud.curvature = curvature.slice(o, o + p.count);
    o += p.count;
  }
  progress?.(1);
  return new SkinnedPerson(name, root, gltf.animations, parts, materials, 0, cloudSpacing(world.positions));
}

/** The bind-pose samples of every part in world units (the node transforms applied). */
function worldSamples(meshes: Mesh[], parts: SampledPart[]): { positions: Float32Array; normals: Float32Array } {
  const total = parts.reduce((s, p) => s + 3 * p.count, 0);
  const positions = new Float32Array(total),
    normals = new Float32Array(total);
  const v = new Vector3();
  const nm = new Matrix3();
  let o = 0;
  parts.forEach((p, i) => {
    const src = p.buffers.cloud.normals as Float32Array;
    nm.getNormalMatrix(meshes[i].matrixWorld);
    for (let j = 0; j < p.count; j++, o += 3) {
      v.fromArray(p.positions, 3 * j)
        .applyMatrix4(meshes[i].matrixWorld)
        .toArray(positions, o);
      v.fromArray(src, 3 * j)
        .applyMatrix3(nm)
        .normalize()
        .toArray(normals, o);
    }
  });
  return { positions, normals };
}

function meshArea(m: Mesh): number {
  const pos = m.geometry.getAttribute('position') as BufferAttribute;
  const index = m.geometry.index;
  const tris = index ? index.count / 3 : pos.count / 3;
  const a = new Vector3(),
    b = new Vector3(),
    c = new Vector3();
  let area = 0;
  for (let t = 0; t < tris; t++) {
    const [i, j, k] = index
      ? [index.getX(3 * t), index.getX(3 * t + 1), index.getX(3 * t + 2)]
      : [3 * t, 3 * t + 1, 3 * t + 2];
    a.fromBufferAttribute(pos, i).applyMatrix4(m.matrixWorld);
    b.fromBufferAttribute(pos, j).applyMatrix4(m.matrixWorld);
    c.fromBufferAttribute(pos, k).applyMatrix4(m.matrixWorld);
    area += b.sub(a).cross(c.sub(a)).length() / 2;
  }
  return area;
}

/** Texture pixels for colour lookups (null when the material has no image map). */
function texels(map: Texture | null | undefined): { w: number; h: number; data: Uint8ClampedArray } | null {
  const img = map?.image as (CanvasImageSource & { width: number; height: number }) | undefined;
  if (!img?.width) return null;
  const canvas = document.createElement('canvas');
  canvas.width = img.width;
  canvas.height = img.height;
  const ctx = canvas.getContext('2d', { willReadFrequently: true }) as CanvasRenderingContext2D;
  ctx.drawImage(img, 0, 0);
  return { w: img.width, h: img.height, data: ctx.getImageData(0, 0, img.width, img.height).data };
}

function sampleMesh(m: Mesh, n: number, seed: number, footprint: number): SampledPart {
  const g = m.geometry;
  const pos = g.getAttribute('position') as BufferAttribute;
  const nrm = g.getAttribute('normal') as BufferAttribute | undefined;
  const uv = g.getAttribute('uv') as BufferAttribute | undefined;
  const vcol = g.getAttribute('color') as BufferAttribute | undefined;
  const skinIndex = g.getAttribute('skinIndex') as BufferAttribute | undefined;
  const skinWeight = g.getAttribute('skinWeight') as BufferAttribute | undefined;
  const skinned = !!(m as SkinnedMesh).isSkinnedMesh && !!skinIndex && !!skinWeight;
  const mat = (Array.isArray(m.material) ? m.material[0] : m.material) as Material & {
    map?: Texture | null;
    color?: { r: number; g: number; b: number };
  };
  const tex = texels(mat.map);
  const chain = tex && mipChain(tex.data, tex.w, tex.h);
  const base = mat.color ?? { r: 1, g: 1, b: 1 };
  const index = g.index;
  const tris = index ? index.count / 3 : pos.count / 3;
  const corner = (t: number, k: number) => (index ? index.getX(3 * t + k) : 3 * t + k);
  // area CDF in the mesh's own space (uniform density on its surface)
  const cdf = new Float64Array(tris);
  const a = new Vector3(),
    b = new Vector3(),
    c = new Vector3();
  let acc = 0;
  for (let t = 0; t < tris; t++) {
    a.fromBufferAttribute(pos, corner(t, 0));
    b.fromBufferAttribute(pos, corner(t, 1));
    c.fromBufferAttribute(pos, corner(t, 2));
    acc += b.sub(a).cross(c.sub(a)).length() / 2;
    cdf[t] = acc;
  }
  const random = rng(seed * 7919);
  const texel = [0, 0, 0, 0];
  const positions = new Float32Array(3 * n),
    normals = new Float32Array(3 * n),
    colors = new Float32Array(3 * n);
  const joints = new Float32Array(4 * n),
    weights = new Float32Array(4 * n);
  const pa = new Vector3(),
    pb = new Vector3(),
    pc = new Vector3(),
    face = new Vector3();
  for (let i = 0; i < n; i++) {
    // pick a triangle by area (binary search), then a uniform barycentric point
    const r = random() * acc;
    let lo = 0,
      hi = tris - 1;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (cdf[mid] < r) lo = mid + 1;
      else hi = mid;
    }
    let u = random(),
      v = random();
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const w = [1 - u - v, u, v];
    const ids = [corner(lo, 0), corner(lo, 1), corner(lo, 2)];
    pa.fromBufferAttribute(pos, ids[0]);
    pb.fromBufferAttribute(pos, ids[1]);
    pc.fromBufferAttribute(pos, ids[2]);
    for (let k = 0; k < 3; k++) {
      positions[3 * i + k] = w[0] * pa.getComponent(k) + w[1] * pb.getComponent(k) + w[2] * pc.getComponent(k);
    }
    if (nrm) {
      for (let k = 0; k < 3; k++) {
        normals[3 * i + k] =
          w[0] * nrm.getComponent(ids[0], k) + w[1] * nrm.getComponent(ids[1], k) + w[2] * nrm.getComponent(ids[2], k);
      }
    } else {
      face.subVectors(pb, pa).cross(new Vector3().subVectors(pc, pa));
      normals.set([face.x, face.y, face.z], 3 * i);
    }
    const nl = Math.hypot(normals[3 * i], normals[3 * i + 1], normals[3 * i + 2]) || 1;
    for (let k = 0; k < 3; k++) normals[3 * i + k] /= nl;
    let rgb = [base.r, base.g, base.b];
    if (tex && chain && uv) {
      const tu = w[0] * uv.getX(ids[0]) + w[1] * uv.getX(ids[1]) + w[2] * uv.getX(ids[2]);
      const tv = w[0] * uv.getY(ids[0]) + w[1] * uv.getY(ids[1]) + w[2] * uv.getY(ids[2]);
      // glTF UV (0, 0) is the top-left texel (three keeps flipY = false for glTF)
      const lod = triangleLod(
        [pa, pb, pc].map((q) => [q.x, q.y, q.z]),
        ids.map((k) => [uv.getX(k), uv.getY(k)]),
        tex.w,
        tex.h,
        footprint,
      );
      sampleMip(chain, tu, tv, lod, texel);
      rgb = [rgb[0] * texel[0], rgb[1] * texel[1], rgb[2] * texel[2]];
    }
    if (vcol) {
      for (let k = 0; k < 3; k++) {
        rgb[k] *=
          w[0] * vcol.getComponent(ids[0], k) +
          w[1] * vcol.getComponent(ids[1], k) +
          w[2] * vcol.getComponent(ids[2], k);
      }
    }
    colors.set(rgb, 3 * i);
    if (skinned) blendSkin(skinIndex as BufferAttribute, skinWeight as BufferAttribute, ids, w, joints, weights, i);
  }
  const cloud: CloudData = { count: n, positions, colors, normals };
  const skin: SkinData | undefined = skinned ? { joints, weights } : undefined;
  return { meshName: m.name || m.uuid, buffers: new CloudBuffers(cloud, skin), skinned, count: n, positions };
}

/** Barycentric blend of the corners' joint weights; the 4 largest kept, renormalised. */
function blendSkin(
  si: BufferAttribute,
  sw: BufferAttribute,
  ids: number[],
  w: number[],
  joints: Float32Array,
  weights: Float32Array,
  i: number,
) {
  const acc = new Map<number, number>();
  for (let c = 0; c < 3; c++) {
    for (let k = 0; k < 4; k++) {
      const wt = sw.getComponent(ids[c], k) * w[c];
      if (wt <= 0) continue;
      const j = si.getComponent(ids[c], k);
      acc.set(j, (acc.get(j) ?? 0) + wt);
    }
  }
  const top = [...acc.entries()].sort((x, y) => y[1] - x[1]).slice(0, 4);
  const sum = top.reduce((s, [, x]) => s + x, 0) || 1;
  top.forEach(([j, x], k) => {
    joints[4 * i + k] = j;
    weights[4 * i + k] = x / sum;
  });
}

export class SkinnedPerson implements Person {
  readonly kind = 'skinned';
  readonly object = new Group();
  readonly mixer: AnimationMixer;
  private action: AnimationAction | null = null;
  private splats: { mesh: Mesh; source: Mesh; material: SplatMaterial | null }[] = [];
  private bbox: { min: number[]; max: number[]; center: number[] };
  clip = '';

  constructor(
    readonly name: string,
    private root: Object3D,
    readonly clips: AnimationClip[],
    private parts: SampledPart[],
    private materials: Materials,
    timeOffset = 0,
    readonly spacing = 0,
  ) {
    this.object.name = name;
    this.object.add(root);
    const meshes: Mesh[] = [];
    root.traverse((o) => {
      if ((o as Mesh).isMesh) meshes.push(o as Mesh);
    });
    meshes.forEach((source, i) => {
      const part = parts[i];
      const material = part.skinned ? materials.skinnedMaterial() : null;
      const mesh = new Mesh(part.buffers.splatGeometry(materials.params), material ?? materials.splat);
      materials.bindDensity(mesh, () => this.spacing);
      mesh.frustumCulled = false; // skinned points move outside their bind-pose bounds
      // the splats replace the mesh: drawn as its child (same model matrix), the mesh itself hidden
      (source.material as Material[] | Material) = hiddenMaterial;
      source.add(mesh);
      this.splats.push({ mesh, source, material });
    });
    this.mixer = new AnimationMixer(root);
    const preferred = clips.find((c) => /walk/i.test(c.name)) ?? clips[0];
    if (preferred) this.setClip(preferred.name);
    this.mixer.setTime(timeOffset);
    this.bbox = this.computeBounds();
  }

  get points() {
    return this.parts.reduce((s, p) => s + p.count, 0);
  }
  get hasNormals() {
    return true;
  }
  bounds() {
    return this.bbox;
  }

  /** Play the named animation clip (looping). */
  setClip(name: string) {
    const clip = this.clips.find((c) => c.name === name);
    if (!clip) return;
    this.action?.stop();
    this.action = this.mixer.clipAction(clip);
    this.action.play();
    this.clip = name;
  }

  update(_time: number, dt: number) {
    this.mixer.update(dt);
    this.root.updateMatrixWorld(true);
    for (const s of this.splats) {
      if (!s.material) continue;
      const sm = s.source as SkinnedMesh;
      sm.skeleton.update();
      if (!sm.skeleton.boneTexture) sm.skeleton.computeBoneTexture();
      // the splat mesh is the skinned mesh's child with an identity transform: same model matrix
      s.material.setSkeleton(sm.skeleton.boneTexture, sm.bindMatrix, sm.bindMatrixInverse);
    }
  }

  private computeBounds() {
    this.update(0, 0);
    const min = [Infinity, Infinity, Infinity],
      max = [-Infinity, -Infinity, -Infinity];
    const v = new Vector3();
    const m = new Matrix4();
    for (const s of this.splats) {
      m.copy(s.source.matrixWorld);
      const p = s.mesh.geometry.getAttribute('center') as BufferAttribute;
      for (let i = 0; i < p.count; i += 29) {
        v.fromBufferAttribute(p, i).applyMatrix4(m);
        for (let k = 0; k < 3; k++) {
          min[k] = Math.min(min[k], v.getComponent(k));
          max[k] = Math.max(max[k], v.getComponent(k));
        }
      }
    }
    return { min, max, center: [0, 1, 2].map((k) => (min[k] + max[k]) / 2) };
  }

  setMode(mode: DrawMode) {
    // THREE.Points cannot be skinned with the splat's per-point weights: skinned people stay splats,
    // on the geometry SplatParams.bend asks for
    this.splats.forEach((s, i) => {
      s.mesh.visible = true;
      s.mesh.geometry = this.parts[i].buffers.splatGeometry(this.materials.params);
    });
    void mode;
  }

  clone(): Person {
    const root = SkeletonUtils.clone(this.root);
    root.traverse((o) => {
      if ((o as Mesh).isMesh) o.children.length = 0;
    });
    return new SkinnedPerson(this.name, root, this.clips, this.parts, this.materials, Math.random() * 2, this.spacing);
  }

  dispose() {
    for (const s of this.splats) if (s.material) this.materials.releaseSkinned(s.material);
  }
}

/** three skips a mesh whose material is invisible but still draws its children (the splats). */
const hiddenMaterial = new MeshBasicMaterial({ visible: false });
