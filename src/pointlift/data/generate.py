"""Training pairs: sparse splat input, dense target, coverage mask (contract 3).

For every subject, rig cameras sit on rings at each depth around the subject's
centre (``assets.types.center_of`` of its points), at a random azimuth in
[0, 360) and a random elevation in ``cameras.ELEVATION_RANGE``, with the fixed
vertical FOV of ``pointlift.data.cameras``.

- input  = the sparse cloud splatted with ``SplatParams`` (the viewer's shader),
  its size law scaled by the cloud's own ``density_scale`` (point spacing over
  ``SplatParams.spacing``, as the viewer does): N area-weighted surface samples
  of a mesh, or a fraction of a cloud's points (``assets.sample.sparse_input``,
  its defaults). Skinned bodies: the points are sampled once on the rest pose and
  posed to ``time`` with ``pose_points``;
- target = the full textured mesh, or for clouds the dense cloud splatted with
  the same law at its own density scale (by sqrt(sparse / dense) when
  ``SplatParams.spacing`` is 0);
- mask   = the target's coverage (255 = person).

Reproducible by construction: the sparse cloud is seeded by (seed, subject
index), each view's camera by (seed, subject index, depth, view number), so
shards and workers render the very same files, and PNGs are written with fixed
Pillow options (no timestamps). Every file is written to a temporary name and
renamed; a re-run skips views whose three PNGs exist (resume).

Sharding: ``shard=(k, n)`` renders every n-th view of the whole job (all
subjects, canonical order) starting at the k-th and writes
``manifest.shard-k-of-n.json``; ``merge_shards`` joins the parts into
``manifest.json``.
"""

from __future__ import annotations

import io
import itertools
import json
import math
import os
import pickle
import re
import shutil
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from ..assets.sample import DEFAULT_CLOUD_FRACTION, DEFAULT_MESH_POINTS
from ..atomic import atomic_path, atomic_write
from ..config_cli import option
from ..errors import PointliftError, fail
from ..splat.params import SplatParams
from .cameras import DEPTHS, ELEVATION_RANGE, FOV_Y_DEG, Camera, ring_camera
from .manifest import DENSITY_KEY, FORMAT_VERSION, Manifest, SubjectRecord, ViewRecord
from .variation import Draw, draw_cloud

if TYPE_CHECKING:
    from concurrent.futures import Future
    from concurrent.futures import ProcessPoolExecutor

    from ..assets.load import Subject
    from ..assets.types import Mesh, PointCloud
    from ..splat.render import Renderer

PNG_OPTIONS: dict[str, Any] = {"format": "PNG", "compress_level": 1}
"""Fixed Pillow options: the same pixels always give the same bytes. zlib level 1 is
about twice as fast as the default 6 for ~10 % larger files (PNG writing costs more
than rendering on a GPU)."""
PNG_THREADS = 2
"""PNGs are encoded in background threads (zlib releases the GIL) while GL renders."""
CONFIG_NAME = "generate.json"
"""Settings a dataset folder was made with; a re-run with other settings is refused."""


def parse_depths(text: str) -> list[float]:
    """``--depths 1,2,3,6``: positive metres."""
    import argparse

    try:
        depths = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected metres such as 1,2,3,6, not {text!r}") from None
    if not depths or min(depths) <= 0:
        raise argparse.ArgumentTypeError(f"depths must be positive metres, not {text!r}")
    return depths


