"""Test vectors of contracts 1-3: estimated normals, point spacing and point curvature.

``pointlift.vectors`` puts ``normals_vectors()`` under "normals", ``spacing_vectors()``
under "spacing" and ``curvature_vectors()`` under "curvature" in vectors.json; the web
mirrors (``web/src/io/normals.ts``, ``web/src/splat/spacing.ts``,
``web/src/splat/curvature.ts``) are tested against them.
Positions are float32 values (what a reader hands over), jittered so that no
point has two neighbours at the same distance (ties may be broken differently).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .assets.normals import estimate_normals
from .splat.curvature import point_curvature
from .splat.params import SplatParams
from .splat.spacing import cloud_spacing, density_scale


def _f32(a: ArrayLike) -> np.ndarray:
    return np.asarray(a, dtype=np.float32).astype(np.float64)


def _sphere(rng: np.random.Generator, n: int, radius: float, centre: ArrayLike) -> np.ndarray:
    d = rng.normal(size=(n, 3))
    return _f32(np.asarray(centre) + radius * d / np.linalg.norm(d, axis=1, keepdims=True))


def _person_patch(rng: np.random.Generator) -> np.ndarray:
    """A torso-like vertical cylinder and two sparse legs below it (90 points each, 4 cm
    apart): the legs' neighbourhoods reach across the gap, so propagation may join and
    flip them as one; the torso comes out right either way."""

    def cylinder(n: int, radius: float, x: float, z: float, y0: float, y1: float) -> np.ndarray:
        t = rng.uniform(0, 2 * np.pi, n)
        return np.stack([x + radius * np.cos(t), rng.uniform(y0, y1, n), z + radius * np.sin(t)], axis=1)

    pts = np.concatenate(
        [
            cylinder(220, 0.16, 0.0, 0.0, 0.9, 1.5),
            cylinder(90, 0.07, -0.09, 0.0, 0.05, 0.85),
            cylinder(90, 0.07, 0.09, 0.0, 0.05, 0.85),
        ]
    )
    return _f32(pts + rng.normal(scale=0.0005, size=pts.shape))


def _two_legs(rng: np.random.Generator) -> np.ndarray:
    """Two parallel vertical cylinders either side of the vertical axis, 6 cm apart: the
    axis rule turns their inner sides (which face the axis) inwards, propagation along
    each cylinder gets them right (each is its own part of the neighbour graph)."""
    parts = []
    for x in (-0.08, 0.08):
        t = rng.uniform(0, 2 * np.pi, 300)
        parts.append(np.stack([x + 0.05 * np.cos(t), rng.uniform(0.3, 0.5, 300), 0.05 * np.sin(t)], axis=1))
    pts = np.concatenate(parts)
    return _f32(pts + rng.normal(scale=0.0005, size=pts.shape))


def _sensor_patch(rng: np.random.Generator) -> tuple[np.ndarray, list[float]]:
    """A gently curved surface seen by a sensor 2 m in front of it (Y up, world frame)."""
    x, y = rng.uniform(-0.3, 0.3, 300), rng.uniform(0.6, 1.4, 300)
    z = 0.15 * np.cos(3 * x) + 0.05 * np.sin(2 * y)
    return _f32(np.stack([x, y, z], axis=1)), [0.1, 1.2, 2.0]


def normals_vectors() -> list[dict]:
    rng = np.random.default_rng(11)
    sensor, viewpoint = _sensor_patch(rng)
    cases = [
        ("sphere", _sphere(rng, 300, 0.25, (0.0, 1.0, 0.0)), None),
        ("person_patch", _person_patch(rng), None),
        ("sensor_patch", sensor, viewpoint),
        ("sphere_viewpoint_inside", _sphere(rng, 200, 0.3, (0.2, 0.9, -0.1)), [0.2, 0.9, -0.1]),
        ("fewer_than_k", _f32(rng.uniform(-0.1, 0.1, (12, 3)) * [1, 1, 0.01]), None),
        ("two_legs", _two_legs(rng), None),
    ]
    out = []
    for name, pos, vp in cases:
        n = estimate_normals(pos, vp)
        out.append(
            {
                "name": name,
                "positions": pos.tolist(),
                "viewpoint": vp,
                "k": 16,
                "normals": n.astype(np.float64).tolist(),
            }
        )
    return out


def spacing_vectors() -> list[dict]:
    rng = np.random.default_rng(12)
    default = SplatParams().spacing
    grid = np.stack(np.meshgrid(np.arange(20), np.arange(15), [0], indexing="ij"), -1).reshape(-1, 3) * 0.01
    cases = [
        ("sphere_500", _sphere(rng, 500, 0.3, (0.0, 1.0, 0.0)), default),
        ("jittered_grid", _f32(grid + rng.normal(scale=0.001, size=grid.shape)), default),
        # more points than probes: probes at floor(i * N / 4096)
        ("probes_5000", _f32(rng.uniform([-0.2, 0.0, -0.1], [0.2, 1.7, 0.1], (5000, 3))), default),
        # an odd probe count (9): the median is the middle value
        ("nine_points", _f32(rng.uniform(0, 0.1, (9, 3))), 0.01),
        ("eight_points", _f32(rng.uniform(0, 0.1, (8, 3))), default),  # fewer than 9: spacing 0
        ("scaling_off", _sphere(rng, 200, 0.5, (0.0, 0.0, 0.0)), 0.0),
    ]
    out = []
    for name, pos, ref in cases:
        s = cloud_spacing(pos)
        out.append(
            {
                "name": name,
                "positions": pos.tolist(),
                "spacing": s,
                "params_spacing": ref,
                "density_scale": density_scale(SplatParams(spacing=ref), s),
            }
        )
    return out


def curvature_vectors() -> list[dict]:
    """Clouds with normals and each point's curvature (``splat.curvature.point_curvature``)."""
    rng = np.random.default_rng(13)
    sphere = _sphere(rng, 300, 0.05, (0.0, 1.0, 0.0))
    legs = _two_legs(rng)
    axis = np.array([[-0.08, 0.0, 0.0], [0.08, 0.0, 0.0]])[(legs[:, 0] > 0).astype(int)]
    radial = (legs - axis) * [1, 0, 1]
    plane = _f32(np.c_[rng.uniform(-0.2, 0.2, (200, 2)), rng.normal(scale=1e-4, size=200)])
    tilted = rng.normal(size=(200, 3)) * 0.05 + [0, 0, 1]
    with_nan = sphere[:40].copy()
    with_nan[3] = np.nan
    cases = [
        ("sphere_5cm", sphere, sphere - [0.0, 1.0, 0.0]),  # 20 / m everywhere
        ("two_legs", legs, radial),  # convex cylinders of 5 cm: 20 / m towards the rim, 0 along the axis
        ("plane", plane, np.tile([0.0, 0.0, 1.0], (200, 1))),
        ("plane_noisy_normals", plane, tilted),  # concave pairs clip to 0, convex ones do not
        ("sphere_inward", sphere, [0.0, 1.0, 0.0] - sphere),  # concave everywhere: 0
        ("non_finite_point", with_nan, with_nan - [0.0, 1.0, 0.0]),
        ("eight_points", sphere[:8], sphere[:8] - [0.0, 1.0, 0.0]),  # fewer than 9: 0
    ]
    out = []
    for name, pos, normals in cases:
        n = np.asarray(normals, np.float64)
        n = _f32(n / np.linalg.norm(n, axis=1, keepdims=True))
        out.append(
            {
                "name": name,
                "positions": [[None if not np.isfinite(v) else v for v in row] for row in pos.tolist()],
                "normals": [[None if not np.isfinite(v) else v for v in row] for row in n.tolist()],
                "curvature": point_curvature(pos, n).astype(np.float64).tolist(),
            }
        )
    return out


