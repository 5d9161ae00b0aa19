"""Surface sampling of meshes and random subsampling of clouds (seeded).

``sample_surface`` draws triangles with probability proportional to their area
(over all parts), a uniform barycentric point inside each, and gives it:
- colour: bilinear texture lookup at the interpolated UV (texels wrap, texel
  centres at half-integers) x the part's base colour (x vertex colours);
  vertex colours or the base colour when there is no texture. With a
  ``footprint`` (the sparse-input rule gives each sample its share of the
  surface, ``footprint_of``) the lookup is trilinear in the texture's box-filtered
  mip chain at the level of a square of that edge on the sample's triangle: the
  colour a sensor pixel of that size integrates. Point samples of a texture
  alias (a striped shirt at 10 k points turns into random blocks, bench/limit.py),
  and no network can undo that;
- alpha test: samples on alpha-tested parts (hair, brows, lashes) whose alpha is
  below the cutoff are rejected and redrawn, so exactly ``n`` points come back
  and cards do not turn into dark bands; colours there are filtered with
  premultiplied alpha so transparent texels do not bleed in; the test reads the
  point's own alpha (level 0), so a footprint changes colours, never positions;
- normal: the face normal, flipped to agree with the interpolated vertex normal
  when the part has vertex normals;
- skin: the barycentric blend of the three vertices' joint weights (top 4,
  renormalised) and the point's bind-space position, so
  ``pose_points`` can re-pose the very same points at any animation time.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable

import numpy as np

from ..errors import fail
from .types import Mesh, MeshPart, PointCloud, SkinBinding

MAX_ROUNDS = 64  # alpha-test redraw rounds before a mesh counts as fully transparent
DEFAULT_MESH_POINTS = 100_000
"""Sparse input of a mesh: this many area-weighted surface samples unless told otherwise."""
DEFAULT_CLOUD_FRACTION = 0.1
"""Sparse input of a point cloud: this fraction of its points unless told otherwise."""
# skin of samples: joints, weights, rest positions and rest normals (None without rest positions)
_SampleSkin = tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]


def footprint_of(mesh: Mesh, points: int) -> float:
    """The edge (m) of the square of surface each of ``points`` samples of ``mesh`` stands for:
    sqrt(area / points), the sample spacing."""
    return math.sqrt(surface_area(mesh) / max(int(points), 1))


def sparse_input(
    dense: Mesh | PointCloud,
    points: int | None = None,
    fraction: float | None = None,
    seed: int = 0,
    colors_for: int | None = None,
    colors: str = "footprint",
) -> PointCloud:
    """The sparse-input rule (``generate``, ``sample`` and ``fit-size`` all follow it).

    A mesh gives ``points`` surface samples (``sample_surface``; default ``DEFAULT_MESH_POINTS``,
    or ``fraction`` x its vertex count), each coloured over its share of the surface
    (``footprint_of``; of a cloud of ``colors_for`` points when given: the colours of a prefix of
    that many, as ``generate``'s varied views draw them; ``colors="point"``: the texel at the
    point, which aliases); a cloud gives a seeded subset
    (``subsample``) of ``points`` of its points (at most all) or of ``fraction`` of them (default
    ``DEFAULT_CLOUD_FRACTION``), colours as they are (a sensor's pixel has already integrated its own).
    """
    if points is not None and fraction is not None:
        raise ValueError("give points or fraction, not both")
    if isinstance(dense, Mesh):
        if points is None:
            points = DEFAULT_MESH_POINTS if fraction is None else max(1, round(fraction * dense.vertex_count))
        footprint = footprint_of(dense, colors_for or points) if colors == "footprint" else 0.0
        return sample_surface(dense, points, seed=seed, footprint=footprint)
    if points is not None:
        return subsample(dense, n=points, seed=seed)
    return subsample(dense, fraction=DEFAULT_CLOUD_FRACTION if fraction is None else fraction, seed=seed)


def _texels(texture: np.ndarray, premultiplied: bool) -> np.ndarray:
    """float32 RGBA in [0, 1] (k/255 exactly rounded), RGB x alpha when ``premultiplied``."""
    t = texture.astype(np.float32) / np.float32(255)
    if premultiplied:
        t[..., :3] *= t[..., 3:4]
    return t


def _halve(level: np.ndarray) -> np.ndarray:
    """The next mip level: 2 x 2 box averages; an odd edge wraps (GL_REPEAT), so the last
    texel of a row pairs with its first."""
    h, w = level.shape[:2]
    if h > 1:
        level = np.concatenate([level, level[:1]]) if h % 2 else level
        level = (level[0::2] + level[1::2]) * np.float32(0.5)
    if w > 1:
        level = np.concatenate([level, level[:, :1]], 1) if w % 2 else level
        level = (level[:, 0::2] + level[:, 1::2]) * np.float32(0.5)
    return level


_CHAINS: dict[tuple[int, bool], tuple[weakref.ref, list[np.ndarray]]] = {}
_KEEP_CHAINS = 16  # one person's textures (7 on a MakeHuman person), ~21 MB each at 1024²


def mip_chain(texture: np.ndarray, premultiplied: bool = False) -> list[np.ndarray]:
    """The box-filtered mip chain of a uint8 RGBA texture, float32 levels down to 1 x 1 (level k
    averages 2^k x 2^k texels). Kept while the texture lives: a mesh's textures serve many samplings."""
    key = (id(texture), premultiplied)
    hit = _CHAINS.get(key)
    if hit is not None and hit[0]() is texture:
        return hit[1]
    chain = [_texels(texture, premultiplied)]
    while max(chain[-1].shape[:2]) > 1:
        chain.append(_halve(chain[-1]))
    for k in [k for k, (ref, _) in _CHAINS.items() if ref() is None]:
        del _CHAINS[k]
    while len(_CHAINS) >= _KEEP_CHAINS:  # a generate run holds every person's textures: keep a few chains only
        del _CHAINS[next(iter(_CHAINS))]
    _CHAINS[key] = (weakref.ref(texture), chain)
    return chain


def _bilinear(
    texels: np.ndarray, uv: np.ndarray, fetch: Callable[[tuple[np.ndarray, np.ndarray]], np.ndarray]
) -> np.ndarray:
    """Bilinear lookup at UV of an (H, W, 4) image whose texels ``fetch((rows, cols))`` gives as float RGBA."""
    h, w = texels.shape[:2]
    x = uv[:, 0].astype(np.float64) * w - 0.5
    y = (1.0 - uv[:, 1].astype(np.float64)) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0).astype(np.float32)[:, None], (y - y0).astype(np.float32)[:, None]
    # wrap before the integer cast: a UV of 1e23 is finite but beyond int64 once scaled
    x0, y0 = np.mod(x0, w).astype(np.int64), np.mod(y0, h).astype(np.int64)
    x1, y1 = (x0 + 1) % w, (y0 + 1) % h
    c00, c01, c10, c11 = fetch((y0, x0)), fetch((y0, x1)), fetch((y1, x0)), fetch((y1, x1))
    top = c00 + (c01 - c00) * fx
    bottom = c10 + (c11 - c10) * fx
    return top + (bottom - top) * fy


