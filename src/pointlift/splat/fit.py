"""Calibrating the ``poly`` size law: judged (distance, size) pairs or automatic coverage fits.

Both calibration modes end in the same routine, ``fit_law``: least squares of
``size = c + d*x + e*x**2`` over the samples (``fit_poly``), with the clamp
range [a, b] of the law set to the sampled range of distances (paper eqs. 2-3).
The web viewer's judged mode ports ``fit_poly`` to TypeScript
(``web/src/calibrate/fit.ts``) and is held to the same numbers by test vectors
this module writes (``pointlift.fit_vectors``).

- **judged**: a person picks the best-looking size at a few distances (the
  viewer's calibration mode, or by hand); the pairs live in a CSV file with a
  ``distance,size`` header, metres (``splat.fit_io``: ``read_samples`` / ``write_samples``).
- **automatic** (``auto_fit``): for one density of points, at each camera
  distance and a few azimuths, bisection finds the smallest constant world
  size whose splat render covers at least ``coverage`` of the dense target's
  mask (the mesh outline, or the full cloud); ``spill`` is how far the splats
  grow beyond that outline (pixels outside it / pixels inside it).
  Normal-facing splats are culled where the surface turns away from the camera,
  so no size fills the outline where the visible surface is a back face (thin
  cloth seen from inside, hair cards from behind): for them the coverage target
  is the outline less those pixels (``FacingMesh``), reported as ``excluded``.

This module is the maths; ``splat.fit_io`` reads and writes the samples files and
draws the plot. Distances are the camera-to-subject-centre distance of the ring cameras of
``pointlift.data.cameras`` (the law itself is evaluated per point in the shader).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import PointliftError
from .params import SplatParams
from .spacing import cloud_spacing

if TYPE_CHECKING:
    from ..assets.types import Mesh, MeshPart, PointCloud
    from ..data.cameras import Camera
    from .render import Renderer

SAMPLE_COLUMNS = ("distance", "size")
"""Header of a samples CSV file (metres); other columns are ignored."""
MIN_SAMPLES = 3
"""A quadratic needs samples at three distinct distances at least."""
DEFAULT_COVERAGE = 0.995
"""Automatic fit: the share of the target's pixels the splats must cover at every view."""


# --- the fit --------------------------------------------------------------------------------
def fit_poly(dist: ArrayLike, size: ArrayLike, weights: ArrayLike | None = None) -> tuple[float, float, float]:
    """Least-squares (c, d, e) of ``size ~ c + d*dist + e*dist**2`` (weighted when given).

    Weights multiply the squared residuals. Raises ValueError when there are fewer
    than three distinct distances (the quadratic would not be determined).
    """
    x = np.asarray(dist, dtype=np.float64).ravel()
    y = np.asarray(size, dtype=np.float64).ravel()
    if x.shape != y.shape:
        raise ValueError(f"{len(x)} distances but {len(y)} sizes")
    if len(np.unique(x)) < MIN_SAMPLES:
        raise ValueError(f"need samples at {MIN_SAMPLES} distinct distances at least, got {len(np.unique(x))}")
    design = np.stack([np.ones_like(x), x, x * x], axis=1)
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64).ravel()
        if w.shape != x.shape or np.any(~np.isfinite(w)) or np.any(w < 0):
            raise ValueError("weights must be finite, non-negative, one per sample")
        root = np.sqrt(w)
        design, y = design * root[:, None], y * root
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    return float(coef[0]), float(coef[1]), float(coef[2])


def fit_law(
    samples: ArrayLike,
    clamp: tuple[float, float] | None = None,
    base: SplatParams | None = None,
    weights: ArrayLike | None = None,
) -> SplatParams:
    """SplatParams with the ``poly`` law fitted to (distance, size) samples.

    ``clamp`` = (a, b) defaults to the sampled range of distances: outside it the
    law holds the size of the nearest end rather than extrapolating the quadratic.
    Fields other than the law come from ``base`` (SplatParams defaults), with scale 1.
    Raises ValueError when the fitted size is not positive somewhere in [a, b].
    """
    pts = np.asarray(samples, dtype=np.float64).reshape(-1, 2)
    c, d, e = fit_poly(pts[:, 0], pts[:, 1], weights)
    a, b = clamp if clamp is not None else (float(pts[:, 0].min()), float(pts[:, 0].max()))
    params = replace(base or SplatParams(), law="poly", a=float(a), b=float(b), c=c, d=d, e=e, scale=1.0)
    lowest = float(np.min(params.size(_curve_x(params.a, params.b))))
    if lowest <= 0:
        raise ValueError(
            f"fitted size falls to {lowest:.4g} m within [{params.a:g}, {params.b:g}] m; "
            "judge more distances or narrow the range"
        )
    return params


