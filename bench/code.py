"""Splat-code ablation: what a fourth input channel, the splat code, buys on sparse clouds.

At 10 k points a splat seen from 1 m is tens of pixels wide and slanted (it faces its point's
normal), so the input is a mosaic of overlapping flat patches: a network that sees only RGB cannot
tell where inside a patch its point lies, nor a white patch from the white background. The splat
pass writes that into alpha (shaders/splat.frag: 1 at the point, 0.6 at the splat's edge, 0 where
nothing is drawn); the code design reads it as a fourth channel (``FastNet(in_ch=4, hidden=44)``:
the code in the 1/8 embedding and in the per-cell MLP; its MLP narrowed from 64 to 44 units to
stay within 0.8 GMAC at 720²). Both designs train for the same budget from the same start (the
shipped default model; ``FastNet.adopt`` gives the code design that model's weights, the code's
at zero, the MLP's 44 strongest units, and ``refit_start`` refits their output layer by least
squares so the narrowed net computes nearly the shipped image) with the default model's loss on
the same pairs, seed and crops, and are scored by `pointlift eval` on held-out people
(`_variants.py`).

Data and evaluation sets: POINTLIFT_CODE_DATA / POINTLIFT_CODE_EVAL (made by this version of
`pointlift generate`: their inputs carry the code), else generated once into .cache/bench_code.
Budget: POINTLIFT_CODE_STEPS (default 900; 4 with POINTLIFT_BENCH_QUICK=1); density views scored:
POINTLIFT_CODE_VIEWS (default all). Validation and monitored people: POINTLIFT_CODE_VAL /
POINTLIFT_CODE_MONITOR (A,B; default the bench's own split).
"""

from __future__ import annotations

import os
from pathlib import Path

from _variants import REPO, TEST, VAL, datasets, script_default, train_designs

CODE = {"in_ch": 4, "hidden": 44}
"""FastNet keywords of the code design (the default design: none)."""


def _shipped_and_narrowed():
    """The shipped model as the default design, and as the code design ``FastNet.adopt`` fits it
    to (the 44 strongest MLP units, the code's weights zero)."""
    from pointlift.nn.arch import build
    from pointlift.nn.checkpoint import init_weights

    shipped = REPO / "models/default/model.onnx"
    old, new = build("fast"), build("fast", **CODE)
    init_weights(shipped, old, "fast")
    init_weights(shipped, new, "fast")
    return old, new


def refit_start(data: Path, out: Path, held_out: set[str], views: int = 16) -> Path:
    """The code design's start: the shipped model's weights fitted to the code design, its
    narrowed MLP's output layer refitted by least squares so that the 44 kept units reproduce the
    64 units' delta on ``views`` views of the training people (all but ``held_out``; inputs only,
    ridge-regularised normal equations; the code channel's delta is fitted to zero). Written as a
    training checkpoint for ``--init``."""
    import torch

    from pointlift.data.dataset import PairDataset, spread_over_depths, subjects_of
    from pointlift.nn.refit import refit_output

    if out.exists():
        return out
    old, new = _shipped_and_narrowed()
    people = [p for p in subjects_of(data) if p not in held_out]
    pairs = PairDataset(data, people, first_frames=True, channels=4)
    refit_output(old, new, (pairs[i]["input"][None] for i in spread_over_depths(pairs.views, views)))
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"arch": "fast", "arch_kwargs": CODE, "model": new.state_dict()}, out)
    return out


def start_gap(start: Path, ev: Path, views: int = 8) -> dict[str, float]:
    """Mean |image - the shipped model's image| on ``views`` held-out density views, for the code
    design's start as ``FastNet.adopt`` narrows it and as ``refit_start`` refits it."""
    import torch

    from pointlift.data.dataset import PairDataset, spread_over_depths
    from pointlift.nn.arch import build
    from pointlift.nn.checkpoint import init_weights

    shipped, narrowed = _shipped_and_narrowed()
    refit = build("fast", **CODE)
    init_weights(start, refit, "fast")
    nets = {"narrowed": narrowed, "refit": refit}
    pairs = PairDataset(ev / "density", None, channels=4)
    gap = {"narrowed": 0.0, "refit": 0.0}
    idx = spread_over_depths(pairs.views, views)
    with torch.no_grad():
        for i in idx:
            x = pairs[i]["input"][None]
            ref = shipped(x[:, :3])
            for name, net in nets.items():
                gap[name] += float((net(x)[:, :3] - ref).abs().mean()) / len(idx)
    return gap


def run() -> dict:
    work = REPO / ".cache/bench_code"
    data, ev = datasets("POINTLIFT_CODE", work)
    # the refit sees training people only: the bench's own held-out people and any set from the environment
    held_out = {*VAL, *TEST} | {
        p for env in ("VAL", "MONITOR") for p in os.environ.get(f"POINTLIFT_CODE_{env}", "").split(",")
    }
    start = refit_start(data, work / "start" / f"code_refit_{data.name}.pt", held_out)
    loss = script_default("LOSS")  # the default model's loss
    designs = {  # label -> (run name, FastNet keywords, extra train flags)
        "RGB": ("rgb_default", {}, "--loss", loss),
        "RGB + splat code": ("code_refit", CODE, "--loss", loss, "--init", str(start)),
    }
    rows, ctx = train_designs("POINTLIFT_CODE", work, designs)
    gap = start_gap(start, ev)
    return {
        "name": "code",
        "title": "Splat-code ablation: the fast net on RGB vs RGB + the splat code, ST-LPIPS and 1-SSIM per density",
        "rows": rows,
        "notes": [
            f"fast net, {ctx['steps']} steps of batch 8 at 128 px crops, loss {loss} (scripts/train_default.sh), "
            f"temporal weight 0.5, from the shipped default model, same seed, data {ctx['data']}; scored by "
            f"pointlift eval (onnxruntime) on {ctx['subjects']}",
            "RGB: the default design; RGB + splat code: the splat pass's alpha as a fourth channel, MLP of 44 units "
            "(the shipped model's 44 strongest MLP units, their output layer refitted by least squares to the 64 "
            "units' delta on 16 training views: refit_start). "
            "ST-LPIPS and 1-SSIM columns: model / raw input per input density (lower is better); flicker: "
            "twarp(output) / twarp(input) on an orbit of 0.5 deg per frame",
            f"the code design's start, mean |image - the shipped model's image| on 8 held-out views: "
            f"{gap['narrowed']:.4f} narrowed (FastNet.adopt alone), {gap['refit']:.4f} refitted",
        ],
    }
