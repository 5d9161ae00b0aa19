/**
 * PCD reader (PCL's point cloud format), the same rules as src/pointlift/assets/pcd.py
 * (spec §5): VERSION 0.6 / 0.7 (or none), DATA ascii | binary | binary_compressed (LZF of
 * the fields stored field-major), FIELDS / SIZE / TYPE / COUNT, WIDTH / HEIGHT / POINTS,
 * VIEWPOINT. Keeps x y z, normal_x/y/z and rgb / rgba (packed 0x00RRGGBB / 0xAARRGGBB in
 * float32 bits or uint32); other fields and COUNT > 1 fields are skipped; points with a
 * non-finite coordinate (as float32) are dropped (an organised cloud's holes). An organised cloud
 * (HEIGHT > 1) or a `# ... optical ...` comment marks a depth-sensor capture (frame
 * "optical"). Sizes are checked against the bytes present before anything is allocated;
 * every problem is a PcdError "NAME: problem".
 */
import type { CloudData } from './cloud';
import { lzfDecompress } from './lzf';

export class PcdError extends Error {}

interface Field {
  name: string;
  size: number;
  type: string;
  count: number;
  offset: number;
}

const VALID: Record<string, number[]> = { I: [1, 2, 4, 8], U: [1, 2, 4, 8], F: [4, 8] };

