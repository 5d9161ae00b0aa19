"""Join datasets into one: ``pointlift join A B --out C``.

Training draws from one dataset folder; pairs rendered with other settings (walking people
posed at their own times, say) live in their own folder, since ``generate`` refuses to mix
settings in one. ``join`` writes a folder whose manifest lists the views of every part and
whose ``input/``, ``target/`` and ``mask/`` hold relative symlinks to the parts' PNGs, so
nothing is copied or rendered twice. The parts must agree on what decides how a view is
drawn and read (splat parameters, image size, field of view), and no person may appear in
two of them (views are named by person). Run ``split`` on the result as on any dataset.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from pathlib import Path

from ..errors import PointliftError, fail
from .manifest import Manifest

SHARED = ("splat", "size", "fov_y_deg")
"""Manifest fields every part must agree on."""


def join(parts: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str]) -> Manifest:
    """Write the joined dataset ``out``; returns its manifest."""
    if len(parts) < 2:
        raise PointliftError("join needs at least two datasets")
    folders = [Path(p) for p in parts]
    out = Path(out)
    if out.resolve() in {f.resolve() for f in folders}:
        raise fail(out, "is one of the datasets to join (give another --out)")
    manifests = [Manifest.load(f) for f in folders]
    first = manifests[0]
    for folder, m in zip(folders[1:], manifests[1:], strict=True):
        for key in SHARED:
            if getattr(m, key) != getattr(first, key):
                raise fail(folder, f"its {key} differs from {folders[0]}'s: datasets drawn alike only")
    owner: dict[str, Path] = {}
    for folder, m in zip(folders, manifests, strict=True):
        for s in m.subjects:
            if s.name in owner:
                raise fail(folder, f"person {s.name!r} is in {owner[s.name]} too")
            owner[s.name] = folder
    for d in ("input", "target", "mask"):
        (out / d).mkdir(parents=True, exist_ok=True)
    root = out.resolve()
    for folder, m in zip(folders, manifests, strict=True):
        source_root = folder.resolve()
        for v in m.views:
            for rel in (v.input, v.target, v.mask):
                link, source = out / rel, folder / rel
                if not source.is_file():
                    raise fail(source, "missing (the dataset is incomplete)")
                target = os.path.relpath(source_root / rel, (root / rel).parent)
                if link.is_symlink() and os.readlink(link) == target:
                    continue
                if link.exists() or link.is_symlink():
                    link.unlink()
                os.symlink(target, link)
    points = [m.input_points for m in manifests]
    joined = dataclasses.replace(
        first,
        input_points=points[0] if all(p == points[0] for p in points) else {"parts": points},
        subjects=[s for m in manifests for s in m.subjects],
        views=[v for m in manifests for v in m.views],
    )
    joined.save(out)
    return joined
