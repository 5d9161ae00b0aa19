"""Temporal-loss ablation: what the temporal term buys in flicker and costs in ST-LPIPS.

Each weight W of the temporal term trains the fast net for the same short budget from the same
start (the shipped default model) on the same pairs, seed and crops; every model is then scored
by `pointlift eval` on held-out people: ST-LPIPS and 1-SSIM per density, and flicker on an orbit
(camera turning 0.5 degrees per frame). The rows differ only in W (`_variants.py`).

Data and evaluation sets: POINTLIFT_TEMPORAL_DATA / POINTLIFT_TEMPORAL_EVAL, else generated once
into .cache/bench_temporal. Budget: POINTLIFT_TEMPORAL_STEPS (default 200; 4 with
POINTLIFT_BENCH_QUICK=1); weights: POINTLIFT_TEMPORAL_WEIGHTS (default 0,1); density views
scored: POINTLIFT_TEMPORAL_VIEWS (default all).
"""

from __future__ import annotations

import os

from _variants import REPO, train_and_score


def run() -> dict:
    weights = [float(w) for w in os.environ.get("POINTLIFT_TEMPORAL_WEIGHTS", "0,1").split(",")]
    base = ["--batch", "4", "--lr", "5e-4", "--init", str(REPO / "models/default/model.onnx")]
    variants = [(f"w{w:g}", ["--temporal", f"{w:g}"]) for w in weights]
    rows, ctx = train_and_score("POINTLIFT_TEMPORAL", REPO / ".cache/bench_temporal", variants, "200", base)
    return {
        "name": "temporal",
        "title": "Temporal-loss ablation: ST-LPIPS per density and orbit flicker against the temporal weight",
        "rows": rows,
        "notes": [
            f"fast net, {ctx['steps']} steps of batch 4 at 128 px crops from the shipped default model, same seed, "
            f"data {ctx['data']}; scored by pointlift eval (onnxruntime) on {ctx['subjects']}",
            "variant wW: temporal weight W. ST-LPIPS and 1-SSIM columns: model / raw input per input density "
            "(lower is better); flicker: twarp(output) / twarp(input) on an orbit of 0.5 deg per frame "
            "(below 1: steadier than the input)",
            "train time: a weight above 0 runs the net on both frames of each pair",
        ],
    }
