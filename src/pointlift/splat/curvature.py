"""Per-point curvature of a cloud, what ``shaders/splat.vert`` bends each splat by (contract 1).

A flat square of half-edge h tangent to a limb of radius R reaches sqrt(R^2 + h^2) - R past its
silhouette: at 10 k points and 1 m about 12 px for a finger and 5 for an arm, where the depth
test keeps it (bench/bent.py). Bent over a sphere of radius 1/k touching the surface, a splat
stays inside that sphere's silhouette, so k has to be the surface's curvature where it turns
fastest: the largest normal curvature towards the point's neighbours,
k_ij = (n_i - n_j) . (p_i - p_j) / |p_i - p_j|^2 (1/R on a sphere of radius R), over its
``NEIGHBOURS`` nearest, clipped below at 0 (a concave surface's flat squares poke into the body,
where the depth test hides them). A cloud without normals has none (camera-facing splats stay
flat). The web viewer mirrors it (``web/src/splat/curvature.ts``), held to the same numbers by
the "curvature" test vectors.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

NEIGHBOURS = 8
"""Curvature at a point: the largest towards this many nearest other points."""


def point_curvature(positions: ArrayLike, normals: ArrayLike | None) -> np.ndarray:
    """(N,) float32, 1/m: each point's largest convex normal curvature towards its 8 nearest
    other points; 0 without normals, for fewer than 9 points, and at non-finite points."""
    from scipy.spatial import cKDTree

    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    out = np.zeros(len(p), np.float32)
    if normals is None:
        return out
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    ok = np.flatnonzero(np.isfinite(p).all(axis=1) & np.isfinite(n).all(axis=1))
    if len(ok) < NEIGHBOURS + 1:
        return out
    p, n = p[ok], n[ok]
    _, idx = cKDTree(p).query(p, k=NEIGHBOURS + 1, workers=-1)
    idx = idx[:, 1:]  # the point itself first (duplicates may come in either order: both give 0)
    dp = p[:, None, :] - p[idx]
    dn = n[:, None, :] - n[idx]
    d2 = (dp * dp).sum(axis=-1)
    k = np.where(d2 > 0, (dp * dn).sum(axis=-1) / np.where(d2 > 0, d2, 1.0), 0.0)
    out[ok] = np.maximum(k.max(axis=1), 0.0)
    return out