def _parse_levels(text: str) -> tuple[int, ...]:
    """``--points-levels 10000,30000``: positive point counts."""
    import argparse

    try:
        levels = tuple(int(float(x)) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected point counts such as 10000,30000, not {text!r}") from None
    if not levels or min(levels) <= 0:
        raise argparse.ArgumentTypeError(f"point counts must be positive, not {text!r}")
    return levels


def _parse_range(text: str) -> tuple[int, int]:
    """``--points-range 10000,300000``: LO <= HI, both positive."""
    import argparse

    levels = _parse_levels(text)
    if len(levels) != 2 or levels[0] > levels[1]:
        raise argparse.ArgumentTypeError(f"expected LO,HI with LO <= HI, not {text!r}")
    return (levels[0], levels[1])


def _parse_time_range(text: str) -> tuple[float, float]:
    """``--time-range 0,1.2``: finite seconds, LO <= HI."""
    import argparse

    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds LO,HI such as 0,1.2, not {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise argparse.ArgumentTypeError(f"expected finite seconds LO,HI with LO <= HI, not {text!r}")
    return (lo, hi)


def _parse_fraction(text: str) -> float:
    import argparse

    try:
        p = float(text)
    except ValueError:
        p = -1.0
    if not 0 <= p <= 1:
        raise argparse.ArgumentTypeError(f"expected a fraction in [0, 1], not {text!r}")
    return p


SHARD_MANIFEST = re.compile(r"^manifest\.shard-(\d+)-of-(\d+)\.json$")


@dataclass
class GenerateConfig:
    """Everything that decides the pixels (and so the file bytes) of a dataset; the fields are
    ``pointlift generate``'s flags (``pointlift.config_cli``)."""

    views_per_depth: int = option(500, metavar="N")
    """Cameras per depth ring and subject."""
    depths: tuple = option(DEPTHS, parse=parse_depths, metavar="M,M,...")
    """Camera distances from the subject's centre in metres."""
    size: int = option(720, metavar="PX")
    """Square image size in pixels."""
    input_fraction: float | None = option(
        None, metavar="F", group="density", show_default=f"{DEFAULT_CLOUD_FRACTION:g} for clouds"
    )
    """Input = this fraction of a cloud's points."""
    input_points: int | None = option(
        None, metavar="N", group="density", show_default=f"{DEFAULT_MESH_POINTS} for meshes"
    )
    """Input = N surface samples of a mesh / N points of a cloud."""
    splat: SplatParams = option(
        default_factory=SplatParams, parse=str, metavar="PARAMS.json|MODEL.onnx", show_default="SplatParams defaults"
    )
    """Splat size law and shading; a model's metadata works too."""
    points_range: tuple | None = option(None, parse=_parse_range, metavar="LO,HI", group="density")
    """Input points per view (or track), log-uniform in [LO, HI], seeded (data/variation.py)."""
    points_levels: tuple | None = option(None, parse=_parse_levels, metavar="N,N,...", group="density")
    """Every camera at each of these input densities (the density table of ``eval``)."""
    estimated_normals: float = option(0.0, parse=_parse_fraction, metavar="P")
    """Fraction of views whose normals are estimated from the input cloud, as the viewer does."""
    noise: float = option(0.0, parse=_parse_fraction, metavar="P")
    """Fraction of views with depth-sensor noise (ray jitter, colour noise, dropout patches)."""
    lit: float = option(0.0, parse=_parse_fraction, metavar="P")
    """Fraction of views with the lighting on (input and target)."""
    orbit: float | None = option(None, metavar="DEG")
    """Each depth ring is one track: frame k turned by k x DEG (one input draw, elevation fixed)."""
    frame_dt: float = option(0.0, metavar="S")
    """Animation time step per frame of a track (an --orbit ring or a --pair-step pair; a walking
    skinned person: 1/72)."""
    time_range: tuple | None = option(None, parse=_parse_time_range, metavar="LO,HI")
    """Every camera (an --orbit ring: its first frame) posed at its own animation time, uniform in
    [LO, HI] seconds and seeded (skinned subjects: a walk seen at every phase); instead of --time."""
    stereo: float = option(0.0, metavar="M")
    """Every camera as a left/right pair of eyes M metres apart (0.063) sharing one input draw."""
    pair_step: float = option(0.0, metavar="DEG")
    """Every camera gets a second frame turned by 0.25-DEG degrees (pairs for the temporal loss)."""
    colors: Literal["footprint", "point"] = "footprint"
    """A mesh sample's colour: its texture averaged over its share of the surface (a sensor pixel's
    integral; a prefix of a varied view's over the prefix's share), or the texel at the point."""
    seed: int = 0
    """Seed of the sampling and the cameras."""
    time: float = option(0.0, metavar="T")
    """Animation time in seconds (skinned subjects) or of the frame (sequences)."""
    fov_y_deg: float = option(FOV_Y_DEG, cli=False)
    """Vertical field of view of every camera."""

    def __post_init__(self) -> None:
        if self.input_fraction is not None and self.input_points is not None:
            raise PointliftError("give --input-fraction or --input-points, not both")
        if self.input_fraction is not None and not 0 < self.input_fraction <= 1:
            raise PointliftError(f"--input-fraction must be in (0, 1], not {self.input_fraction}")
        if self.input_points is not None and self.input_points <= 0:
            raise PointliftError(f"--input-points must be positive, not {self.input_points}")
        if (self.points_range or self.points_levels) and (self.input_fraction or self.input_points):
            raise PointliftError("give --points-range or --points-levels instead of --input-points/--input-fraction")
        if sum(bool(x) for x in (self.orbit is not None, self.stereo, self.pair_step)) > 1:
            raise PointliftError("give one of --orbit, --stereo and --pair-step")
        if self.frame_dt and self.orbit is None and not self.pair_step:
            raise PointliftError(
                "--frame-dt steps the frames of an --orbit track (--orbit 0: a still camera) or a --pair-step pair"
            )
        if self.time_range is not None and self.time:
            raise PointliftError("give --time or --time-range, not both")
        if self.stereo < 0 or self.pair_step < 0:
            raise PointliftError("--stereo and --pair-step must not be negative")
        if self.views_per_depth <= 0 or self.size <= 0:
            raise PointliftError("--views-per-depth and --size must be positive")
        depths = sorted({float(d) for d in self.depths})
        if not depths or depths[0] <= 0:
            raise PointliftError(f"depths must be positive metres, not {list(self.depths)}")
        self.depths = tuple(depths)

    def sample_points(self) -> int | None:
        """Sparse samples drawn per subject: the most any view takes (None: the default rule)."""
        if self.points_range:
            return int(self.points_range[1])
        if self.points_levels:
            return int(max(self.points_levels))
        return self.input_points

    def frames_per_camera(self) -> int:
        """Views each planned camera becomes: one per density level, two for a stereo or temporal pair."""
        return len(self.points_levels or (None,)) * (2 if self.stereo or self.pair_step else 1)

    def varies(self) -> bool:
        """True when views draw their input (``data/variation.py``) rather than all using one cloud."""
        return bool(self.points_range or self.points_levels or self.estimated_normals or self.noise or self.lit)

    def input_spec(self) -> dict:
        """The manifest's ``input_points``: the rule each kind of subject followed."""
        if self.points_range:
            return {"range": list(self.points_range)}
        if self.points_levels:
            return {"levels": list(self.points_levels)}
        if self.input_fraction is not None:
            return {"fraction": self.input_fraction}
        if self.input_points is not None:
            return {"points": self.input_points}
        return {"fraction": DEFAULT_CLOUD_FRACTION, "points": DEFAULT_MESH_POINTS}

    def fingerprint(self) -> dict:
        return {
            "views_per_depth": self.views_per_depth,
            "depths": list(self.depths),
            "size": self.size,
            "input_points": self.input_spec(),
            "splat": self.splat.to_dict(),
            "seed": self.seed,
            "time": self.time,
            "fov_y_deg": self.fov_y_deg,
            # the variation settings, only when used: folders made before they existed still resume
            **{k: v for k, v in self._variation().items() if v},
        }

    def _variation(self) -> dict:
        return {
            "estimated_normals": self.estimated_normals,
            "noise": self.noise,
            "lit": self.lit,
            "orbit": self.orbit is not None and [self.orbit, self.frame_dt],
            "stereo": self.stereo,
            "pair_step": self.pair_step,
            "time_range": self.time_range is not None and list(self.time_range),
            "colors": self.colors == "footprint" and self.colors,  # folders of point colours still resume
        }


@dataclass
class Scene:
    """What one subject's views need: the sparse cloud and the dense target."""

    record: SubjectRecord
    index: int  # position of the subject in the job (seeds its views)
    center: np.ndarray
    sparse: PointCloud | None  # filled in by sample_input
    target_mesh: Mesh | None = None  # None for clouds
    target_cloud: PointCloud | None = None  # dense PointCloud when there is no mesh
    target_params: SplatParams | None = None
    drawn: tuple | None = None  # (draw, the cloud drawn): frames of one track reuse it
    colors_for: Callable[[int], np.ndarray] | None = None  # a prefix's colours (sample_input)


@dataclass
class ViewJob:
    record: ViewRecord
    subject_index: int
    draw: Draw | None = None  # how the input cloud is drawn (None: the scene's sparse cloud as it is)
    eye: tuple = (0.0, 0.0, 0.0)  # the sensor of the draw's noise: its track's first camera


# --- seeds and cameras -----------------------------------------------------------------
def _seed(*parts: int) -> int:
    """A 32-bit seed drawn from a tuple of non-negative ints (order matters)."""
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1)[0])


