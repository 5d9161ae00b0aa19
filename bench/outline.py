"""Outline-loss ablation: what weighting the raw input's silhouette error buys at low density.

At 10 k points the density-aware squares are tens of pixels wide and spill past the person's
outline: about a tenth of the person's area, and half of the input's structural error (cutting the
input to the true outline, an oracle, scores 1-SSIM 0.47x the input at 10 k). In the whole-crop
loss that band is a few per cent of the pixels. ``--outline W`` adds W x ``outline_loss``: the L1
over the pixels where the splats and the target's person disagree (spill and holes) and a band of
``OUTLINE_BAND`` pixels around them, averaged over the crop (a region-averaged term without the
band drew a colour fringe beside the outline, where it did not look, and cost the dense clouds).
This ablation trains the default design with the default model's loss (scripts/train_default.sh)
with and without the term, the same budget from the same start (the shipped default model), the
same pairs, seed and crops, scored by `pointlift eval` on held-out people (`_variants.py`); without
the term it is bench/code.py's RGB row, the same recipe.

Data and evaluation sets: POINTLIFT_OUTLINE_DATA / POINTLIFT_OUTLINE_EVAL, else generated once
into .cache/bench_outline. Budget: POINTLIFT_OUTLINE_STEPS (default 900; 4 with
POINTLIFT_BENCH_QUICK=1); density views scored: POINTLIFT_OUTLINE_VIEWS (default all); weights:
POINTLIFT_OUTLINE_W (default 10: the term is then about a sixth of the default loss on the
shipped model's crops). Validation and monitored people: POINTLIFT_OUTLINE_VAL / POINTLIFT_OUTLINE_MONITOR.
"""

from __future__ import annotations

import os
from pathlib import Path

from _variants import REPO, script_default, train_designs


def outline_error(model: Path, density: Path, views: int | None) -> dict[str, float]:
    """The term itself on the evaluation views (``pointlift eval``'s choice of ``views``): per input
    density, mean ``outline_loss`` of the model's output / of the raw input. Below 1: less spill
    and fewer holes; above: the model adds error at the outline (e.g. a coloured fringe)."""
    import onnxruntime as ort

    from pointlift.data.dataset import PairDataset
    from pointlift.data.manifest import Manifest
    from pointlift.evaluate import choose_units, density_key
    from pointlift.export import run_onnx
    from pointlift.model_meta import data_channels, read_metadata
    from pointlift.nn.losses import outline_loss
    from pointlift.splat.params import SplatParams

    meta = read_metadata(model)
    pairs = PairDataset(density, None, channels=data_channels(meta))
    background = tuple(SplatParams.from_dict(Manifest.load(density).splat).background)
    sess = ort.InferenceSession(str(model), providers=["CPUExecutionProvider"])
    sums: dict[int, list[float]] = {}  # per input density (points)
    for i in (i for u in choose_units(pairs.views, views) for i in u):
        s = pairs[i]
        x, y, m = s["input"][None], s["target"][None], s["mask"][None]
        out = run_onnx(sess, x, meta, s["depth"])[:, :3]
        acc = sums.setdefault(pairs.views[i].points, [0.0, 0.0])
        acc[0] += float(outline_loss(out, y, x, m, background))
        acc[1] += float(outline_loss(x[:, :3], y, x, m, background))
    return {density_key(p): round(a / b, 3) for p, (a, b) in sorted(sums.items())}


def run() -> dict:
    from pointlift.nn.losses import OUTLINE_BAND

    loss = script_default("LOSS")  # the default model's loss
    weights = [float(w) for w in os.environ.get("POINTLIFT_OUTLINE_W", "10").split(",")]
    designs: dict[str, tuple] = {"default loss": ("rgb_default", {}, "--loss", loss)}
    for w in weights:
        designs[f"+ outline x{w:g}"] = (f"outline{w:g}_band{OUTLINE_BAND}", {}, "--loss", loss, "--outline", f"{w:g}")
    work = REPO / ".cache/bench_outline"
    rows, ctx = train_designs("POINTLIFT_OUTLINE", work, designs)
    for row, run_dir in zip(rows, ctx["runs"]):
        errors = outline_error(run_dir / "model.onnx", ctx["eval"] / "density", ctx["views"])
        row |= {f"outline error {level} ×input": ratio for level, ratio in errors.items()}
    return {
        "name": "outline",
        "title": "Outline-loss ablation: the default loss with and without the outline term, ST-LPIPS and 1-SSIM per density",
        "rows": rows,
        "notes": [
            f"fast net (default design), {ctx['steps']} steps of batch 8 at 128 px crops, loss {loss} "
            f"(scripts/train_default.sh), temporal weight 0.5, from the shipped default model, same seed, data "
            f"{ctx['data']}; scored by pointlift eval (onnxruntime) on {ctx['subjects']}",
            f"+ outline xW: W x mean over the crop of |output - target| where the input's splats and the target's person "
            f"disagree and {OUTLINE_BAND} px around (outline_loss). ST-LPIPS and 1-SSIM columns: model / raw input per input density (lower is "
            "better); flicker: twarp(output) / twarp(input) on an orbit of 0.5 deg per frame",
            "outline error: mean outline_loss of the model / of the raw input, on the same density views",
            "the default-loss row is the recipe of bench/code.py's RGB row (the same flags, pairs, seed and views)",
            "train s: read with care where rows were not trained side by side (the term itself adds one masked L1 "
            "per step to a loss with ST-LPIPS in it)",
        ],
    }
