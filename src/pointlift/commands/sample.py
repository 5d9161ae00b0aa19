"""`pointlift sample`: a mesh, skinned body (at a time) or cloud -> a coloured PLY with normals."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ..assets.sample import DEFAULT_CLOUD_FRACTION, DEFAULT_MESH_POINTS
from ..errors import PointliftError, fail

if TYPE_CHECKING:
    from ..assets.types import Mesh, PointCloud
from .options import add_subject_options, subject_options

HELP = "sample a subject (mesh, skinned body at --time, cloud, PLY sequence) to a coloured PLY"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "subject",
        metavar="SUBJECT",
        help="a .ply, .pcd, .obj, .glb or .gltf file, a folder holding one, or a folder of PLY/PCD frames",
    )
    size = p.add_mutually_exclusive_group()
    size.add_argument(
        "--points",
        type=int,
        metavar="N",
        help=f"number of points (meshes: surface samples, default {DEFAULT_MESH_POINTS}; clouds: a random subset)",
    )
    size.add_argument(
        "--fraction",
        type=float,
        metavar="F",
        help=f"fraction of the dense points (clouds: of their points, default "
        f"{DEFAULT_CLOUD_FRACTION}; meshes: F x vertex count surface samples)",
    )
    p.add_argument(
        "--colors",
        choices=("footprint", "point"),
        default="footprint",
        help="a mesh sample's colour: its texture averaged over its share of the surface, or the texel at the point "
        "(default: %(default)s; a cloud's points keep their own)",
    )
    p.add_argument("--out", required=True, metavar="CLOUD.ply", help="output PLY (written atomically)")
    p.add_argument(
        "--time",
        type=float,
        default=None,
        metavar="T",
        help="animation time in seconds (skinned: looped over the clip; sequences: the frame "
        "at T); default: rest pose / first frame",
    )
    p.add_argument("--clip", default=None, metavar="NAME", help="animation clip by name or index (default: the first)")
    p.add_argument("--seed", type=int, default=0, help="random seed (same seed, same file)")
    p.add_argument("--ascii", action="store_true", help="write ascii PLY instead of binary little-endian")
    add_subject_options(p)


def run(args: argparse.Namespace) -> int:
    from ..assets import load_subject, sparse_input, write_ply

    if args.points is not None and args.points <= 0:
        raise PointliftError(f"--points must be positive, not {args.points}")
    if args.fraction is not None and not 0 < args.fraction <= 1:
        raise PointliftError(f"--fraction must be in (0, 1], not {args.fraction}")
    subject = load_subject(args.subject, **subject_options(args))
    dense: Mesh | PointCloud | None = subject.cloud(args.time) if subject.kind in ("cloud", "sequence") else None
    if dense is None:
        dense = subject.mesh(args.time, args.clip)
    if dense is None:
        raise fail(args.subject, "holds neither a mesh nor a point cloud")
    cloud = sparse_input(dense, points=args.points, fraction=args.fraction, seed=args.seed, colors=args.colors)
    write_ply(cloud, args.out, encoding="ascii" if args.ascii else "binary_little_endian")
    print(f"{args.out}: {len(cloud)} points from {subject.name} ({subject.kind})")
    return 0