def view_angles(seed: int, subject_index: int, depth: float, number: int) -> tuple[float, float]:
    """(azimuth, elevation) in degrees of one view, from its own RNG."""
    rng = np.random.default_rng([seed, subject_index, int(round(depth * 1000)), number])
    return float(rng.uniform(0.0, 360.0)), float(rng.uniform(*ELEVATION_RANGE))


def pair_turn(seed: int, subject_index: int, depth: float, number: int, step: float) -> float:
    """The second frame's turn (deg) of a temporal pair: 0.25-``step`` degrees either way."""
    rng = np.random.default_rng([seed, subject_index, int(round(depth * 1000)), number, 2])
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(min(0.25, step), step))


def camera_time(cfg: GenerateConfig, subject_index: int, depth: float, number: int) -> float:
    """Animation time (s) of a camera's first frame: ``--time``, or its own draw from ``--time-range``."""
    if cfg.time_range is None:
        return cfg.time
    rng = np.random.default_rng([cfg.seed, subject_index, int(round(depth * 1000)), number, 5])
    return float(rng.uniform(*cfg.time_range))


def view_id(subject: str, depth: float, number: int) -> str:
    return f"{subject}_d{depth:g}_{number:04d}"


def _frames(
    cfg: GenerateConfig, index: int, depth: float, k: int, az: float, el: float
) -> list[tuple[str, float, float, float]]:
    """(id suffix, azimuth, elevation, eye offset) of each frame of one camera."""
    if cfg.stereo:
        b = cfg.stereo / 2
        return [("_L", az, el, -b), ("_R", az, el, b)]
    if cfg.pair_step:
        return [("", az, el, 0.0), ("_b", az + pair_turn(cfg.seed, index, depth, k, cfg.pair_step), el, 0.0)]
    return [("", az, el, 0.0)]


