"""Structure-loss ablation: what a 1-SSIM term in the training loss buys in 1-SSIM and costs in ST-LPIPS.

At 10 k points the input is a mosaic of flat squares tens of pixels wide. Blurring the covered
pixels alone (a fixed filter, no network) scores 1-SSIM 0.91x the input at 10 k but ST-LPIPS
1.13x: structure and perception pull apart there, and the default loss (ST-LPIPS + L1) chooses
perception, keeping the blocks (its 1-SSIM stays at ~0.98x). (The blur: a 3 px Gaussian over the
covered pixels, weighted by coverage, on the 48 views at 10 k of the density set, measured once.) This ablation weighs a 1-SSIM term
(`--loss stlpips_alex+l1:1+ssim:W`) against the default loss: the default design, the same budget
from the same start (the shipped default model), the same pairs, seed and crops, scored by
`pointlift eval` on held-out people (`_variants.py`).

Data and evaluation sets: POINTLIFT_LOSS_DATA / POINTLIFT_LOSS_EVAL, else generated once into
.cache/bench_loss. Budget: POINTLIFT_LOSS_STEPS (default 900; 4 with POINTLIFT_BENCH_QUICK=1);
density views scored: POINTLIFT_LOSS_VIEWS (default all); weights: POINTLIFT_LOSS_SSIM (default
1,3). Validation and monitored people: POINTLIFT_LOSS_VAL / POINTLIFT_LOSS_MONITOR (A,B).
"""

from __future__ import annotations

import os

from _variants import REPO, train_designs


def run() -> dict:
    weights = [float(w) for w in os.environ.get("POINTLIFT_LOSS_SSIM", "1,3").split(",")]
    designs: dict[str, tuple] = {"ST-LPIPS + L1 (default)": ("default", {})}
    for w in weights:
        designs[f"+ 1-SSIM x{w:g}"] = (f"ssim{w:g}", {}, "--loss", f"stlpips_alex+l1:1+ssim:{w:g}")
    rows, ctx = train_designs("POINTLIFT_LOSS", REPO / ".cache/bench_loss", designs)
    return {
        "name": "loss",
        "title": "Structure-loss ablation: the default loss vs one with a 1-SSIM term, ST-LPIPS and 1-SSIM per density",
        "rows": rows,
        "notes": [
            f"fast net (default design), {ctx['steps']} steps of batch 8 at 128 px crops, temporal weight 0.5, from "
            f"the shipped default model, same seed, data {ctx['data']}; scored by pointlift eval (onnxruntime) on "
            f"{ctx['subjects']}",
            "+ 1-SSIM xW: loss stlpips_alex + l1 + W * (1 - SSIM). ST-LPIPS and 1-SSIM columns: model / raw input per "
            "input density (lower is better); flicker: twarp(output) / twarp(input) on an orbit of 0.5 deg per frame",
            "every row is its run's best validation checkpoint by ST-LPIPS, as pointlift export picks it (a row with "
            "the 1-SSIM term may be an earlier step than the last); the default row is bench/context.py's default-design "
            "run (the same recipe, seed, crops and evaluation views), not re-run",
        ],
    }
