/**
 * Web Worker: fetch, parse and prepare point clouds off the main thread, so a million
 * points load without freezing the page. Per file: download, parse (PLY or PCD, by the
 * file's magic, then its extension), normalise (io/normalise.ts: up axis, units, a sensor
 * capture stood on its lowest point), estimate normals when the file has none (or all
 * zero, as 3DGS PLYs store; io/normals.ts), measure the spacing (splat/spacing.ts) and each
 * point's curvature (splat/curvature.ts).
 * Messages:
 *   in:  { id, url | buffer, name, up?, units?, normalisation? }   normalisation: reuse a
 *        decided transform (a sequence's later frames) instead of choosing one
 *   out: { id, type: 'progress', fraction }     download 0-0.3, parse -0.45, normals -0.95, spacing -1
 *        { id, type: 'done', cloud }            arrays transferred, not copied
 *        { id, type: 'error', message }         one line naming the file and the problem
 */
import type { Normalisation, UnitsChoice, UpChoice } from './normalise';
import { PcdError } from './pcd';
import { PlyError } from './ply';
import { parseCloud, prepareCloud } from './prepare';

export interface CloudRequest {
  id: number;
  url?: string;
  buffer?: ArrayBuffer;
  name: string;
  up?: UpChoice;
  units?: UnitsChoice;
  normalisation?: Normalisation;
}

const post = (msg: unknown, transfer: Transferable[] = []) => (self as unknown as Worker).postMessage(msg, transfer);

async function download(id: number, url: string, name: string): Promise<ArrayBuffer> {
  let res: Response;
  try {
    res = await fetch(url);
  } catch (err) {
    throw new PlyError(`${name}: cannot download (${(err as Error).message})`);
  }
  if (!res.ok) throw new PlyError(`${name}: cannot download (HTTP ${res.status})`);
  const total = Number(res.headers.get('Content-Length')) || 0;
  if (!res.body || !total) return res.arrayBuffer();
  const out = new Uint8Array(total);
  const reader = res.body.getReader();
  let got = 0;
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    if (got + value.length > total) throw new PlyError(`${name}: longer than its Content-Length`);
    out.set(value, got);
    got += value.length;
    post({ id, type: 'progress', fraction: 0.3 * (got / total) });
  }
  return out.buffer.slice(0, got);
}

self.onmessage = async (ev: MessageEvent<CloudRequest>) => {
  const { id, url, name } = ev.data;
  try {
    const t0 = performance.now();
    const buffer = ev.data.buffer ?? (await download(id, url as string, name));
    const t1 = performance.now();
    let last = 0;
    const report = (f: number) => {
      if (f - last >= 0.01 || f === 1) {
        last = f;
        post({ id, type: 'progress', fraction: f });
      }
    };
    const cloud = parseCloud(buffer, name, (f) => report(0.3 + 0.15 * f));
    cloud.timings = { downloadMs: t1 - t0, parseMs: performance.now() - t1 };
    prepareCloud(cloud, ev.data, (f) => report(0.45 + 0.5 * f));
    report(1);
    const transfer: Transferable[] = [cloud.positions.buffer, cloud.colors.buffer];
    if (cloud.normals) transfer.push(cloud.normals.buffer);
    if (cloud.curvature) transfer.push(cloud.curvature.buffer);
    post({ id, type: 'done', cloud }, transfer);
  } catch (err) {
    const known = err instanceof PlyError || err instanceof PcdError;
    const message = known ? (err as Error).message : `${name}: ${(err as Error).message || String(err)}`;
    post({ id, type: 'error', message });
  }
};