def plan_views(scenes_meta: list[tuple[str, int, np.ndarray]], cfg: GenerateConfig) -> list[ViewJob]:
    """Every view of the job in canonical order: subject, depth, number (then level and frame).

    Views of one track (an ``--orbit`` ring, a ``--stereo`` pair, a ``--pair-step`` pair) share
    one input draw, seeded by the track; lone views draw their own."""
    jobs = []
    for name, index, center in scenes_meta:
        for depth in cfg.depths:
            for k in range(cfg.views_per_depth):
                az, el = view_angles(cfg.seed, index, depth, k)
                draw_number, track, frame0, first_az = k, "", 0, az
                t0 = camera_time(cfg, index, depth, 0 if cfg.orbit is not None else k)
                if cfg.orbit is not None:  # the ring is one track, turning from its first view's pose
                    first_az, el = view_angles(cfg.seed, index, depth, 0)
                    az, draw_number, track, frame0 = first_az + k * cfg.orbit, 0, f"{name}_d{depth:g}", k
                frames = _frames(cfg, index, depth, k, az, el)
                if len(frames) > 1:
                    track = view_id(name, depth, k)
                levels = cfg.points_levels or (None,)
                for level in levels:
                    draw = None
                    if cfg.varies():
                        draw = Draw.random(
                            _seed(cfg.seed, index, int(round(depth * 1000)), draw_number, 7),
                            cfg.points_range,
                            cfg.estimated_normals,
                            cfg.noise,
                            cfg.lit,
                        )
                        if level is not None:
                            draw = replace(draw, points=int(level))
                    first = ring_camera(center, depth, first_az, el, cfg.size, cfg.size, cfg.fov_y_deg)
                    level_suffix = "" if level is None else f"_p{level}"
                    level_track = track + level_suffix if track else ""
                    for f, (suffix, f_az, f_el, eye) in enumerate(frames):
                        vid = view_id(name, depth, k) + level_suffix + suffix
                        cam = offset_camera(
                            ring_camera(center, depth, f_az, f_el, cfg.size, cfg.size, cfg.fov_y_deg), eye
                        )
                        frame = frame0 + f
                        rec = ViewRecord(
                            id=vid,
                            subject=name,
                            depth=depth,
                            azimuth=f_az,
                            elevation=f_el,
                            intrinsics=cam.intrinsics.tolist(),
                            extrinsics=cam.view.tolist(),
                            input=f"input/{vid}.png",
                            target=f"target/{vid}.png",
                            mask=f"mask/{vid}.png",
                            points=None if draw is None else draw.points,
                            normals="true" if draw is None else draw.normals,
                            noise=0.0 if draw is None else draw.noise,
                            lit=bool(cfg.splat.lighting) if draw is None else (draw.lit or cfg.splat.lighting),
                            track=level_track,
                            frame=frame,
                            time=(t0 + frame * cfg.frame_dt) if cfg.frame_dt or cfg.time_range else None,
                            eye=eye,
                        )
                        jobs.append(ViewJob(rec, index, draw, tuple(first.eye.tolist())))
    return jobs


def offset_camera(camera: Camera, eye: float) -> Camera:
    """``camera`` moved ``eye`` metres along its own x axis (a stereo eye), looking the same way."""
    if not eye:
        return camera
    view = camera.view.copy()
    view[0, 3] -= eye
    return replace(camera, view=view)


def camera_of(rec: ViewRecord, cfg: GenerateConfig, center: ArrayLike) -> Camera:
    """The rig camera of a view record (the same one `plan_views` made)."""
    cam = ring_camera(center, rec.depth, rec.azimuth, rec.elevation, cfg.size, cfg.size, cfg.fov_y_deg)
    return offset_camera(cam, rec.eye)


# --- subjects ----------------------------------------------------------------------
def subject_record(subject: Subject, name: str, cfg: GenerateConfig) -> SubjectRecord:
    posed = subject.kind in ("skinned", "sequence")
    return SubjectRecord(
        name=name,
        source=str(subject.source),
        kind=subject.kind,
        licence=subject.licence or "unknown",
        time=cfg.time if posed else None,
        up=subject.normalisation.up,
        units=subject.normalisation.units,
    )


def open_scene(subject: Subject, index: int, cfg: GenerateConfig, name: str | None = None) -> Scene:
    """The dense target and the centre of one loaded subject (no sampling yet)."""
    from ..assets.types import center_of

    record = subject_record(subject, name or subject.name, cfg)
    dense = subject.cloud(cfg.time) if subject.kind in ("cloud", "sequence") else None
    if dense is not None:
        return Scene(record, index, center_of(dense.positions), None, target_cloud=dense)
    # a mesh, a skinned body, or a sequence of mesh frames
    if cfg.input_fraction is not None:
        raise fail(
            subject.source,
            f"is a {subject.kind}: --input-fraction applies to point clouds; give --input-points N for meshes",
        )
    mesh = subject.mesh(cfg.time)
    if mesh is None:
        raise fail(subject.source, "has neither a mesh nor a point cloud")
    return Scene(record, index, center_of(np.concatenate([p.positions for p in mesh.parts])), None, target_mesh=mesh)


def sample_input(scene: Scene, subject: Subject, cfg: GenerateConfig) -> Scene:
    """Fill in the scene's sparse input cloud (seeded by the seed and the subject index)."""
    from ..assets import pose_points, sparse_input

    seed = _seed(cfg.seed, scene.index)
    points = cfg.sample_points()  # views that vary take prefixes of these samples (data/variation.py)
    if scene.target_mesh is not None:
        # a skinned subject is sampled once on the rest pose, then skinned: the same points at any time
        mesh = subject.mesh(None) if subject.kind == "skinned" else scene.target_mesh
        assert mesh is not None  # a skinned subject always has its rest-pose mesh
        sparse = sparse_input(mesh, points, seed=seed, colors=cfg.colors)
        scene.sparse = pose_points(sparse, subject, cfg.time) if subject.kind == "skinned" else sparse
        if cfg.varies() and cfg.colors == "footprint":
            scene.colors_for = PrefixColors(mesh, sparse, points, seed)
        return scene
    dense = scene.target_cloud
    assert dense is not None  # open_scene gives a cloud target whenever there is no mesh
    scene.sparse = sparse_input(dense, points, cfg.input_fraction, seed=seed)
    if cfg.varies():  # a subset keeps the file's order: shuffle it, so that every prefix is a fair sample
        order = np.random.default_rng([seed, 3]).permutation(len(scene.sparse))
        sp = scene.sparse
        scene.sparse = replace(
            sp,
            positions=sp.positions[order],
            colors=sp.colors[order],
            normals=None if sp.normals is None else sp.normals[order],
        )
    # the dense cloud's splats shrink with its spacing: the renderer's density scale does it (contract 3);
    # with density scaling off (spacing 0), by sqrt(sparse / dense) (spacing ~ 1 / sqrt(density))
    scene.target_params = (
        cfg.splat
        if cfg.splat.spacing > 0
        else replace(cfg.splat, scale=cfg.splat.scale * math.sqrt(len(scene.sparse) / max(len(dense), 1)))
    )
    return scene


