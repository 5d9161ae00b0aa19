"""Split a dataset by person: ``python -m pointlift.data.split DATA --test a,b``.

Writes ``DATA.trainval`` (everyone else: training and validation people) and
``DATA.test`` (only the named people), each a manifest over the same PNGs
(symlinked folders), so nothing is rendered twice and no test person's view can
reach training.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

from ..errors import PointliftError
from .manifest import Manifest


def split(data: Path, test: set[str]) -> dict[str, Manifest]:
    full = Manifest.load(data)
    unknown = test - {s.name for s in full.subjects}
    if unknown:
        raise PointliftError(f"{data}: no subject(s) {', '.join(sorted(unknown))} in the manifest")
    parts = {}
    for name, keep in (("trainval", lambda s: s not in test), ("test", lambda s: s in test)):
        folder = Path(f"{data}.{name}")
        folder.mkdir(exist_ok=True)
        for d in ("input", "target", "mask"):
            if not (folder / d).exists():
                os.symlink(Path("..") / data.name / d, folder / d)
        part = dataclasses.replace(full, subjects=[s for s in full.subjects if keep(s.name)],
                                   views=[v for v in full.views if keep(v.subject)])
        part.save(folder)
        parts[name] = part
    return parts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pointlift.data.split", description=__doc__.splitlines()[0])
    ap.add_argument("data", type=Path, help="dataset folder written by `pointlift generate`")
    ap.add_argument("--test", required=True, help="comma-separated test people (subject names)")
    args = ap.parse_args(argv)
    try:
        parts = split(args.data.absolute(), set(args.test.split(",")))
    except PointliftError as exc:
        print(f"split: error: {exc}", file=sys.stderr)
        return 2
    for name, part in parts.items():
        print(f"{args.data}.{name}: {len(part.views)} views of {len(part.subjects)} people")
    return 0


if __name__ == "__main__":
    sys.exit(main())