def sample_texture(
    texture: np.ndarray, uv: np.ndarray, premultiplied: bool = False, lod: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear RGBA lookup -> (rgb float32 (M, 3) in [0, 1], alpha float32 (M,)); with ``lod``
    (M,) trilinear in the ``mip_chain`` at those levels (clamped to the chain; 0: the texels).

    UV (0, 0) is the bottom-left of the image; texels wrap (GL_REPEAT). Blends are
    written as ``a + (b - a) * f`` so equal neighbours give exactly their value.
    """
    if lod is None or not np.any(lod > 0):
        # level 0 converts only the four texels each sample reads, not the whole texture
        c = _bilinear(texture, uv, lambda at: _texels(texture[at], premultiplied))
    else:
        chain = mip_chain(texture, premultiplied)
        lod = np.clip(np.nan_to_num(np.asarray(lod, np.float64), nan=0.0), 0.0, len(chain) - 1)
        lo = np.floor(lod).astype(np.int64)
        f = (lod - lo).astype(np.float32)[:, None]
        c = np.empty((len(uv), 4), np.float32)
        for k in np.unique(lo):
            sel = lo == k
            near, far = chain[k], chain[min(k + 1, len(chain) - 1)]
            c0 = _bilinear(near, uv[sel], near.__getitem__)
            c1 = _bilinear(far, uv[sel], far.__getitem__)
            c[sel] = c0 + (c1 - c0) * f[sel]
    alpha = c[:, 3]
    rgb = c[:, :3]
    if premultiplied:
        rgb = np.where(alpha[:, None] > 1e-6, rgb / np.maximum(alpha, 1e-6)[:, None], 0.0)
    return np.clip(rgb, 0, 1).astype(np.float32), alpha.astype(np.float32)


def texture_lod(part: MeshPart, corners: np.ndarray, footprint: float) -> np.ndarray:
    """The mip level of a square of ``footprint`` m on each triangle (``corners``: (M, 3) vertex
    ids) of a textured part: log2 of its edge in texels, sqrt(UV area x texels / surface area)."""
    assert part.texture is not None and part.uvs is not None
    h, w = part.texture.shape[:2]
    v = part.positions[corners].astype(np.float64)
    t = part.uvs[corners].astype(np.float64)
    area = np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    uv_area = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    texels_per_m = np.sqrt(uv_area * (w * h) / np.maximum(area, 1e-300))
    with np.errstate(divide="ignore"):
        return np.log2(footprint * texels_per_m)  # -inf (no UV extent) clamps to level 0


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(length > 0, length, 1.0)


def _blend_skin(skin: SkinBinding, tri: np.ndarray, bary: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric blend of per-vertex weights -> top-4 joints and weights, renormalised."""
    joints = skin.joints[tri].reshape(len(tri), -1).astype(np.int64)  # (M, 12)
    weights = (skin.weights[tri] * bary[:, :, None]).reshape(len(tri), -1)  # (M, 12)
    order = np.argsort(joints, axis=1, kind="stable")
    joints = np.take_along_axis(joints, order, 1)
    weights = np.take_along_axis(weights, order, 1).astype(np.float64)
    # sum the weights of repeated joints into the last entry of each run
    for k in range(1, joints.shape[1]):
        same = joints[:, k] == joints[:, k - 1]
        weights[same, k] += weights[same, k - 1]
        weights[same, k - 1] = 0.0
    top = np.argsort(-weights, axis=1, kind="stable")[:, :4]
    j4 = np.take_along_axis(joints, top, 1)
    w4 = np.take_along_axis(weights, top, 1)
    total = w4.sum(1, keepdims=True)
    w4 = np.where(total > 0, w4 / np.where(total > 0, total, 1), np.array([1.0, 0, 0, 0]))
    return j4.astype(np.uint16), w4.astype(np.float32)


def _attributes(
    part: MeshPart, tri: np.ndarray, bary: np.ndarray, footprint: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, _SampleSkin | None]:
    """Positions, normals, colours, alpha (and skin) of samples on one part's faces."""
    corners = part.faces[tri]  # (M, 3) vertex ids
    v = part.positions[corners].astype(np.float64)  # (M, 3, 3)
    pos = np.einsum("mk,mkd->md", bary, v)
    normal = _unit(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]))
    if part.normals is not None:
        vn = np.einsum("mk,mkd->md", bary, part.normals[corners].astype(np.float64))
        flip = (normal * vn).sum(1) < 0
        normal[flip] *= -1
    m = len(tri)
    alpha = np.full(m, float(part.base_color[3]), np.float32)
    if part.texture is not None and part.uvs is not None:
        uv = np.einsum("mk,mkd->md", bary, part.uvs[corners].astype(np.float64))
        premultiplied = part.alpha_cutoff is not None
        lod = texture_lod(part, corners, footprint) if footprint > 0 else None
        rgb, a = sample_texture(part.texture, uv, premultiplied, lod)
        if lod is not None and premultiplied:  # the alpha test reads the point's own texel
            a = sample_texture(part.texture, uv, premultiplied)[1]
        rgb = rgb * part.base_color[:3]
        alpha = alpha * a
    else:
        rgb = np.broadcast_to(part.base_color[:3], (m, 3)).astype(np.float32)
    if part.colors is not None:
        rgb = rgb * np.einsum("mk,mkd->md", bary, part.colors[corners].astype(np.float64))
    skin = None
    if part.skin is not None:
        j4, w4 = _blend_skin(part.skin, corners, bary)
        rest_p = rest_n = None
        if part.skin.rest_positions is not None:
            rv = part.skin.rest_positions[corners].astype(np.float64)
            rest_p = np.einsum("mk,mkd->md", bary, rv)
            rest_n = _unit(np.cross(rv[:, 1] - rv[:, 0], rv[:, 2] - rv[:, 0]))
            if part.skin.rest_normals is not None:
                rvn = np.einsum("mk,mkd->md", bary, part.skin.rest_normals[corners].astype(np.float64))
                rest_n[(rest_n * rvn).sum(1) < 0] *= -1
        skin = (j4, w4, rest_p, rest_n)
    return pos, normal, np.clip(rgb, 0, 1).astype(np.float32), alpha, skin


