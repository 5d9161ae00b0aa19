"""What the splat pass alone scores against the target, per splat shape and size, per density.

At 10 k points a splat seen from 1 m is tens of pixels wide: where the surface turns away, the
squares reach past the person's outline, and the depth test keeps what they cover. This measures
that trade without any network: the raw input (the viewer's image when the network is off, and
the network's input) of held-out people at 10 k, 30 k, 100 k and 300 k points, drawn with the
default law as squares and disks at several scales (``SplatParams.shape`` / ``.scale``), scored
against the dense target (L1, 1-SSIM, ST-LPIPS), beside the share of the person's pixels left
uncovered (holes) and the splat pixels outside the person (spill, over the person's pixels).

One row is an oracle, not a drawing: the default input with its pixels outside the person's
outline turned to background. It says how much of the input's error is spill alone.

Views: POINTLIFT_SHAPE_VIEWS per depth and person (default 2: 96 views per variant at 720²;
1 at 64² with POINTLIFT_BENCH_QUICK=1); people: TEST of _variants.py plus f_young_african_curvy.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from _variants import QUICK, REPO, _path, pl, splat_tag

from pointlift.evaluate import density_key

PEOPLE = ["m_young_caucasian_tall", "f_young_african_curvy", "anny_m_young_african_muscular"]
LEVELS = [10_000, 30_000, 100_000, 300_000]
VARIANTS = {  # name -> SplatParams fields over the defaults
    "square x1 (default)": {},
    "square x0.85": {"scale": 0.85},
    "square x0.7": {"scale": 0.7},
    "disk x1": {"shape": "disk"},
    "disk x0.85": {"shape": "disk", "scale": 0.85},
}
ORACLE = "square x1, cut to the outline (oracle)"
METRICS = ["l1", "ssim", "stlpips_alex"]


def _render(work: Path, name: str, fields: dict) -> Path:
    size, views = ("64", "1") if QUICK else ("720", os.environ.get("POINTLIFT_SHAPE_VIEWS", "2"))
    out = work / f"{size}_{views}" / f"{name.split(' (')[0].replace(' ', '_')}_{splat_tag(fields)}"
    params = out.with_suffix(".json")
    params.parent.mkdir(parents=True, exist_ok=True)
    params.write_text(json.dumps(fields))
    pl("generate", *map(_path, PEOPLE), "--out", str(out), "--size", size, "--views-per-depth", views,
       "--seed", "1", "--points-levels", ",".join(map(str, LEVELS)), "--splat", str(params))  # fmt: skip
    return out


def _score(folder: Path, oracle: bool = False) -> dict[int, dict[str, float]]:
    import torch

    from pointlift.data.dataset import PairDataset
    from pointlift.nn import metrics
    from pointlift.splat.fit import coverage_spill

    fns = {n: metrics.get(n) for n in METRICS}
    pairs = PairDataset(folder, None, channels=4)
    per: dict[int, dict[str, list[float]]] = {}
    with torch.no_grad():
        for i, view in enumerate(pairs.views):
            s = pairs[i]
            x, y = s["input"][None], s["target"][None]
            person = s["mask"][None] > 0.5
            covered = x[:, 3:4] > 0.01  # the splat code is 0 only where no splat was drawn
            rgb = x[:, :3]
            if oracle:  # background outside the person's outline
                rgb = torch.where(person, rgb, torch.ones_like(rgb))
            r = per.setdefault(view.points, {k: [] for k in [*METRICS, "holes", "spill"]})
            for n, fn in fns.items():
                r[n].append(float(fn(rgb, y)[0]))
            coverage, spill = coverage_spill(covered[0, 0].numpy(), person[0, 0].numpy())
            r["holes"].append(1.0 - coverage)
            r["spill"].append(spill)
    return {p: {k: float(np.mean(v)) for k, v in r.items()} for p, r in per.items()}


def run() -> dict:
    work = REPO / ".cache/bench_splat_shape"
    folders = {name: _render(work, name, fields) for name, fields in VARIANTS.items()}
    scores = {name: _score(folder) for name, folder in folders.items()}
    default = next(iter(VARIANTS))
    scores[ORACLE] = _score(folders[default], oracle=True)
    rows, absolute = [], []
    for name, by_level in scores.items():
        row: dict = {"input drawn as": name}
        for metric, label in (("ssim", "1-SSIM"), ("stlpips_alex", "ST-LPIPS"), ("l1", "L1")):
            for p in LEVELS:
                row[f"{label} {density_key(p)} ×default"] = round(by_level[p][metric] / scores[default][p][metric], 3)
        rows.append(row)
        absolute.append(
            {"input drawn as": name}
            | {f"holes {density_key(p)} %": round(100 * by_level[p]["holes"], 2) for p in LEVELS}
            | {f"spill {density_key(p)} %": round(100 * by_level[p]["spill"], 1) for p in LEVELS}
            | {f"1-SSIM {density_key(p)}": round(by_level[p]["ssim"], 4) for p in LEVELS}
        )
    n_views = len(json.loads((folders[default] / "manifest.json").read_text())["views"])
    return {
        "name": "splat_shape",
        "title": "The splat pass alone against the target: splat shape and scale per density (no network)",
        "rows": rows,
        "tables": [{"title": "holes, spill (both over the person's pixels) and absolute 1-SSIM", "rows": absolute}],
        "notes": [
            f"raw splat input vs the dense target on {n_views // len(LEVELS)} views per density of {', '.join(PEOPLE)} "
            f"(1, 2, 3, 6 m; seed 1, the cameras of the density set), every view at every density; the default law "
            f"(density-scaled), true normals, lighting off; columns: the variant's mean / the default drawing's",
            "scale multiplies the law's size (SplatParams.scale); a disk is the square's inscribed circle (the same "
            "edge length as diameter); the oracle row is not drawable: it needs the outline the network has to infer",
        ],
    }