def footprint_vectors() -> dict:
    """Footprint colours (assets.sample: mip_chain, sample_texture with a level, texture_lod) on a
    7 x 5 texture (odd edges wrap), at UVs in the web's glTF convention (v from the top: Python's
    1 - v) and levels from below 0 to past the chain's end, and levels of triangles."""
    from .assets.sample import sample_texture, texture_lod
    from .assets.types import MeshPart

    rng = np.random.default_rng(11)
    texture = rng.integers(0, 256, (5, 7, 4), dtype=np.uint8)
    uv = np.c_[rng.uniform(-1.5, 2.5, 24), rng.uniform(-1.5, 2.5, 24)].astype(np.float32).astype(np.float64)
    lod = np.r_[-1.0, 0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 2.7, 3.0, 9.0, rng.uniform(0, 3.2, 14)]
    rgb, alpha = sample_texture(texture, np.c_[uv[:, 0], 1.0 - uv[:, 1]], lod=lod)
    corners_uv = np.array([[0, 0], [0.25, 0], [0, 0.5], [0.25, 0.25]], np.float32)
    part = MeshPart(
        positions=np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.2, 0.05], [0.3, 0.3, 0.3]], np.float32),
        faces=np.array([[0, 1, 2], [1, 3, 2], [0, 1, 3]], np.int32),
        uvs=corners_uv,
        texture=np.zeros((256, 512, 4), np.uint8),
    )
    footprint = 0.013
    return {
        "texture": {"w": 7, "h": 5, "rgba": texture.reshape(-1).tolist()},
        "uv": uv.tolist(),
        "lod": lod.tolist(),
        "rgba": np.c_[rgb, alpha].astype(np.float64).tolist(),
        "triangles": {
            "positions": part.positions.astype(np.float64).tolist(),
            "uvs": corners_uv.astype(np.float64).tolist(),
            "faces": part.faces.tolist(),
            "w": 512,
            "h": 256,
            "footprint": footprint,
            "lod": texture_lod(part, part.faces, footprint).tolist(),
        },
    }