class PrefixColors:
    """The colours of the first n of a mesh's sparse samples as a cloud of n points carries them:
    each sample stands for area / n of the surface (assets.sample.sparse_input), so a prefix is
    filtered over larger squares than the whole. The last few densities are kept (a track's frames,
    the levels); a class, not a closure, so that scenes pickle to the workers."""

    KEEP = 8

    def __init__(self, mesh: Mesh, sparse: PointCloud, points: int | None, seed: int) -> None:
        self.mesh, self.points, self.seed, self.all = mesh, points, seed, len(sparse)
        self.cache: dict[int, np.ndarray] = {self.all: sparse.colors}

    def __call__(self, n: int) -> np.ndarray:
        from ..assets import sparse_input

        if n not in self.cache:
            if len(self.cache) >= self.KEEP:
                del self.cache[next(k for k in self.cache if k != self.all)]
            self.cache[n] = sparse_input(self.mesh, self.points, seed=self.seed, colors_for=n).colors[:n]
        return self.cache[n]


def prepare_scene(subject: Subject, index: int, cfg: GenerateConfig, name: str | None = None) -> Scene:
    """Target, centre and sparse input of one loaded subject."""
    return sample_input(open_scene(subject, index, cfg, name), subject, cfg)


def unique_names(names: list[str]) -> list[str]:
    """Subject names made unique (``a``, ``a-2``...) and safe as file stems."""
    out, seen = [], set()
    for n in names:
        base = re.sub(r"[^A-Za-z0-9_.-]+", "_", n).strip("._") or "subject"
        name, k = base, 2
        while name in seen:
            name, k = f"{base}-{k}", k + 1
        seen.add(name)
        out.append(name)
    return out


# --- rendering one view --------------------------------------------------------------
def png_bytes(array: np.ndarray, text: dict[str, str] | None = None) -> bytes:
    """PNG of an (H, W, 4), (H, W, 3) or (H, W) uint8 array, with fixed options (deterministic)
    and ``text`` as tEXt chunks."""
    from PIL import Image, PngImagePlugin

    info = PngImagePlugin.PngInfo()
    for key, value in (text or {}).items():
        info.add_text(key, value)
    buf = io.BytesIO()
    Image.fromarray(array).save(buf, **PNG_OPTIONS, pnginfo=info)
    return buf.getvalue()


def view_done(out: Path, rec: ViewRecord) -> bool:
    return all((out / p).is_file() for p in (rec.input, rec.target, rec.mask))


class PairWriter:
    """Encodes and writes a view's three PNGs in background threads, so the next view
    renders meanwhile. ``close()`` waits for every file and re-raises any error."""

    def __init__(self, threads: int = PNG_THREADS) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self._pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="png")
        self._pending: list[Future[Path]] = []

    def write(self, path: Path, array: np.ndarray, text: dict[str, str] | None = None) -> None:
        self._pending.append(self._pool.submit(lambda: atomic_write(path, png_bytes(array, text))))
        if len(self._pending) > 4 * PNG_THREADS:  # bound the images held in memory
            self._pending.pop(0).result()

    def flush(self) -> None:
        while self._pending:
            self._pending.pop(0).result()

    def close(self) -> None:
        try:
            self.flush()
        finally:
            self._pool.shutdown(wait=True)


def input_cloud(scene: Scene, job: ViewJob, renderer: Renderer | None = None) -> PointCloud:
    """The cloud splatted for ``job``: the scene's sparse cloud, or its draw (made once per track;
    the renderer forgets the previous draw's GPU copy)."""
    assert scene.sparse is not None  # sample_input ran
    if job.draw is None:
        return scene.sparse
    if scene.drawn is not None and scene.drawn[0] == job.draw:
        return scene.drawn[1]
    if scene.drawn is not None and renderer is not None:
        renderer.forget(scene.drawn[1])
    cloud = draw_cloud(scene.sparse, job.draw, job.eye, scene.colors_for)
    scene.drawn = (job.draw, cloud)
    return cloud


