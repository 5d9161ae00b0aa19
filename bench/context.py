"""Context ablation: what the fast net's 1/16 branch buys on sparse clouds.

At 10 k points a splat seen from 1 m is tens of pixels wide, about the reach of the 1/8-resolution
convolutions of the default fast design (two residual blocks there, a receptive field of ~100 px).
The coarse design trades one of those blocks for three at 1/16 (a quarter of the cost each), for a
receptive field of ~200 px at fewer multiply-adds. Both variants train for the same budget from
the same start (the shipped default model; tensors a design lacks start fresh, the 1/16 branch
adding nothing at first) on the same pairs, seed and crops, and are scored by `pointlift eval` on
held-out people (`_variants.py`). The start favours the default design: the coarse one leaves the
shipped model's second 1/8 block unused, so a short budget measures how fast it recovers as much
as what the wider context buys.

Data and evaluation sets: POINTLIFT_CONTEXT_DATA / POINTLIFT_CONTEXT_EVAL, else generated once
into .cache/bench_context. Budget: POINTLIFT_CONTEXT_STEPS (default 900; 4 with
POINTLIFT_BENCH_QUICK=1); density views scored: POINTLIFT_CONTEXT_VIEWS (default all).
Validation and monitored people: POINTLIFT_CONTEXT_VAL / POINTLIFT_CONTEXT_MONITOR (A,B; default
the bench's own split).
"""

from __future__ import annotations


from _variants import REPO, train_designs

DESIGNS = {  # label -> (run name, FastNet keywords)
    "1/8 only": ("18only", {"blocks": 2, "coarse": 0}),  # the default design
    "1/8 + 1/16": ("18+116", {"blocks": 1, "coarse": 3}),
}


def run() -> dict:
    rows, ctx = train_designs("POINTLIFT_CONTEXT", REPO / ".cache/bench_context", DESIGNS)
    return {
        "name": "context",
        "title": "Context ablation: the fast net with and without its 1/16 branch, ST-LPIPS and 1-SSIM per density",
        "rows": rows,
        "notes": [
            f"fast net, {ctx['steps']} steps of batch 8 at 128 px crops, temporal weight 0.5, from the shipped default "
            f"model, same seed, data {ctx['data']}; scored by pointlift eval (onnxruntime) on {ctx['subjects']}",
            "1/8 only: the default design (two residual blocks at 1/8); 1/8 + 1/16: one block at 1/8 and three at 1/16 "
            "(it starts without the shipped model's second 1/8 block). "
            "ST-LPIPS and 1-SSIM columns: model / raw input per input density (lower is better); flicker: "
            "twarp(output) / twarp(input) on an orbit of 0.5 deg per frame",
        ],
    }
