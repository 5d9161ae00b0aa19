"""Outline-loss ablation: what weighting the raw input's silhouette error buys at low density.

At 10 k points the density-aware squares are tens of pixels wide and spill past the person's
outline: about a tenth of the person's area, and half of the input's structural error (cutting the
input to the true outline, an oracle, scores 1-SSIM 0.47x the input at 10 k). In the whole-crop
loss that band is a few per cent of the pixels. ``--outline W`` adds W x ``outline_loss``: the L1
over the pixels where the splats and the target's person disagree (spill and holes), averaged
over that region alone. This ablation trains the default design with the default model's loss
(scripts/train_default.sh) with and without the term, the same budget from the same start (the
shipped default model), the same pairs, seed and crops, scored by `pointlift eval` on held-out
people (`_variants.py`); without the term it is bench/code.py's RGB row, the same recipe.

Data and evaluation sets: POINTLIFT_OUTLINE_DATA / POINTLIFT_OUTLINE_EVAL, else generated once
into .cache/bench_outline. Budget: POINTLIFT_OUTLINE_STEPS (default 900; 4 with
POINTLIFT_BENCH_QUICK=1); density views scored: POINTLIFT_OUTLINE_VIEWS (default all); weights:
POINTLIFT_OUTLINE_W (default 0.25: the term is then about half the default loss on the shipped
model's crops). Validation and monitored people: POINTLIFT_OUTLINE_VAL / POINTLIFT_OUTLINE_MONITOR.
"""

from __future__ import annotations

import os

from _variants import REPO, script_default, train_designs


def run() -> dict:
    loss = script_default("LOSS")  # the default model's loss
    weights = [float(w) for w in os.environ.get("POINTLIFT_OUTLINE_W", "0.25").split(",")]
    designs: dict[str, tuple] = {"default loss": ("rgb_default", {}, "--loss", loss)}
    for w in weights:
        designs[f"+ outline x{w:g}"] = (f"outline{w:g}", {}, "--loss", loss, "--outline", f"{w:g}")
    rows, ctx = train_designs("POINTLIFT_OUTLINE", REPO / ".cache/bench_outline", designs)
    return {
        "name": "outline",
        "title": "Outline-loss ablation: the default loss with and without the outline term, ST-LPIPS and 1-SSIM per density",
        "rows": rows,
        "notes": [
            f"fast net (default design), {ctx['steps']} steps of batch 8 at 128 px crops, loss {loss} "
            f"(scripts/train_default.sh), temporal weight 0.5, from the shipped default model, same seed, data "
            f"{ctx['data']}; scored by pointlift eval (onnxruntime) on {ctx['subjects']}",
            "+ outline xW: W x mean |output - target| over the pixels where the input's splats and the target's person "
            "disagree (outline_loss). ST-LPIPS and 1-SSIM columns: model / raw input per input density (lower is "
            "better); flicker: twarp(output) / twarp(input) on an orbit of 0.5 deg per frame",
            "the default-loss row is the recipe of bench/code.py's RGB row (the same flags, pairs, seed and views)",
        ],
    }
