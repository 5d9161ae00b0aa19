"""`pointlift fit-size`: calibrate the splat size law (poly, paper eqs. 2-3).

Automatic: `pointlift fit-size SUBJECT --out params.json` takes a sparse cloud
of the subject (N surface samples of a mesh, or a fraction of a cloud), and at
each camera distance finds the smallest world size whose splats cover the dense
target (the mesh outline, or the full cloud splatted with --target-splat) to
--coverage at every view, then fits size = c + d*x + e*x^2 to those sizes and
prints a table (size, coverage, spill, and the same for the fitted law).
The sizes are found with flat squares; the law's columns draw it as the params
say (bent splats by default: less spill, and the holes bending leaves on thin
parts, which no larger size closes).
Normal-facing splats are culled on back faces, so for them the outline's
back-facing pixels (thin cloth seen from inside) are left out ("back %").
The fitted params record the sparse cloud's point spacing (``spacing``), so the
law serves other densities too: a cloud of spacing s draws at size x s / spacing
(--splat params with spacing 0 keep density scaling off: absolute sizes).

Judged: `pointlift fit-size --samples samples.csv --out params.json` fits
(distance, size) pairs a person chose (the viewer's ?calibrate=1 mode saves
the same CSV); the clamp range is the judged range.

Examples:
  pointlift fit-size person.obj --points 10000 --out p10k.json --plot p10k.png
  pointlift fit-size scan.ply --fraction 0.1 --orient camera --out p.json
  pointlift fit-size --samples judged.csv --out p.json --plot p.png
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from ..assets.sample import DEFAULT_CLOUD_FRACTION, DEFAULT_MESH_POINTS
from ..config_cli import add_config_arguments, config_from_args, option
from ..splat.fit import DEFAULT_COVERAGE
from ..errors import PointliftError, fail
from .options import add_subject_options, subject_options

if TYPE_CHECKING:
    from ..assets.types import Mesh, PointCloud
    from ..splat.params import SplatParams

HELP = "fit the splat size law: automatically from coverage of a subject, or from judged samples"


@dataclass(kw_only=True)
class FitSizeConfig:
    """``pointlift fit-size``'s settings (its flags, ``pointlift.config_cli``)."""

    subject: str | None = option(None, positional=True, nargs="?", metavar="CLOUD|SUBJECT")
    """A point cloud (PLY, PCD) or mesh (OBJ, GLB, PLY with faces) for the automatic fit."""
    samples: str | None = option(None, metavar="CSV")
    """Fit judged (distance, size) pairs from a CSV file with a 'distance,size' header (metres)."""
    out: str = option(metavar="PARAMS.json")
    """Where to write the fitted SplatParams."""
    plot: str | None = option(None, metavar="PNG")
    """Also write a plot: samples and fitted curve (+ coverage and spill)."""
    points: int | None = option(None, metavar="N", group="density", show_default=f"{DEFAULT_MESH_POINTS} for a mesh")
    """Sparse density: N points."""
    fraction: float | None = option(
        None, metavar="F", group="density", show_default=f"{DEFAULT_CLOUD_FRACTION:g} for a cloud"
    )
    """Sparse density: fraction of a cloud's points."""
    depths: str = option("0.5:8:0.5", metavar="START:STOP:STEP|LIST")
    """Camera distances in metres."""
    size: int = option(256, metavar="PX")
    """Square image size."""
    views: int = option(4, metavar="N")
    """Azimuths per distance, evenly spaced."""
    elevation: float = option(0.0, metavar="DEG")
    """Camera elevation."""
    coverage: float = DEFAULT_COVERAGE
    """Fraction of the target's pixels the splats must cover at every view."""
    envelope: bool = False
    """Lift the fitted curve above every per-distance size (coverage met at each, more spill)."""
    splat: str | None = option(None, metavar="PARAMS.json", show_default="defaults")
    """SplatParams giving shape, orientation and the other fields of the result."""
    orient: Literal["normal", "camera"] | None = None
    """Override the splat orientation."""
    target_splat: str | None = option(None, metavar="PARAMS.json", show_default="defaults")
    """Cloud subjects: the size law the full cloud is splatted with as the target."""
    write_samples: str | None = option(None, metavar="CSV")
    """Automatic fit: also write the (distance, size) pairs found."""
    time: float | None = option(None, metavar="T", show_default="rest pose / first frame")
    """Animated subjects and sequences: the time (s) to fit on."""
    seed: int = 0
    """Seed of the sampling and of the azimuth offset."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.split("\n\n", 1)[1].strip() if __doc__ else HELP
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    add_config_arguments(p, FitSizeConfig)
    add_subject_options(p)


def run(ns: argparse.Namespace) -> int:
    from ..atomic import atomic_write
    from ..splat.fit import describe_law, fit_law
    from ..splat.fit_io import plot_fit, read_samples
    from ..splat.params import SplatParams

    args = config_from_args(FitSizeConfig, ns)
    if (args.samples is None) == (args.subject is None):
        raise PointliftError("give a CLOUD|SUBJECT for the automatic fit or --samples CSV, not both or neither")
    base = SplatParams.load(args.splat) if args.splat else SplatParams()
    if args.orient:
        base = replace(base, orient=args.orient)

    if args.samples:
        samples = read_samples(args.samples)
        try:
            law = fit_law(samples, base=base)
        except ValueError as exc:
            raise fail(args.samples, str(exc)) from None
        print(f"{len(samples)} judged samples, {samples[:, 0].min():g}-{samples[:, 0].max():g} m")
        print(f"{'dist m':>8} {'size mm':>8} {'fit mm':>8}")
        for x, s in samples:
            print(f"{x:8.3f} {s * 1e3:8.3f} {law.size(x) * 1e3:8.3f}")
        results, title = None, f"judged: {Path(args.samples).name}"
    else:
        samples, results, law, title = _automatic(args, base, subject_options(ns))

    print(describe_law(law))
    atomic_write(args.out, json.dumps(law.to_dict(), indent=2, sort_keys=True) + "\n", mkdir=True)
    print(f"wrote {args.out}")
    if args.plot:
        plot_fit(args.plot, samples, law, results, title=title, coverage=None if results is None else args.coverage)
        print(f"wrote {args.plot}")
    return 0


def _load(path: str, time: float | None, options: dict) -> Mesh | PointCloud:
    """The subject's Mesh (posed at ``time`` when skinned) or, for clouds, its PointCloud."""
    from ..assets import load_subject

    subject = load_subject(path, **options)
    found: Mesh | PointCloud | None = subject.mesh(time=time)
    if found is None:
        found = subject.cloud(time=time)
    if found is None:
        raise fail(path, "holds neither a mesh nor a point cloud")
    return found


