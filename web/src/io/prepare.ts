/**
 * The worker's pipeline, importable anywhere (unit tests run it in node): parse a PLY
 * or PCD, then normalise, estimate missing normals, measure the spacing and each point's curvature.
 */
import type { CloudData } from './cloud';
import { KnnGrid } from './knn';
import {
  applyNormalisation,
  chooseNormalisation,
  type Normalisation,
  type UnitsChoice,
  type UpChoice,
} from './normalise';
import { estimateNormals } from './normals';
import { isPcd, parsePcd } from './pcd';
import { parsePly } from './ply';
import { pointCurvature } from '../splat/curvature';
import { cloudSpacing } from '../splat/spacing';

/** PLY or PCD: the magic decides, the extension breaks the tie (a PLY error otherwise). */
export function parseCloud(buffer: ArrayBuffer, name: string, onProgress?: (f: number) => void): CloudData {
  const head = new Uint8Array(buffer, 0, Math.min(buffer.byteLength, 256));
  const ply = head[0] === 0x70 && head[1] === 0x6c && head[2] === 0x79;
  if (!ply && (isPcd(head) || /\.pcd$/i.test(name))) return parsePcd(buffer, name, onProgress);
  return parsePly(buffer, name, onProgress);
}

/** Normalise, estimate missing normals, measure spacing and curvature: what every loaded cloud goes through. */
export function prepareCloud(
  cloud: CloudData,
  opts: { up?: UpChoice; units?: UnitsChoice; normalisation?: Normalisation },
  onProgress?: (f: number) => void,
): CloudData {
  const t0 = performance.now();
  const n =
    opts.normalisation ??
    chooseNormalisation(cloud.positions, opts.up ?? 'auto', opts.units ?? 'auto', cloud.frame ?? '');
  applyNormalisation(cloud, n);
  const t1 = performance.now();
  const grid = new KnnGrid(cloud.positions);
  const t2 = performance.now();
  if (!cloud.normals || cloud.normals.every((v) => v === 0)) {
    cloud.normals = estimateNormals(cloud.positions, cloud.viewpoint ?? null, undefined, onProgress, grid);
    cloud.normalsEstimated = true;
  } else {
    cloud.normalsEstimated = false;
  }
  const t3 = performance.now();
  cloud.spacing = cloudSpacing(cloud.positions, grid);
  const t4 = performance.now();
  // from the normalised positions and the normals drawn: what the shader bends by, in metres
  cloud.curvature = pointCurvature(cloud.positions, cloud.normals, grid);
  const t5 = performance.now();
  cloud.timings = {
    ...cloud.timings,
    normaliseMs: t1 - t0,
    gridMs: t2 - t1,
    normalsMs: t3 - t2,
    spacingMs: t4 - t3,
    curvatureMs: t5 - t4,
  };
  return cloud;
}