def render_view(
    renderer: Renderer, scene: Scene, job: ViewJob, cfg: GenerateConfig, out: Path, writer: PairWriter | None = None
) -> None:
    """Render one view's input and target and write input, target and mask PNGs."""
    rec = job.record
    cam = camera_of(rec, cfg, scene.center)
    lit = replace(cfg.splat, lighting=True) if rec.lit and not cfg.splat.lighting else None
    cloud = input_cloud(scene, job, renderer)
    density = renderer.density(cloud, cfg.splat)
    sparse = renderer.render_cloud(cloud, cam, lit or cfg.splat, density)
    if scene.target_mesh is not None:
        target = renderer.render_mesh(scene.target_mesh, cam, lit or cfg.splat)
    else:
        assert scene.target_cloud is not None and scene.target_params is not None  # no mesh: a cloud target
        params = replace(scene.target_params, lighting=True) if lit else scene.target_params
        target = renderer.render_cloud(scene.target_cloud, cam, params)
    # the input keeps its alpha, the splat code (a fourth network input; RGB models drop it), and says
    # the density scale its splats were drawn at (the hole fill's radius: splat.fill.edge_px)
    text = {DENSITY_KEY: f"{density:.9g}"}
    images = ((rec.input, sparse.rgba8(), text), (rec.target, target.rgb8(), None), (rec.mask, target.mask8(), None))
    for rel, array, chunks in images:
        if writer is None:
            atomic_write(out / rel, png_bytes(array, chunks))
        else:
            writer.write(out / rel, array, chunks)


# --- worker processes ------------------------------------------------------------------
_WORKER: dict[str, Any] = {}
_SCENE_FILES = itertools.count()  # names of the scene pickles a worker loads (a new name: a new scene)


def _worker_init(gl_threads: int) -> None:
    # Mesa llvmpipe starts one raster thread per core in every context: share the cores
    os.environ.setdefault("LP_NUM_THREADS", str(gl_threads))


def _worker_load(path: str) -> Any:
    """The object pickled at ``path``, read once per worker (a new path: a new object)."""
    if _WORKER.get("path") != path:
        with open(path, "rb") as f:
            _WORKER["object"] = pickle.load(f)
        _WORKER["path"] = path
    return _WORKER["object"]


def pose(subject: Subject, scene: Scene, time: float, cfg: GenerateConfig) -> Scene:
    """``subject`` at ``time``, sampled anew and seen from ``scene``'s centre (a walk's frames share it)."""
    posed = prepare_scene(subject, scene.index, replace(cfg, time=time, time_range=None), scene.record.name)
    posed.center = scene.center
    return posed


def render_posed(
    renderer: Renderer, posed: Scene, jobs: list[ViewJob], cfg: GenerateConfig, out: Path, writer: PairWriter
) -> int:
    """Render ``jobs`` of one posed scene, then free its GPU copies (the next pose is another scene)."""
    for job in jobs:
        render_view(renderer, posed, job, cfg, out, writer)
    writer.flush()
    drawn = posed.drawn[1] if posed.drawn else None
    for obj in (posed.sparse, posed.target_mesh, posed.target_cloud, drawn):
        if obj is not None:
            renderer.forget(obj)  # free its GPU copy now, not at exit
    return len(jobs)


def _worker_pose(task: tuple[str, Scene, list[ViewJob], GenerateConfig, str]) -> int:
    """Pose a subject (from a pickle file) at its jobs' time and render them."""
    subject_path, scene, jobs, cfg, out = task
    subject = _worker_load(subject_path)
    from ..splat.render import get_renderer

    writer = PairWriter()
    try:
        time = jobs[0].record.time
        assert time is not None  # only timed views are posed in a worker
        return render_posed(get_renderer(), pose(subject, scene, time, cfg), jobs, cfg, Path(out), writer)
    finally:
        writer.close()


def _worker_render(task: tuple[str, list[ViewJob], GenerateConfig, str]) -> int:
    """Render a batch of views of one subject (the scene comes from a pickle file)."""
    scene_path, jobs, cfg, out = task
    scene = _worker_load(scene_path)
    from ..splat.render import get_renderer

    renderer = get_renderer()
    writer = PairWriter()
    try:
        for job in jobs:
            render_view(renderer, scene, job, cfg, Path(out), writer)
    finally:
        writer.close()
    return len(jobs)


# --- the job -----------------------------------------------------------------------------
def _check_config(out: Path, cfg: GenerateConfig, subjects: list[SubjectRecord]) -> None:
    """Refuse to mix files of different settings in one folder; remember these settings."""
    want = {"config": cfg.fingerprint(), "subjects": [[s.name, s.kind, s.time, s.up, s.units] for s in subjects]}
    path = out / CONFIG_NAME
    if path.exists():
        try:
            have = json.loads(path.read_text())
        except ValueError:
            have = None
        if have != want:
            raise fail(out, f"holds pairs made with other settings ({CONFIG_NAME} differs); use a new --out")
        return
    atomic_write(path, (json.dumps(want, indent=1, sort_keys=True) + "\n").encode())


def manifest_name(shard: tuple[int, int] | None) -> str:
    return "manifest.json" if shard is None else f"manifest.shard-{shard[0]}-of-{shard[1]}.json"