def _curve_x(a: float, b: float, n: int = 201) -> np.ndarray:
    return np.linspace(a, b, n)


# --- coverage ---------------------------------------------------------------------------------
def coverage_spill(mask: ArrayLike, target: ArrayLike) -> tuple[float, float]:
    """(coverage, spill) of a splat mask against a target mask (boolean images).

    coverage = target pixels the splats cover / target pixels;
    spill    = splat pixels outside the target / target pixels.
    An empty target (subject out of view) counts as covered with no spill.
    """
    mask, target = np.asarray(mask, bool), np.asarray(target, bool)
    n = int(target.sum())
    if n == 0:
        return 1.0, 0.0
    return float((mask & target).sum()) / n, float((mask & ~target).sum()) / n


def bisect_size(
    coverage_at: Callable[[float], float],
    lo: float,
    hi: float,
    threshold: float,
    rel_tol: float = 0.01,
    max_steps: int = 8,
) -> tuple[float, bool]:
    """Smallest size (geometric bisection) with ``coverage_at(size) >= threshold``.

    ``coverage_at`` must be non-decreasing in size (centred squares only grow).
    [lo, hi] is a first guess: it is widened by factors of 2 (up to ``max_steps``
    times each way) until lo falls short and hi reaches the threshold. Returns
    (size, reached); size is within a factor 1 + rel_tol of the smallest
    sufficient one. When the threshold is never reached, returns the largest
    size tried and False.
    """
    if lo <= 0 or hi <= lo:
        raise ValueError(f"need 0 < lo < hi, got lo={lo}, hi={hi}")
    for _ in range(max_steps):
        if coverage_at(hi) >= threshold:
            break
        lo, hi = hi, hi * 2
    else:
        if coverage_at(hi) < threshold:
            return hi, False
    for _ in range(max_steps):
        if coverage_at(lo) < threshold:
            break
        lo, hi = lo / 2, lo
    else:
        return lo, True  # even the smallest size tried covers: the target is (nearly) empty
    while hi / lo > 1 + rel_tol:
        mid = math.sqrt(lo * hi)
        if coverage_at(mid) >= threshold:
            hi = mid
        else:
            lo = mid
    return hi, True


# --- automatic fit ----------------------------------------------------------------------------
@dataclass
class DepthResult:
    """One distance of an automatic fit (coverage is the worst view's, spill the mean)."""

    depth: float
    size: float  # smallest constant world size reaching the coverage at every view (m)
    coverage: float  # worst view's coverage at that size
    spill: float  # mean spill over views at that size
    reached: bool  # False: even the largest size tried fell short
    law_size: float = math.nan  # the fitted law at this distance (m)
    law_coverage: float = math.nan  # worst view's coverage with the fitted law (evaluated per point)
    law_spill: float = math.nan  # mean spill with the fitted law
    excluded: float = 0.0  # mean fraction of the outline left out of the target (back faces)
    footprint_px: float = math.nan  # size on screen at this depth (px)


def parse_depths(spec: str) -> list[float]:
    """``"0.5:8:0.5"`` (start:stop:step, stop included) or ``"1,2,3,6"`` -> list of metres."""
    spec = spec.strip()
    try:
        if ":" in spec:
            start, stop, step = (float(v) for v in spec.split(":"))
            if step <= 0 or stop < start:
                raise ValueError
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            depths = [round(start + i * step, 9) for i in range(n)]
        else:
            depths = [float(v) for v in spec.split(",") if v.strip()]
    except ValueError:
        raise PointliftError(f"--depths {spec!r}: expected START:STOP:STEP or a comma list of metres") from None
    if len(depths) < MIN_SAMPLES or min(depths) <= 0 or not all(map(math.isfinite, depths)):
        raise PointliftError(f"--depths {spec!r}: need {MIN_SAMPLES} or more positive distances")
    return depths


