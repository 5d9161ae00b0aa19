"""`pointlift generate`: training pairs (sparse splat input, dense target, mask) of subjects."""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from ..assets.sample import DEFAULT_CLOUD_FRACTION, DEFAULT_MESH_POINTS
from ..config_cli import add_config_arguments, config_from_args, option
from ..errors import PointliftError
from .options import add_subject_options, subject_options

HELP = "render training pairs (sparse splat input, dense target, mask) of people at 1-6 m"

EPILOG = f"""\
Each subject (a .ply cloud or mesh, .pcd cloud, .obj, .glb/.gltf, skinned glTF, or a
folder of PLY/PCD frames; --up and --units apply to every subject) is seen from --views-per-depth cameras on a ring at each depth, at a
random azimuth and elevation around its centre. The input is the sparse cloud
(--input-points surface samples of a mesh, default {DEFAULT_MESH_POINTS}; --input-fraction of a
cloud's points, default {DEFAULT_CLOUD_FRACTION:g}) splatted with the SplatParams; the target is the full
textured mesh (or dense cloud) from the same camera. Writes DIR/manifest.json and
DIR/{{input,target,mask}}/<subject>_d<depth>_<n>.png. The same command gives
byte-identical files; re-running resumes.

Split the work: run `--shard 1/3`, `--shard 2/3`, `--shard 3/3` (any machines), then
`pointlift merge DIR` (or `pointlift merge PART... --out DIR`).

example:
  pointlift generate person.glb scan.ply --out pairs --views-per-depth 100 --size 256
"""


def _shard(text: str) -> tuple[int, int]:
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected K/N such as 1/4, not {text!r}") from None
    if not (n >= 1 and 1 <= k <= n):
        raise argparse.ArgumentTypeError(f"need 1 <= K <= N, not {text!r}")
    return k, n


@dataclass
class GenerateJob:
    """What to render and where (``GenerateConfig`` says how: it decides the pixels)."""

    subjects: list = option(positional=True, nargs="+", metavar="SUBJECT")
    """Human sources (files or folders)."""
    out: str = option(metavar="DIR")
    """Dataset folder (created; resumed if it exists)."""
    shard: tuple | None = option(None, parse=_shard, metavar="K/N")
    """Render only the K-th of N parts of the views."""
    workers: int = option(1, metavar="N")
    """Render in N processes, each with its own GL context: a subject's views spread over them, and
    with ``--time-range`` (a pose per camera) each process poses the subject at its views' time."""
    progress: bool = True
    """Show a progress bar (``--no-progress``: none)."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ..data.generate import GenerateConfig

    p.epilog = EPILOG
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    add_config_arguments(p, GenerateJob)
    add_config_arguments(p, GenerateConfig)
    add_subject_options(p)


def run(args: argparse.Namespace) -> int:
    from ..assets import load_subject
    from ..data.generate import GenerateConfig, generate
    from ..splat.params import SplatParams

    if args.seed < 0:
        raise PointliftError(f"--seed must be non-negative, not {args.seed}")
    job = config_from_args(GenerateJob, args)
    splat = SplatParams.load(args.splat) if isinstance(args.splat, str) else args.splat
    cfg = config_from_args(GenerateConfig, args, depths=tuple(args.depths), splat=splat)
    subjects = [load_subject(s, **subject_options(args)) for s in job.subjects]
    manifest = generate(subjects, job.out, cfg, shard=job.shard, workers=job.workers, progress=job.progress)
    part = "" if job.shard is None else f" (shard {job.shard[0]}/{job.shard[1]})"
    print(f"{len(manifest.views)} pairs of {len(manifest.subjects)} subject(s) in {job.out}{part}")
    return 0