def triangle_areas(part: MeshPart) -> np.ndarray:
    """The area of each of ``part``'s triangles (m², float64)."""
    v = part.positions[part.faces].astype(np.float64)
    return 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)


def surface_area(mesh: Mesh) -> float:
    """The total area of ``mesh``'s triangles (m²)."""
    return float(sum(triangle_areas(p).sum() for p in mesh.parts))


def sample_surface(mesh: Mesh, n: int, seed: int = 0, footprint: float = 0.0) -> PointCloud:
    """``n`` area-weighted surface samples of ``mesh`` (see the module docstring), textures
    filtered over squares of ``footprint`` m (0: point samples; the positions do not depend on it)."""
    if n <= 0:
        raise fail(mesh.name or "mesh", f"number of points must be positive, not {n}")
    parts = [p for p in mesh.parts if len(p.faces)]
    if not parts:
        raise fail(mesh.name or "mesh", "mesh has no faces")
    areas: list[np.ndarray] = []
    owners: list[np.ndarray] = []
    for i, p in enumerate(parts):
        areas.append(triangle_areas(p))
        owners.append(np.full(len(p.faces), i))
    area = np.concatenate(areas)
    owner = np.concatenate(owners)
    first = np.cumsum([0] + [len(p.faces) for p in parts])
    total = area.sum()
    if not total > 0 or not np.isfinite(total):
        raise fail(mesh.name or "mesh", "mesh has no surface area")
    cdf = np.cumsum(area) / total
    skinned = all(p.skin is not None for p in parts)
    tested = any(p.alpha_cutoff is not None for p in parts)

    with_rest = skinned and all(p.skin is not None and p.skin.rest_positions is not None for p in parts)

    rng = np.random.default_rng(seed)
    chunks, have, accept_rate = [], 0, 1.0
    for _ in range(MAX_ROUNDS):
        need = n - have
        # alpha-tested meshes draw extra candidates, sized by the last round's acceptance
        m = need if not tested else int(need / max(accept_rate, 0.05) * 1.1) + 64
        face = np.minimum(np.searchsorted(cdf, rng.random(m), side="right"), len(area) - 1)
        r1, r2 = rng.random(m), rng.random(m)
        s = np.sqrt(r1)
        bary = np.stack([1 - s, s * (1 - r2), s * r2], 1)
        batch = _evaluate(parts, owner[face], face - first[owner[face]], bary, skinned, with_rest, footprint)
        got = len(batch["pos"])
        accept_rate = max(got / m, 1e-3)
        take = min(got, need)
        chunks.append({k: v[:take] for k, v in batch.items()})
        have += take
        if have >= n:
            break
    else:
        raise fail(mesh.name or "mesh", "alpha-tested surfaces are (almost) fully transparent")
    cat = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    skin = None
    if skinned:
        skin = SkinBinding(
            joints=cat["j"],
            weights=cat["w"],
            rest_positions=cat["rp"].astype(np.float32) if with_rest else None,
            rest_normals=cat["rn"].astype(np.float32) if with_rest else None,
        )
    return PointCloud(
        positions=cat["pos"].astype(np.float32),
        colors=cat["rgb"].astype(np.float32),
        normals=cat["nrm"].astype(np.float32),
        skin=skin,
    )