def generate(
    subjects: Sequence[Subject],
    out: str | os.PathLike[str],
    cfg: GenerateConfig,
    shard: tuple[int, int] | None = None,
    workers: int = 1,
    progress: bool = True,
) -> Manifest:
    """Render the pairs of ``subjects`` (loaded ``assets.Subject`` objects) into ``out``.

    Subjects are sampled and rendered one at a time (memory stays that of one
    scene). Returns the manifest written (``manifest.json``, or the shard's part).
    """
    from tqdm import tqdm

    if shard is not None:
        k, n = shard
        if not (n >= 1 and 1 <= k <= n):
            raise PointliftError(f"--shard must be K/N with 1 <= K <= N, not {k}/{n}")
    if workers < 1:
        raise PointliftError(f"--workers must be at least 1, not {workers}")
    if not subjects:
        raise PointliftError("no subjects given")
    out = Path(out)
    names = unique_names([s.name for s in subjects])
    records = [subject_record(s, names[i], cfg) for i, s in enumerate(subjects)]
    for s in subjects:
        if s.kind in ("mesh", "skinned") and cfg.input_fraction is not None:
            raise fail(
                s.source, f"is a {s.kind}: --input-fraction applies to point clouds; give --input-points N for meshes"
            )
    out.mkdir(parents=True, exist_ok=True)
    for sub in ("input", "target", "mask"):
        (out / sub).mkdir(exist_ok=True)
    _check_config(out, cfg, records)

    per_subject = len(cfg.depths) * cfg.views_per_depth * cfg.frames_per_camera()
    total = len(subjects) * per_subject
    mine = total if shard is None else len(range(shard[0] - 1, total, shard[1]))
    bar = tqdm(total=mine, desc="generate", unit="pair", disable=not progress, dynamic_ncols=True)
    views: list[ViewRecord] = []
    renderer: Renderer | None = None
    pool: ProcessPoolExecutor | None = None
    writer = PairWriter()
    try:
        with tempfile.TemporaryDirectory(prefix=".scenes-", dir=out) as tmp:
            for index, subject in enumerate(subjects):
                scene = open_scene(subject, index, cfg, names[index])
                jobs = plan_views([(names[index], index, scene.center)], cfg)
                jobs = [
                    j for g, j in enumerate(jobs, index * per_subject) if shard is None or g % shard[1] == shard[0] - 1
                ]
                views += [j.record for j in jobs]
                todo = [j for j in jobs if not view_done(out, j.record)]
                bar.update(len(jobs) - len(todo))
                # frames of a walk (--frame-dt) pose the subject at their own time, seen from the same centre
                times = sorted({j.record.time for j in todo}, key=lambda t: -1.0 if t is None else t)
                timed = [t for t in times if t is not None]
                if workers > 1 and len(todo) > 1 and pool is None:
                    pool = _worker_pool(workers)
                if pool is not None and len(timed) > 1:
                    # one pose per camera (--time-range): each worker poses the subject itself
                    groups = [[j for j in todo if j.record.time == t] for t in timed]
                    _pose_parallel(pool, subject, scene, groups, cfg, out, bar, tmp)
                    times = [t for t in times if t is None]
                for time in times:
                    at = [j for j in todo if j.record.time == time]
                    if time is None:
                        sample_input(scene, subject, cfg)
                        posed = scene
                    else:
                        posed = pose(subject, scene, time, cfg)
                    if pool is None or len(at) == 1:
                        if renderer is None:
                            from ..splat.render import get_renderer

                            renderer = get_renderer()
                        bar.update(render_posed(renderer, posed, at, cfg, out, writer))
                    else:
                        _render_parallel(pool, posed, at, cfg, out, workers, bar, tmp)
                    del posed
                del scene
    finally:
        writer.close()
        bar.close()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)

    manifest = Manifest(
        splat=cfg.splat.to_dict(),
        size=[cfg.size, cfg.size],
        fov_y_deg=cfg.fov_y_deg,
        input_points=cfg.input_spec(),
        seed=cfg.seed,
        subjects=records,
        views=views,
    )
    _save_manifest(out, manifest, shard)
    return manifest


