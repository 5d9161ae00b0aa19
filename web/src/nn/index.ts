/**
 * Neural enhancement for the viewer: the module ModelManager loads (see
 * web/src/model/ModelManager.ts) to turn a model file into an Enhancer.
 *
 * URL parameters choose the engine and crop: `?engine=auto|gl|ort|ort-wasm|ort-webgpu`
 * (default auto: the fastest on this machine, timed while the model loads), `?crop=centre|people|fovea` (default centre), `?tile=N` (default
 * the model's tile metadata, else 720), `?precision=float32|float16`.
 */
import { Box3, Vector3 } from 'three';
import type { ModelMetadata } from '../model/metadata';
import { densityScale } from '../splat/spacing';
import type { Viewer } from '../viewer/Viewer';
import { type EngineChoice, type EnhancerOptions, NnEnhancer } from './enhancer';
import type { FloatFormat } from './gl/tensor';
import { CROP_MODES, type CropMode } from './pipeline';

export { NnEnhancer } from './enhancer';
export type { EnhancerOptions } from './enhancer';

const ENGINES: EngineChoice[] = ['auto', 'gl', 'ort', 'ort-wasm', 'ort-webgpu'];

/** Enhancer options from the page URL (unknown values are ignored with a console warning). */
export function optionsFromUrl(search = globalThis.location?.search ?? ''): EnhancerOptions {
  const q = new URLSearchParams(search);
  const opts: EnhancerOptions = {};
  const engine = q.get('engine'),
    crop = q.get('crop'),
    tile = q.get('tile'),
    precision = q.get('precision');
  if (engine) {
    if (ENGINES.includes(engine as EngineChoice)) opts.engine = engine as EngineChoice;
    else console.warn(`engine=${engine} is not one of ${ENGINES.join(', ')}; using auto`);
  }
  if (crop) {
    if (CROP_MODES.includes(crop as CropMode)) opts.crop = crop as CropMode;
    else console.warn(`crop=${crop} is not one of ${CROP_MODES.join(', ')}; using centre`);
  }
  if (tile && Number(tile) > 0) opts.tile = Math.floor(Number(tile));
  if (precision === 'float16' || precision === 'float32') opts.precision = precision as FloatFormat;
  return opts;
}

/** World-space boxes of the viewer's people (their local bounds through their world matrices) and their density scales. */
function peopleBoxes(viewer: Viewer): { min: number[]; max: number[]; density: number }[] {
  return viewer.people.map((p) => {
    p.object.updateWorldMatrix(true, false);
    const b = p.bounds();
    const box = new Box3(new Vector3(...b.min), new Vector3(...b.max)).applyMatrix4(p.object.matrixWorld);
    // the u_density their splats draw at (render/Materials.ts bindDensity)
    return {
      min: box.min.toArray(),
      max: box.max.toArray(),
      density: densityScale(viewer.materials.params, p.spacing),
    };
  });
}

export async function createEnhancer(opts: {
  bytes: ArrayBuffer;
  meta: ModelMetadata;
  viewer: Viewer;
  name: string;
  options?: EnhancerOptions;
}): Promise<NnEnhancer> {
  const gl = opts.viewer.renderer.getContext() as WebGL2RenderingContext;
  const enhancer = await NnEnhancer.create(gl, opts.bytes, opts.meta, {
    ...optionsFromUrl(),
    ...opts.options,
    name: opts.name,
    people: () => peopleBoxes(opts.viewer),
  });
  opts.viewer.renderer.resetState(); // the warm-up / engine probe bound its own GL state
  return enhancer;
}