def _evaluate(
    parts: list[MeshPart],
    owner: np.ndarray,
    face: np.ndarray,
    bary: np.ndarray,
    skinned: bool,
    with_rest: bool,
    footprint: float = 0.0,
) -> dict[str, np.ndarray]:
    """Attributes of one round of candidates, alpha-rejected ones dropped, in draw order."""
    out: dict[str, list[np.ndarray]] = {
        k: [] for k in ("pos", "nrm", "rgb") + (("j", "w") if skinned else ()) + (("rp", "rn") if with_rest else ())
    }
    kept: list[np.ndarray] = []
    for i in np.unique(owner):
        sel = np.nonzero(owner == i)[0]
        part = parts[i]
        pos, nrm, rgb, alpha, skin = _attributes(part, face[sel], bary[sel], footprint)
        keep = np.ones(len(sel), bool) if part.alpha_cutoff is None else alpha >= part.alpha_cutoff
        kept.append(sel[keep])
        values = {"pos": pos, "nrm": nrm, "rgb": rgb}
        if skinned:
            assert skin is not None  # skinned: every part has a skin binding
            j4, w4, rest_p, rest_n = skin
            values.update(j=j4, w=w4)
            if with_rest:
                assert rest_p is not None and rest_n is not None  # with_rest: every part has rest positions
                values.update(rp=rest_p, rn=rest_n)
        for k in out:
            out[k].append(values[k][keep])
    # restore draw order so the result does not depend on how parts are grouped
    order = np.argsort(np.concatenate(kept), kind="stable")
    return {k: np.concatenate(v)[order] for k, v in out.items()}