export function isPcd(bytes: Uint8Array): boolean {
  const head = new TextDecoder('latin1').decode(bytes.subarray(0, 256));
  return /^(#[^\n]*\n|\s*\n)*(VERSION|FIELDS)\s/.test(head);
}

function readValue(view: DataView, off: number, f: Field): number {
  switch (f.type + f.size) {
    case 'F4':
      return view.getFloat32(off, true);
    case 'F8':
      return view.getFloat64(off, true);
    case 'I1':
      return view.getInt8(off);
    case 'U1':
      return view.getUint8(off);
    case 'I2':
      return view.getInt16(off, true);
    case 'U2':
      return view.getUint16(off, true);
    case 'I4':
      return view.getInt32(off, true);
    case 'U4':
      return view.getUint32(off, true);
    case 'I8':
      return Number(view.getBigInt64(off, true));
    default:
      return Number(view.getBigUint64(off, true));
  }
}

/** Parse a whole PCD file into a CloudData (throws PcdError). */
export function parsePcd(buffer: ArrayBuffer, name = 'cloud.pcd', onProgress?: (f: number) => void): CloudData {
  const fail = (problem: string) => new PcdError(`${name}: ${problem}`);
  const bytes = new Uint8Array(buffer);
  const h: Record<string, string[]> = {};
  let optical = false;
  let pos = 0,
    lineNo = 0,
    data = '';
  const latin1 = new TextDecoder('latin1');
  while (!data) {
    if (pos >= bytes.length || pos > 1 << 20) throw fail('PCD header has no DATA line');
    let end = bytes.indexOf(10, pos);
    if (end < 0) end = bytes.length;
    const line = latin1.decode(bytes.subarray(pos, end)).trim();
    pos = end + 1;
    lineNo++;
    if (!line) continue;
    if (line.startsWith('#')) {
      if (/optical/i.test(line)) optical = true;
      continue;
    }
    const w = line.split(/\s+/);
    const key = w[0].toUpperCase();
    if (
      ![
        'VERSION',
        'FIELDS',
        'COLUMNS',
        'SIZE',
        'TYPE',
        'COUNT',
        'WIDTH',
        'HEIGHT',
        'VIEWPOINT',
        'POINTS',
        'DATA',
      ].includes(key)
    ) {
      throw fail(
        lineNo === 1
          ? `not a PCD file (starts with ${JSON.stringify(line.slice(0, 16))})`
          : `bad PCD header line ${lineNo}: '${line}'`,
      );
    }
    h[key === 'COLUMNS' ? 'FIELDS' : key] = w.slice(1);
    if (key === 'DATA') data = (w[1] ?? '').toLowerCase() || '?';
  }
  if (!['ascii', 'binary', 'binary_compressed'].includes(data)) throw fail(`unknown PCD DATA '${h.DATA.join(' ')}'`);
  if (h.VERSION && !['0.6', '.6', '0.7', '.7'].includes(h.VERSION[0]))
    throw fail(`unsupported PCD VERSION ${h.VERSION[0]}`);
  const names = h.FIELDS;
  if (!names?.length) throw fail('PCD header has no FIELDS line');
  const num = (key: string, dflt?: number): number => {
    if (!h[key]) {
      if (dflt === undefined) throw fail(`PCD header has no ${key} line`);
      return dflt;
    }
    const v = Number(h[key][0]);
    if (!Number.isInteger(v) || v < 0) throw fail(`bad PCD ${key} '${h[key].join(' ')}'`);
    return v;
  };
  const list = (key: string, dflt?: string): string[] => {
    const v = h[key] ?? (dflt !== undefined ? names.map(() => dflt) : undefined);
    if (!v) throw fail(`PCD header has no ${key} line`);
    if (v.length !== names.length) throw fail(`PCD ${key} has ${v.length} entries for ${names.length} FIELDS`);
    return v;
  };
  const sizes = list('SIZE'),
    types = list('TYPE'),
    counts = list('COUNT', '1');
  let offset = 0;
  const fields: Field[] = names.map((fname, i) => {
    const size = Number(sizes[i]),
      type = types[i].toUpperCase(),
      count = Number(counts[i]);
    if (!VALID[type]?.includes(size)) throw fail(`bad PCD field '${fname}': TYPE ${types[i]} SIZE ${sizes[i]}`);
    if (!Number.isInteger(count) || count < 1) throw fail(`bad PCD COUNT '${counts[i]}' for field '${fname}'`);
    const f = { name: fname, size, type, count, offset };
    offset += size * count;
    return f;
  });
  const pointStep = offset;
  const width = num('WIDTH');
  const height = num('HEIGHT', 1);
  const points = num('POINTS', width * height);
  if (width * height !== points) throw fail(`PCD POINTS ${points} is not WIDTH x HEIGHT = ${width} x ${height}`);
  const find = (n: string) => fields.find((f) => f.name === n);
  const xyz = ['x', 'y', 'z'].map(find);
  if (xyz.some((f) => !f)) throw fail('PCD has no x, y, z fields');
  if (points === 0) throw fail('PCD has no points');
  const nrmF = ['normal_x', 'normal_y', 'normal_z'].map(find);
  const nrm = nrmF.every(Boolean) ? (nrmF as Field[]) : null;
  const rgbF = find('rgb') ?? find('rgba');
  for (const f of [...xyz, ...nrmF, rgbF]) {
    if (f && f.count !== 1) throw fail(`PCD field '${f.name}' has COUNT ${f.count} (must be 1)`);
  }
  // finite as float32 too: the viewpoint is turned with the points, in their precision
  const vp = h.VIEWPOINT?.map(Number);
  if (vp && (vp.length !== 7 || vp.some((v) => !Number.isFinite(Math.fround(v)))))
    throw fail(`bad PCD VIEWPOINT '${h.VIEWPOINT.join(' ')}'`);

  // value j (0, 1, 2 of x y z / normals; 0 of rgb) of point i, from whichever layout holds the body
  let get: (i: number, f: Field) => number;
  let rgbBits: (i: number) => number;
  const body = bytes.subarray(pos);
  if (data === 'ascii') {
    const values = fields.reduce((s, f) => s + f.count, 0);
    if (body.length < points * 2 * values - 1) {
      throw fail(
        `truncated ascii body: ${points} points of ${values} values need at least ${points * 2 * values - 1} bytes, ${body.length} left`,
      );
    }
    const table = new Float64Array(points * values);
    const bits = rgbF ? new Uint32Array(points) : null;
    const col = (f: Field) => fields.slice(0, fields.indexOf(f)).reduce((s, g) => s + g.count, 0);
    const rgbCol = rgbF ? col(rgbF) : -1;
    const f32 = new Float32Array(1),
      u32 = new Uint32Array(f32.buffer);
    const text = latin1.decode(body);
    let p = 0;
    for (let i = 0; i < points; i++) {
      let line = '';
      while (!line && p < text.length) {
        let e = text.indexOf('\n', p);
        if (e < 0) e = text.length;
        line = text.slice(p, e).trim();
        p = e + 1;
      }
      if (!line) throw fail(`header says ${points} points, ascii body has only ${i} lines`);
      const words = line.split(/\s+/);
      if (words.length !== values) throw fail(`point line ${i + 1} has ${words.length} values, expected ${values}`);
      for (let j = 0; j < values; j++) {
        const v = Number(words[j]);
        if (Number.isNaN(v) && !/^[+-]?nan$/i.test(words[j])) {
          throw fail(`non-numeric value in point data ('${words[j]}', line ${i + 1})`);
        }
        table[i * values + j] = v;
      }
      if (bits) {
        // PCL writes float colours in ascii as their uint32 value; else it is the float's bits
        const v = table[i * values + rgbCol];
        if (!Number.isFinite(v)) bits[i] = 0;
        else if (rgbF?.type === 'F' && !(v >= 1 && v === Math.floor(v) && v < 2 ** 32)) {
          f32[0] = v;
          bits[i] = u32[0];
        } else bits[i] = Math.trunc(v) >>> 0;
      }
    }
    const cols = new Map(fields.map((f) => [f, col(f)]));
    get = (i, f) => table[i * values + (cols.get(f) as number)];
    rgbBits = (i) => (bits as Uint32Array)[i];
  } else {
    let raw: Uint8Array;
    let fieldMajor = false;
    const need = points * pointStep;
    if (data === 'binary') {
      if (body.length < need)
        throw fail(`truncated PCD binary body: ${points} points need ${need} bytes, ${body.length} present`);
      raw = body;
    } else {
      if (body.length < 8) throw fail('truncated PCD binary_compressed body (no size words)');
      const sv = new DataView(body.buffer, body.byteOffset, 8);
      const packed = sv.getUint32(0, true),
        unpacked = sv.getUint32(4, true);
      if (unpacked !== need)
        throw fail(`PCD compressed body says ${unpacked} bytes uncompressed, ${points} points need ${need}`);
      if (packed > body.length - 8)
        throw fail(`truncated PCD compressed body: ${packed} bytes announced, ${body.length - 8} present`);
      try {
        raw = lzfDecompress(body.subarray(8, 8 + packed), unpacked);
      } catch (err) {
        throw fail(`corrupt binary_compressed body (${(err as Error).message})`);
      }
      fieldMajor = true;
    }
    const view = new DataView(raw.buffer, raw.byteOffset, raw.byteLength);
    // field-major: field f's values for all points start at points * f.offset
    get = fieldMajor
      ? (i, f) => readValue(view, points * f.offset + i * f.size * f.count, f)
      : (i, f) => readValue(view, i * pointStep + f.offset, f);
    // float32 colours keep their bits (read as uint32: a NaN pattern would not survive a float read)
    const c = rgbF as Field;
    const at = fieldMajor ? (i: number) => points * c.offset + i * c.size : (i: number) => i * pointStep + c.offset;
    const f32 = new Float32Array(1),
      u32 = new Uint32Array(f32.buffer);
    rgbBits = !c
      ? () => 0
      : c.type + c.size === 'F4' || c.type + c.size === 'U4' || c.type + c.size === 'I4'
        ? (i) => view.getUint32(at(i), true)
        : c.type === 'F'
          ? (i) => {
              f32[0] = readValue(view, at(i), c);
              return u32[0];
            }
          : (i) => Math.trunc(readValue(view, at(i), c)) >>> 0;
  }

  // first pass: which points are finite (counted before the output arrays exist)
  const keep = new Uint8Array(points);
  let n = 0;
  for (let i = 0; i < points; i++) {
    // finite as float32 (what is kept): a double beyond its range is a hole too
    if ([0, 1, 2].every((k) => Number.isFinite(Math.fround(get(i, xyz[k] as Field))))) {
      keep[i] = 1;
      n++;
    }
  }
  if (n === 0) throw fail(`PCD has no finite points (all ${points} have NaN or Inf coordinates)`);
  const positions = new Float32Array(3 * n);
  const colors = new Float32Array(3 * n);
  let normals: Float32Array | null = nrm ? new Float32Array(3 * n) : null;
  const step = Math.max(1, Math.floor(points / 50));
  for (let i = 0, o = 0; i < points; i++) {
    if (onProgress && i % step === 0) onProgress(i / points);
    if (!keep[i]) continue;
    for (let k = 0; k < 3; k++) positions[3 * o + k] = get(i, xyz[k] as Field);
    if (normals && nrm) for (let k = 0; k < 3; k++) normals[3 * o + k] = get(i, nrm[k]);
    if (rgbF) {
      const v = rgbBits(i);
      colors[3 * o] = ((v >>> 16) & 255) / 255;
      colors[3 * o + 1] = ((v >>> 8) & 255) / 255;
      colors[3 * o + 2] = (v & 255) / 255;
    } else {
      colors[3 * o] = colors[3 * o + 1] = colors[3 * o + 2] = 0.5;
    }
    o++;
  }
  // a kept point without a finite normal: the file's normals are unusable, estimate them instead
  if (normals?.some((v) => !Number.isFinite(v))) normals = null;
  const organised = height > 1;
  const translation: [number, number, number] = vp ? [vp[0], vp[1], vp[2]] : [0, 0, 0];
  const given = organised || translation.some((v) => v !== 0);
  onProgress?.(1);
  return {
    count: n,
    positions,
    colors,
    normals,
    frame: organised || optical ? 'optical' : '',
    viewpoint: given ? translation : null,
  };
}
