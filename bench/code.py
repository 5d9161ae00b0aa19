"""Splat-code ablation: what a fourth input channel, the splat code, buys on sparse clouds.

At 10 k points a splat seen from 1 m is tens of pixels wide and slanted (it faces its point's
normal), so the input is a mosaic of overlapping flat patches: a network that sees only RGB cannot
tell where inside a patch its point lies, nor a white patch from the white background. The splat
pass writes that into alpha (shaders/splat.frag: 1 at the point, 0.6 at the splat's edge, 0 where
nothing is drawn); the code design reads it as a fourth channel (``FastNet(in_ch=4, hidden=44)``:
the code in the 1/8 embedding and in the per-cell MLP; its MLP narrowed from 64 to 44 units to
stay within 0.8 GMAC at 720²). Both designs train for the same budget from the same start (the
shipped default model; ``FastNet.adopt`` gives the code design that model's weights, the code's
at zero, the MLP's 44 strongest units, which costs it a little at the start) on the same pairs,
seed and crops, and are scored by `pointlift eval` on held-out people (`_variants.py`).

Data and evaluation sets: POINTLIFT_CODE_DATA / POINTLIFT_CODE_EVAL (made by this version of
`pointlift generate`: their inputs carry the code), else generated once into .cache/bench_code.
Budget: POINTLIFT_CODE_STEPS (default 900; 4 with POINTLIFT_BENCH_QUICK=1); density views scored:
POINTLIFT_CODE_VIEWS (default all). Validation and monitored people: POINTLIFT_CODE_VAL /
POINTLIFT_CODE_MONITOR (A,B; default the bench's own split).
"""

from __future__ import annotations

from _variants import REPO, train_designs

DESIGNS = {  # label -> (run name, FastNet keywords)
    "RGB": ("rgb", {}),  # the default design
    "RGB + splat code": ("code", {"in_ch": 4, "hidden": 44}),
}


def run() -> dict:
    rows, ctx = train_designs("POINTLIFT_CODE", REPO / ".cache/bench_code", DESIGNS)
    return {
        "name": "code",
        "title": "Splat-code ablation: the fast net on RGB vs RGB + the splat code, ST-LPIPS and 1-SSIM per density",
        "rows": rows,
        "notes": [
            f"fast net, {ctx['steps']} steps of batch 8 at 128 px crops, temporal weight 0.5, from the shipped default "
            f"model, same seed, data {ctx['data']}; scored by pointlift eval (onnxruntime) on {ctx['subjects']}",
            "RGB: the default design; RGB + splat code: the splat pass's alpha as a fourth channel, MLP of 44 units "
            "(it starts from the shipped model's 44 strongest MLP units). "
            "ST-LPIPS and 1-SSIM columns: model / raw input per input density (lower is better); flicker: "
            "twarp(output) / twarp(input) on an orbit of 0.5 deg per frame",
        ],
    }