def subsample(cloud: PointCloud, fraction: float | None = None, n: int | None = None, seed: int = 0) -> PointCloud:
    """A random subset of a cloud (without replacement, original order kept), seeded."""
    total = len(cloud)
    if (fraction is None) == (n is None):
        raise ValueError("give exactly one of fraction or n")
    if fraction is not None:
        if not 0 < fraction <= 1:
            raise fail("subsample", f"fraction must be in (0, 1], not {fraction}")
        k = max(1, int(round(total * fraction)))
    else:
        assert n is not None  # exactly one of fraction and n (checked above)
        if n <= 0:
            raise fail("subsample", f"number of points must be positive, not {n}")
        k = min(int(n), total)
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(total, size=k, replace=False))
    skin = None
    if cloud.skin is not None:
        s = cloud.skin
        skin = SkinBinding(
            s.joints[idx],
            s.weights[idx],
            None if s.rest_positions is None else s.rest_positions[idx],
            None if s.rest_normals is None else s.rest_normals[idx],
        )
    return PointCloud(
        positions=cloud.positions[idx],
        colors=cloud.colors[idx],
        normals=None if cloud.normals is None else cloud.normals[idx],
        skin=skin,
        frame=cloud.frame,
        viewpoint=cloud.viewpoint,
    )
