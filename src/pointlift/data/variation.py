"""Per-view variation of the sparse input: the conditions the viewer meets (``generate``).

A *draw* decides, for one view or for a whole track (frames of one sequence share it), how
the subject's sparse cloud is turned into the cloud that gets splatted:

- **density**: ``points`` of the subject's sparse samples (log-uniform over ``--points-range``,
  or each of ``--points-levels``). The samples are drawn once per subject at the largest count
  and a view takes a prefix of them: i.i.d. samples, so any prefix is a fair sample, and the
  clouds of nearby densities share their points. The splat size follows the cloud's own spacing
  (the renderer's density scale, as in the viewer);
- **normals**: ``true`` (the asset's) or ``estimated`` from the drawn cloud itself with
  ``assets.normals`` (what the viewer does for a file without normals: some signs come out
  wrong, and normal-facing splats with a wrong sign are culled, i.e. holes);
- **sensor noise** of amplitude ``noise`` in (0, 1] (0: clean), after depth-sensor clouds:
  jitter along the ray from the track's first camera, sigma = noise x (1.2 mm + 1.9 mm x
  (z - 0.4 m)^2) with z the distance clamped to [0.4, 3] m (the Kinect axial noise curve of
  Nguyen et al. 2012); colour noise of sigma 0.03 x noise per channel; and about 3 x noise
  dropout patches (points within 2-8 cm of a random point removed);
- **lighting** on (``SplatParams.lighting``) for input and target, the viewer's lighting switch.

Everything is a pure function of the draw's seed, so shards, workers and resumes agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from ..assets.types import PointCloud

NOISE_MIN = 0.2
"""Smallest amplitude of a noisy draw (amplitudes are uniform in [NOISE_MIN, 1])."""
COLOR_SIGMA = 0.03
"""Colour noise sigma per channel at amplitude 1."""
PATCHES = 3.0
"""Mean number of dropout patches at amplitude 1 (Poisson)."""
PATCH_RADIUS = (0.02, 0.08)
"""Radius range of a dropout patch (m)."""


def axial_sigma(distance: ArrayLike) -> np.ndarray:
    """Depth-sensor noise along the ray (m) at ``distance`` (m), amplitude 1."""
    z = np.clip(np.asarray(distance, np.float64), 0.4, 3.0)
    return 0.0012 + 0.0019 * (z - 0.4) ** 2


@dataclass(frozen=True)
class Draw:
    """How one view's (or track's) input cloud is made from the subject's sparse samples."""

    seed: int
    points: int | None = None  # None: all of the subject's sparse samples
    normals: str = "true"  # "true" | "estimated"
    noise: float = 0.0  # amplitude; 0 = clean
    lit: bool = False

    @classmethod
    def random(
        cls,
        seed: int,
        points_range: tuple[int, int] | None = None,
        estimated_normals: float = 0.0,
        noise: float = 0.0,
        lit: float = 0.0,
    ) -> Draw:
        """The draw of seed ``seed``: each condition with the probability given (every number is
        always drawn, so changing one probability does not reshuffle the others)."""
        u = np.random.default_rng(seed).random(5)
        points = None
        if points_range is not None:
            lo, hi = points_range
            points = int(round(math.exp(math.log(lo) + u[0] * (math.log(hi) - math.log(lo)))))
        return cls(
            seed=seed,
            points=points,
            normals="estimated" if u[1] < estimated_normals else "true",
            noise=float(NOISE_MIN + (1 - NOISE_MIN) * u[3]) if u[2] < noise else 0.0,
            lit=bool(u[4] < lit),
        )


def draw_cloud(
    samples: PointCloud, draw: Draw, eye: ArrayLike, colors_for: Callable[[int], np.ndarray] | None = None
) -> PointCloud:
    """The input cloud of ``draw`` from the subject's sparse ``samples`` (posed), with the
    sensor at ``eye`` (world, m) for the noise; ``colors_for(n)``: the colours of a prefix of n
    samples (a mesh's, filtered over a cloud of n's footprint; default: the samples' own)."""
    from ..assets.normals import estimate_normals

    n = len(samples) if draw.points is None else min(draw.points, len(samples))
    pos = samples.positions[:n].astype(np.float64)
    col = samples.colors[:n] if colors_for is None else colors_for(n)
    nrm = None if samples.normals is None else samples.normals[:n]
    if draw.noise > 0 and n:
        rng = np.random.default_rng([draw.seed, 1])
        a = draw.noise
        keep = np.ones(n, bool)
        for _ in range(rng.poisson(PATCHES * a)):
            centre = pos[rng.integers(n)]
            radius = rng.uniform(*PATCH_RADIUS)
            keep &= np.sum((pos - centre) ** 2, axis=1) > radius**2
        ray = pos - np.asarray(eye, np.float64)
        dist = np.linalg.norm(ray, axis=1)
        jitter = rng.standard_normal(n) * a * axial_sigma(dist)
        pos = pos + ray / np.maximum(dist, 1e-9)[:, None] * jitter[:, None]
        col = np.clip(col + rng.standard_normal(col.shape).astype(np.float32) * (COLOR_SIGMA * a), 0.0, 1.0)
        pos, col = pos[keep], col[keep]
        nrm = None if nrm is None else nrm[keep]
    pos32 = pos.astype(np.float32)
    if draw.normals == "estimated":
        nrm = estimate_normals(pos32)
    return replace(samples, positions=pos32, colors=col.astype(np.float32), normals=nrm, skin=None)