def _automatic(args: FitSizeConfig, base: SplatParams, options: dict) -> tuple:
    import numpy as np
    from tqdm import tqdm

    from ..assets.sample import sparse_input
    from ..assets.types import Mesh, PointCloud, center_of
    from ..data.cameras import ring_camera
    from ..splat.fit import FacingMesh, auto_fit, format_table, parse_depths
    from ..splat.fit_io import write_samples
    from ..splat.params import SplatParams
    from ..splat.render import get_renderer

    depths = parse_depths(args.depths)
    if not 0 < args.coverage <= 1:
        raise PointliftError(f"--coverage {args.coverage}: must be in (0, 1]")
    if args.size < 16 or args.size > 4096:
        raise PointliftError(f"--size {args.size}: must be 16-4096 px")
    if args.views < 1:
        raise PointliftError(f"--views {args.views}: must be at least 1")
    assert args.subject is not None  # run() checked: a subject or --samples
    subject = _load(args.subject, args.time, options)
    if isinstance(subject, Mesh):
        if args.fraction is not None:
            raise fail(args.subject, "--fraction needs a cloud; give --points N for a mesh")
        sparse = sparse_input(subject, points=args.points, seed=args.seed)
        positions = np.concatenate([p.positions for p in subject.parts])
        density = f"{len(sparse)} surface samples of the mesh"
    elif isinstance(subject, PointCloud):
        sparse = sparse_input(subject, points=args.points, fraction=args.fraction, seed=args.seed)
        positions = subject.positions
        density = f"{len(sparse)} of the cloud's {len(subject)} points"
    else:
        raise fail(args.subject, "holds neither a mesh nor a point cloud")
    target_law = SplatParams.load(args.target_splat) if args.target_splat else SplatParams()

    renderer = get_renderer()
    centre = center_of(positions)
    offset = float(np.random.default_rng(args.seed).uniform(0, 360 / args.views))
    azimuths = [offset + k * 360 / args.views for k in range(args.views)]
    cameras = {d: [ring_camera(centre, d, az, args.elevation, args.size, args.size) for az in azimuths] for d in depths}
    if isinstance(subject, Mesh):
        # normal-facing splats cannot fill back faces: cover only what faces the camera
        facing = FacingMesh(subject)
        outlines, targets = {}, {}
        for d, cams in cameras.items():
            pairs = [facing.masks(renderer, c) for c in cams]
            outlines[d] = [o for o, _ in pairs]
            targets[d] = [f if base.orient == "normal" else o for o, f in pairs]
    else:
        dense = replace(target_law, lighting=False, orient=base.orient)
        targets = {d: [renderer.render_cloud(subject, c, dense).mask for c in cams] for d, cams in cameras.items()}
        outlines = targets
    print(
        f"{args.subject}: {density}, {len(depths)} distances x {args.views} views at {args.size}² px, "
        f"coverage >= {100 * args.coverage:g} %, {base.orient}-facing {base.shape}s"
        + (" (sizes found flat, the law drawn bent)" if base.bend and base.orient == "normal" else "")
    )
    with tqdm(desc="fit-size", unit="render", leave=False) as bar:
        results, law = auto_fit(
            sparse,
            targets,
            cameras,
            lambda cloud, cam, p: renderer.render_cloud(cloud, cam, p).mask,
            params=base,
            coverage=args.coverage,
            progress=bar.update,
            outlines=outlines,
            envelope=args.envelope,
        )
    print(format_table(results))
    if law.spacing > 0:
        print(
            f"point spacing of the sparse cloud: {law.spacing * 1e3:.2f} mm (recorded as the law's spacing: "
            "clouds of spacing s draw at the law's size x s / spacing)"
        )
    short = [r.depth for r in results if not r.reached]
    if short:
        print(f"warning: coverage {100 * args.coverage:g} % not reached at {', '.join(f'{d:g}' for d in short)} m")
    samples = np.array([(r.depth, r.size) for r in results])
    if args.write_samples:
        write_samples(args.write_samples, samples)
    title = f"{Path(args.subject).name}: {len(sparse)} points, {args.size}² px"
    return samples, results, law, title
