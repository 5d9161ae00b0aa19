"""`pointlift join`: several datasets as one (symlinked PNGs, one manifest)."""

from __future__ import annotations

import argparse

HELP = "join datasets drawn alike (same splat, size, FOV; other people) into one folder of symlinks"

EPILOG = """\
example:
  pointlift generate people/* --out still --pair-step 2
  pointlift generate walker.glb --out walking --pair-step 2 --frame-dt 0.0139 --time-range 0,1.2
  pointlift join still walking --out pairs && pointlift split pairs --test bob
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.epilog = EPILOG
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.add_argument("parts", nargs="+", metavar="DATA", help="dataset folders written by `pointlift generate`")
    p.add_argument("--out", required=True, metavar="DIR", help="the joined dataset folder (created or updated)")


def run(args: argparse.Namespace) -> int:
    from ..data.join import join

    manifest = join(args.parts, args.out)
    print(f"{args.out}: {len(manifest.views)} views of {len(manifest.subjects)} people from {len(args.parts)} datasets")
    return 0