def constant_size(params: SplatParams, size: float) -> SplatParams:
    """``params`` with a law that gives every point the same world size, unlit (masks only);
    density scaling off, so ``size`` is the size drawn whatever the cloud's spacing."""
    return replace(
        params, law="poly", a=1.0, b=1.0, c=float(size), d=0.0, e=0.0, scale=1.0, lighting=False, spacing=0.0
    )


def auto_fit(
    sparse: PointCloud,
    target_masks: Mapping[float, Sequence[np.ndarray]],
    cameras: Mapping[float, Sequence[Camera]],
    render_mask: Callable[[PointCloud, Camera, SplatParams], np.ndarray],
    params: SplatParams | None = None,
    coverage: float = DEFAULT_COVERAGE,
    rel_tol: float = 0.01,
    progress: Callable[[int], object] | None = None,
    outlines: Mapping[float, Sequence[np.ndarray]] | None = None,
    envelope: bool = False,
) -> tuple[list[DepthResult], SplatParams]:
    """Per-distance smallest sizes, the fitted law, and the law's own coverage.

    ``sparse``: the PointCloud to splat. ``cameras``: {depth: [Camera, ...]};
    ``target_masks``: {depth: [bool image, ...]}, same order: the pixels to cover.
    ``outlines``: the dense target's full outlines, for spill (default: the targets).
    ``render_mask(cloud, camera, params) -> bool image`` renders splats.
    ``params``: orientation and shape of the splats (SplatParams defaults). The sizes are found
    with flat squares (``bend`` off): a size closes the gaps to a point's neighbours, and a bent
    splat folds that size round its point's curvature, at most a quarter turn, so on thin parts
    (fingers at 10 k points) no size closes its gaps and a search over bent splats would grow
    them past the person (bench/spill.py). The law's own columns are drawn as ``params`` say.
    ``progress``: called with the number of renders done, after each batch.
    ``envelope``: lift the fitted curve (its constant term) until it is at or above
    every per-distance size, so the law reaches the coverage at every fitted distance.
    The fitted law records the sparse cloud's ``cloud_spacing`` as its ``spacing`` (the
    sizes are right for that density; other clouds scale by the rule), unless
    ``params.spacing`` is 0 (density scaling off: the sizes are absolute).
    Returns (list of DepthResult, fitted SplatParams).
    """
    params = params or SplatParams()
    search = replace(params, bend=False)
    tick = progress or (lambda n: None)
    outlines = outlines or target_masks
    results: list[DepthResult] = []
    guess: float | None = None  # the size needed is nearly constant in world units: start from the last one
    for depth, cams in cameras.items():
        targets, outs = target_masks[depth], outlines[depth]
        focal = cams[0].focal
        cache: dict[float, list[tuple[float, float]]] = {}

        def stats(size, cams=cams, targets=targets, outs=outs, cache=cache):
            if size not in cache:
                p = constant_size(search, size)
                cache[size] = [
                    _cover_spill(render_mask(sparse, cam, p), t, o) for cam, t, o in zip(cams, targets, outs)
                ]
                tick(len(cams))
            return cache[size]

        # first bracket: around the last size, else from 1 to 8 px on screen (widened as needed)
        lo, hi = (guess / 1.5, guess * 1.5) if guess else (1.0 * depth / focal, 8.0 * depth / focal)
        size, reached = bisect_size(lambda s: min(c for c, _ in stats(s)), lo, hi, coverage, rel_tol)
        guess = size if reached else None
        per_view = stats(size)
        results.append(
            DepthResult(
                depth=depth,
                size=size,
                coverage=min(c for c, _ in per_view),
                spill=float(np.mean([s for _, s in per_view])),
                reached=reached,
                footprint_px=size * focal / depth,
                excluded=float(np.mean([1 - t.sum() / max(o.sum(), 1) for t, o in zip(targets, outs)])),
            )
        )
    law = fit_law([(r.depth, r.size) for r in results], base=params)
    if params.spacing > 0:
        law = replace(law, spacing=cloud_spacing(sparse.positions))
    if envelope:
        deficit = max(r.size - law.size(r.depth) for r in results)
        law = replace(law, c=law.c + max(deficit, 0.0))
    for r in results:
        p = replace(law, lighting=False)
        per_view = [
            _cover_spill(render_mask(sparse, cam, p), t, o)
            for cam, t, o in zip(cameras[r.depth], target_masks[r.depth], outlines[r.depth])
        ]
        tick(len(per_view))
        r.law_size = float(law.size(r.depth))
        r.law_coverage = min(c for c, _ in per_view)
        r.law_spill = float(np.mean([s for _, s in per_view]))
    return results, law