def _worker_pool(workers: int) -> ProcessPoolExecutor:
    """``workers`` processes, each with its own EGL context (spawned: a forked GL state is not safe)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    gl_threads = max(1, (os.cpu_count() or 1) // workers)
    return ProcessPoolExecutor(workers, mp.get_context("spawn"), initializer=_worker_init, initargs=(gl_threads,))


def _run_tasks(pool: ProcessPoolExecutor, fn: Any, tasks: list, bar: Any) -> None:
    """Run ``tasks`` on the workers, counting their views on ``bar``. A worker that dies (killed for
    memory, crashed in its GL driver, unable to start) stops the job with one line: a
    multiprocessing.Pool would start another and wait for the lost task for ever."""
    from concurrent.futures import as_completed
    from concurrent.futures.process import BrokenProcessPool

    try:
        for done in as_completed([pool.submit(fn, t) for t in tasks]):
            bar.update(done.result())
    except BrokenProcessPool:
        raise PointliftError(
            "a render worker process died (out of memory, or its GL driver failed); try --workers 1"
        ) from None


def _render_parallel(
    pool: ProcessPoolExecutor,
    scene: Scene,
    todo: list[ViewJob],
    cfg: GenerateConfig,
    out: Path,
    workers: int,
    bar: Any,
    tmp: str,
) -> None:
    """Spread one subject's views over the worker processes (each has its own EGL context).
    A track's frames stay in one batch where they can, so its draw is made once."""
    path = os.path.join(tmp, f"{scene.index}-{next(_SCENE_FILES)}.pkl")
    with open(path, "wb") as f:
        pickle.dump(scene, f, protocol=pickle.HIGHEST_PROTOCOL)
    batch = max(1, min(16, len(todo) // (workers * 4)))
    batch += batch % 2  # the two frames of a stereo or temporal pair share a batch
    tasks = [(path, todo[i : i + batch], cfg, str(out)) for i in range(0, len(todo), batch)]
    _run_tasks(pool, _worker_render, tasks, bar)
    os.remove(path)


def _pose_parallel(
    pool: ProcessPoolExecutor,
    subject: Subject,
    scene: Scene,
    groups: list[list[ViewJob]],
    cfg: GenerateConfig,
    out: Path,
    bar: Any,
    tmp: str,
) -> None:
    """Spread the poses of one subject over the worker processes: one task per time, each worker
    poses and samples the subject itself (with --time-range every camera has its own time)."""
    path = os.path.join(tmp, f"subject-{scene.index}-{next(_SCENE_FILES)}.pkl")
    with open(path, "wb") as f:
        pickle.dump(subject, f, protocol=pickle.HIGHEST_PROTOCOL)
    shell = Scene(scene.record, scene.index, scene.center, None)  # what a worker needs of the scene: no mesh
    _run_tasks(pool, _worker_pose, [(path, shell, g, cfg, str(out)) for g in groups], bar)
    os.remove(path)


def _save_manifest(out: Path, manifest: Manifest, shard: tuple[int, int] | None) -> None:
    if shard is None:
        manifest.save(out)
        return
    data = manifest.to_dict()
    data["shard"] = [shard[0], shard[1]]
    atomic_write(out / manifest_name(shard), (json.dumps(data, indent=1, sort_keys=True) + "\n").encode())


# --- merging shards ----------------------------------------------------------------------
def _load_part(path: Path) -> tuple[dict[str, Any], tuple[int, int] | None]:
    try:
        data = json.loads(path.read_text())
        if data.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"format_version {data.get('format_version')!r}, expected {FORMAT_VERSION}")
        shard = data.pop("shard", None)
        return data, (tuple(shard) if shard else None)
    except (ValueError, TypeError) as exc:
        raise fail(path, f"not a valid manifest ({exc})") from None


def _comparable(key: str, value: Any) -> Any:
    # the same subject may be given by another path on another machine
    if key == "subjects" and isinstance(value, list):
        return [(s.get("name"), s.get("kind"), s.get("time")) for s in value]
    return value


HEADER_KEYS = ("splat", "size", "fov_y_deg", "input_points", "seed", "format_version", "generator", "subjects")


def merge_shards(parts: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str] | None = None) -> Manifest:
    """Join shard manifests into ``out/manifest.json``.

    ``parts``: dataset folders holding ``manifest.shard-K-of-N.json`` files (one
    folder with all shards, or one per machine). With ``out`` other than the one
    folder, images are copied there too. All N shards must be present and agree.
    """
    folders = [Path(p) for p in parts]
    for f in folders:
        if not f.is_dir():
            raise fail(f, "not a folder")
    if out is None and len(folders) > 1:
        raise PointliftError("give --out DIR when merging several folders")
    out = Path(out) if out is not None else folders[0]
    found: dict[int, tuple[Path, dict]] = {}
    count = None
    for folder in folders:
        for path in sorted(folder.iterdir()):
            m = SHARD_MANIFEST.match(path.name)
            if not m:
                continue
            data, _ = _load_part(path)
            k, n = int(m.group(1)), int(m.group(2))
            if count is None:
                count = n
            elif n != count:
                raise fail(path, f"is a part of {n}, others are parts of {count}")
            if k in found:
                raise fail(path, f"shard {k}/{n} also in {found[k][0]}")
            found[k] = (path, data)
    if count is None:
        raise fail(folders[0], "no manifest.shard-K-of-N.json files to merge")
    missing = [k for k in range(1, count + 1) if k not in found]
    if missing:
        raise fail(folders[0], f"missing shard(s) {', '.join(f'{k}/{count}' for k in missing)}")
    first_path, first = found[1]
    for k in range(2, count + 1):
        path, data = found[k]
        for key in HEADER_KEYS:
            if _comparable(key, data.get(key)) != _comparable(key, first.get(key)):
                raise fail(path, f"{key} differs from {first_path.name}: not parts of one job")

    # shard k lists, in the job's canonical order, the views whose place g in it has g % N == k - 1:
    # its i-th view is at g = i * N + k - 1 (whatever the ids' suffixes: pairs, eyes, levels)
    placed, ids = [], set()
    for k in range(1, count + 1):
        path, data = found[k]
        for i, v in enumerate(data["views"]):
            if v["id"] in ids:
                raise fail(path, f"view {v['id']} appears in two shards")
            ids.add(v["id"])
            placed.append((i * count + k - 1, path.parent, v))
    views = [(folder, v) for _, folder, v in sorted(placed, key=lambda t: t[0])]
    out.mkdir(parents=True, exist_ok=True)
    for folder, v in views:
        for key in ("input", "target", "mask"):
            src, dst = folder / v[key], out / v[key]
            if not src.is_file():
                raise fail(src, f"missing (view {v['id']} of {folder})")
            if src.resolve() != dst.resolve():
                dst.parent.mkdir(parents=True, exist_ok=True)
                with atomic_path(dst) as tmp:
                    shutil.copyfile(src, tmp)
    header = {k: first[k] for k in HEADER_KEYS}
    header["subjects"] = [SubjectRecord(**s) for s in first["subjects"]]
    manifest = Manifest(**header, views=[ViewRecord(**v) for _, v in views])
    manifest.save(out)
    return manifest
