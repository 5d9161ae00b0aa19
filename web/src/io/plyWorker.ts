/**
 * Web Worker: fetch and parse PLY files off the main thread, so a million points
 * load without freezing the page. Messages:
 *   in:  { id, url, name }                      (or { id, buffer, name } for a local file)
 *   out: { id, type: 'progress', fraction }     download is the first half, parsing the second
 *        { id, type: 'done', cloud }            arrays transferred, not copied
 *        { id, type: 'error', message }         one line naming the file and the problem
 */
import { parsePly, PlyError } from './ply';

interface Request { id: number; url?: string; buffer?: ArrayBuffer; name: string }

const post = (msg: unknown, transfer: Transferable[] = []) =>
  (self as unknown as Worker).postMessage(msg, transfer);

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
    post({ id, type: 'progress', fraction: 0.5 * (got / total) });
  }
  return out.buffer.slice(0, got);
}

self.onmessage = async (ev: MessageEvent<Request>) => {
  const { id, url, name } = ev.data;
  try {
    const buffer = ev.data.buffer ?? (await download(id, url as string, name));
    let last = 0;
    const cloud = parsePly(buffer, name, (f) => {
      if (f - last >= 0.02) { last = f; post({ id, type: 'progress', fraction: 0.5 + 0.5 * f }); }
    });
    const transfer: Transferable[] = [cloud.positions.buffer, cloud.colors.buffer];
    if (cloud.normals) transfer.push(cloud.normals.buffer);
    post({ id, type: 'done', cloud }, transfer);
  } catch (err) {
    const message = err instanceof PlyError ? err.message : `${name}: ${(err as Error).message || String(err)}`;
    post({ id, type: 'error', message });
  }
};