def _cover_spill(mask: np.ndarray, target: np.ndarray, outline: np.ndarray) -> tuple[float, float]:
    """Coverage of ``target``; spill outside ``outline``, relative to the outline's pixels."""
    cov, _ = coverage_spill(mask, target)
    _, spill = coverage_spill(mask, outline)
    return cov, spill


class FacingMesh:
    """A mesh drawn so that one render gives its outline and which of it faces the camera.

    Faces are unshared and coloured white where their normal (the face normal,
    flipped to agree with the vertex normals: the normal ``sample_surface``
    gives the points on it) faces the camera, black elsewhere; textures keep
    only their alpha, so alpha-tested cards cut out exactly as in the target.
    ``masks(renderer, camera)`` -> (outline, front-facing part of the outline).
    """

    def __init__(self, mesh: Mesh) -> None:
        from ..assets.types import Mesh, MeshPart

        self.parts: list[MeshPart] = []
        self._centres: list[np.ndarray] = []
        self._normals: list[np.ndarray] = []
        for part in mesh.parts:
            if len(part.faces) == 0:
                continue
            corners = part.faces.reshape(-1)
            v = part.positions[part.faces].astype(np.float64)
            n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
            if part.normals is not None:
                n[(n * part.normals[part.faces].astype(np.float64).sum(1)).sum(1) < 0] *= -1
            texture = None
            if part.texture is not None and part.uvs is not None and part.alpha_cutoff is not None:
                texture = part.texture.copy()
                texture[..., :3] = 255
            self.parts.append(
                MeshPart(
                    positions=part.positions[corners],
                    faces=np.arange(len(corners), dtype=np.int32).reshape(-1, 3),
                    uvs=None if part.uvs is None else part.uvs[corners],
                    texture=texture,
                    base_color=np.array([1, 1, 1, part.base_color[3]], np.float32),
                    alpha_cutoff=part.alpha_cutoff,
                    colors=np.ones((len(corners), 3), np.float32),
                    name=part.name,
                )
            )
            self._centres.append(v.mean(1))
            self._normals.append(n)
        self.mesh = Mesh(self.parts, name=mesh.name)
        self._draw = SplatParams(lighting=False, background=[0.0, 0.0, 0.0])

    def masks(self, renderer: Renderer, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
        eye = camera.eye
        for part, centre, normal in zip(self.parts, self._centres, self._normals):
            facing = ((eye - centre) * normal).sum(1) > 0
            part.colors = np.repeat(facing.astype(np.float32), 3)[:, None].repeat(3, 1)
        frame = renderer.render_mesh(self.mesh, camera, self._draw)
        return frame.mask, frame.mask & (frame.rgba[..., 0] > 0.5)


def format_table(results: Sequence[DepthResult]) -> str:
    """Plain-text table of an automatic fit."""
    back = any(r.excluded > 0 for r in results)
    head = (
        f"{'depth m':>8} {'size mm':>8} {'px':>6} {'cover %':>8} {'spill %':>8} │ "
        f"{'law mm':>7} {'cover %':>8} {'spill %':>8}" + (f" │ {'back %':>6}" if back else "")
    )
    lines = [head, "─" * len(head)]
    for r in results:
        flag = "" if r.reached else "  (threshold not reached)"
        lines.append(
            f"{r.depth:8.2f} {r.size * 1e3:8.2f} {r.footprint_px:6.2f} {100 * r.coverage:8.2f} "
            f"{100 * r.spill:8.2f} │ {r.law_size * 1e3:7.2f} {100 * r.law_coverage:8.2f} "
            f"{100 * r.law_spill:8.2f}" + (f" │ {100 * r.excluded:6.2f}" if back else "") + flag
        )
    return "\n".join(lines)


def describe_law(p: SplatParams) -> str:
    """One line: the fitted poly law and its clamp range."""
    return f"size = {p.c:.5g} {p.d:+.5g}·x {p.e:+.5g}·x² m, x = clamp(dist, {p.a:g}, {p.b:g}) m"
