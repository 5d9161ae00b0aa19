/**
 * SplatParams: TypeScript mirror of src/pointlift/splat/params.py (contract 1).
 *
 * Same fields, same defaults, same JSON; `splatSize` is the same reference law.
 * The unit tests hold both against the Python side's test vectors, so a change
 * to one half that the other lacks fails `npm test`.
 */

export type SizeLaw = 'inverse' | 'poly';
export type SplatShape = 'square' | 'disk';
export type SplatOrient = 'normal' | 'camera';

export interface SplatParams {
  /** Size law: `inverse` (size = lam/dist) or `poly` (clamped quadratic). */
  law: SizeLaw;
  /** `inverse` law numerator (metres x metres). */
  lam: number;
  /** `poly`: lower clamp of the distance (m). */
  a: number;
  /** `poly`: upper clamp of the distance (m). */
  b: number;
  /** `poly`: constant term (m). */
  c: number;
  /** `poly`: linear term (m per m). */
  d: number;
  /** `poly`: quadratic term (m per m^2). */
  e: number;
  /** Global multiplier on the size (the live point-size control). */
  scale: number;
  /** `square` or `disk`. */
  shape: SplatShape;
  /** `normal`: face the point normal, back faces culled; `camera`: billboard. */
  orient: SplatOrient;
  /**
   * Bend each normal-facing splat over a sphere of its point's curvature (splat/curvature.ts),
   * so that it stays inside the silhouette of a limb; off: flat squares.
   */
  bend: boolean;
  /**
   * Vertices per side of a bent splat, its cost on a GPU: 4 (18 triangles), 3 (8) or 2 (the
   * square's own 2, its corners bent in: as cheap as flat). bench/patch.py scores each.
   */
  patch: number;
  /**
   * Depth slope of a splat: each fragment lies `dome` x its distance from the point further from
   * the eye, so overlapping splats of one surface share their pixels by the nearest point (a
   * Voronoi cell); 0: flat squares' depth (bench/dome.py).
   */
  dome: number;
  /** Blinn-Phong with a directional light. */
  lighting: boolean;
  /** Direction towards the light, world space. */
  light_dir: [number, number, number];
  ambient: number;
  specular: number;
  shininess: number;
  /** RGB in [0, 1] behind the person. */
  background: [number, number, number];
  /**
   * Point spacing (m, splat/spacing.ts cloudSpacing) of the clouds the law was fitted or
   * trained for; a cloud of spacing s draws at size x s / spacing (0: no density scaling).
   */
  spacing: number;
}

/** Median spacing of 100 k surface samples of the training people (DEFAULT_SPACING in params.py). */
export const DEFAULT_SPACING = 0.0056;

/** The smallest and the largest SplatParams.patch (PATCHES in params.py). */
export const PATCHES = [2, 8] as const;

export function defaultSplatParams(): SplatParams {
  return {
    law: 'poly',
    lam: 0.015,
    a: 0.5,
    b: 8.0,
    c: 0.014,
    d: 0.0003,
    e: 0.0,
    scale: 1.0,
    shape: 'square',
    orient: 'normal',
    bend: true,
    patch: 4,
    dome: 0.5,
    lighting: false,
    light_dir: [0.3, 0.8, 0.5],
    ambient: 0.35,
    specular: 0.15,
    shininess: 32.0,
    background: [1.0, 1.0, 1.0],
    spacing: DEFAULT_SPACING,
  };
}

const FIELDS = Object.keys(defaultSplatParams()) as (keyof SplatParams)[];

/** Validate like SplatParams.__post_init__ / from_dict; throws Error with a one-line message. */
export function parseSplatParams(data: unknown): SplatParams {
  if (typeof data !== 'object' || data === null || Array.isArray(data)) {
    throw new Error('SplatParams must be a JSON object');
  }
  const unknown = Object.keys(data)
    .filter((k) => !FIELDS.includes(k as keyof SplatParams))
    .sort();
  if (unknown.length) throw new Error(`unknown SplatParams field(s): ${unknown.join(', ')}`);
  const p = { ...defaultSplatParams(), ...(data as Partial<SplatParams>) };
  validate(p);
  return p;
}

export function validate(p: SplatParams): void {
  if (p.law !== 'inverse' && p.law !== 'poly') throw new Error(`unknown size law '${p.law}'`);
  if (p.shape !== 'square' && p.shape !== 'disk') throw new Error(`unknown splat shape '${p.shape}'`);
  if (p.orient !== 'normal' && p.orient !== 'camera') throw new Error(`unknown orient '${p.orient}'`);
  for (const k of ['bend', 'lighting'] as const) {
    if (typeof p[k] !== 'boolean') throw new Error(`${k} must be true or false, got ${JSON.stringify(p[k])}`);
  }
  if (!Number.isInteger(p.patch) || p.patch < PATCHES[0] || p.patch > PATCHES[1]) {
    throw new Error(`patch must be a whole number from ${PATCHES[0]} to ${PATCHES[1]}, got ${JSON.stringify(p.patch)}`);
  }
  if (p.law === 'poly' && !(p.a > 0 && p.a <= p.b)) {
    throw new Error(`poly law needs 0 < a <= b, got a=${p.a}, b=${p.b}`);
  }
  for (const k of ['lam', 'a', 'b', 'c', 'd', 'e', 'scale', 'ambient', 'specular', 'shininess'] as const) {
    if (typeof p[k] !== 'number' || !Number.isFinite(p[k])) throw new Error(`SplatParams.${k} must be a number`);
  }
  if (typeof p.spacing !== 'number' || !Number.isFinite(p.spacing) || p.spacing < 0) {
    throw new Error(`spacing must be a finite number >= 0 (metres), got ${p.spacing}`);
  }
  if (typeof p.dome !== 'number' || !Number.isFinite(p.dome) || p.dome < 0) {
    throw new Error(`dome must be a finite number >= 0, got ${JSON.stringify(p.dome)}`);
  }
}

/** World-space splat edge length (m) at camera distance `dist` (m): the reference law. */
export function splatSize(p: SplatParams, dist: number): number {
  let size: number;
  if (p.law === 'inverse') {
    size = p.lam / Math.max(dist, 1e-6);
  } else {
    const x = Math.min(Math.max(dist, p.a), p.b);
    size = p.c + p.d * x + p.e * x * x;
  }
  return size * p.scale;
}

/**
 * The splat's edge in pixels for a person `dist` m from the eye, drawn at the splat pass's
 * `density` scale (spacing.ts densityScale), with a focal length of `focalPx` (splat.fill.edge_px).
 */
export function edgePx(p: SplatParams, dist: number, density: number, focalPx: number): number {
  return (focalPx * splatSize(p, dist) * density) / dist;
}

/** The hole fill's closing half-width in pixels: `close` x the splat edge, rounded half up, at least 1 (splat.fill.fill_radius). */
export function fillRadius(close: number, edge: number): number {
  return Math.max(1, Math.floor(close * edge + 0.5));
}
