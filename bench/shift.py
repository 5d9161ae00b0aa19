"""Shift-term ablation: the fast net's image when the scene moves by a pixel, and what training it to
stay put buys in flicker.

The fast net works on 8x8 cells (space-to-depth by 8, then 4x4 cells): its output for an input moved
by one pixel is not its output moved by one pixel, except for moves by whole cells. On the orbit views
of the held-out people, the shipped model's edit (|f(x) - x| on the person) is about 0.010 and what
moving the input by 1-7 px changes beyond the move is about 0.007: most of the edit depends on where
the grid falls, which a turning camera, a walking person and each eye's view see as shimmer.
``--shift W`` adds W x ``shift_loss`` (the same crop cut a few pixels off the grid must give the same
image on the overlap). This ablation trains the default design with the default model's loss
(scripts/train_default.sh) with and without the term, the same budget from the same start (the
shipped default model), the same pairs, seed and crops, scored by `pointlift eval` on held-out people
(`_variants.py`); without the term it is bench/code.py's RGB row, the same recipe. Each row gains the
grid dependence itself (``grid_dependence``).

Data and evaluation sets: POINTLIFT_SHIFT_DATA / POINTLIFT_SHIFT_EVAL, else generated once into
.cache/bench_shift. Budget: POINTLIFT_SHIFT_STEPS (default 900; 4 with POINTLIFT_BENCH_QUICK=1);
density views scored: POINTLIFT_SHIFT_VIEWS (default all); weights: POINTLIFT_SHIFT_W (default 10).
Validation and monitored people: POINTLIFT_SHIFT_VAL / POINTLIFT_SHIFT_MONITOR.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from _variants import QUICK, REPO, script_default, train_designs

MOVES = range(1, 8)
"""Horizontal moves (px) of the grid-dependence measure: every phase of the 8-px cell but 0."""


def grid_dependence(model: Path, folder: Path, views: int = 8) -> dict[str, float]:
    """On ``views`` views of ``folder`` (spread over it): the mean over the person and over moves of
    1-7 px to the right of |f(moved x) - moved f(x)| (``moved``: shifted in with the background), and
    the model's edit |f(x) - x| on the person. 0 for a translation-equivariant net."""
    import numpy as np
    import onnxruntime as ort
    import torch

    from pointlift.data.dataset import PairDataset
    from pointlift.data.manifest import Manifest
    from pointlift.export import run_onnx
    from pointlift.model_meta import data_channels, read_metadata
    from pointlift.splat.params import SplatParams

    meta = read_metadata(model)
    pairs = PairDataset(folder, None, channels=data_channels(meta))
    bg = np.asarray(SplatParams.from_dict(Manifest.load(folder).splat).background, np.float32)[:, None, None]
    sess = ort.InferenceSession(str(model), providers=["CPUExecutionProvider"])

    def f(x: np.ndarray, dist: float) -> np.ndarray:
        return run_onnx(sess, torch.from_numpy(x[None]), meta, dist)[0, :3].numpy()

    def moved(img: np.ndarray, k: int, fill: np.ndarray | float) -> np.ndarray:
        out = np.empty_like(img)
        out[...] = fill
        out[:, :, k:] = img[:, :, :-k]
        return out

    picks = np.linspace(0, len(pairs) - 1, min(views, len(pairs))).round().astype(int)
    grid, edit = [], []
    for i in picks:
        s = pairs[int(i)]
        x, m = s["input"].numpy(), s["mask"].numpy()[0] > 0.5
        fill = np.concatenate([bg, np.zeros((len(x) - 3, 1, 1), np.float32)])  # the background; no splat code
        fx = f(x, s["depth"])
        edit.append(float(np.abs(fx - x[:3])[:, m].mean()))
        for k in MOVES:
            mk = moved(m[None].astype(np.float32), k, 0.0)[0] > 0.5
            mk[:, : k + 8] = False  # the column shifted in is background, not the person
            grid.append(float(np.abs(f(moved(x, k, fill), s["depth"]) - moved(fx, k, bg))[:, mk].mean()))
    return {"grid dependence": round(float(np.mean(grid)), 5), "edit": round(float(np.mean(edit)), 5)}


def run() -> dict:
    from pointlift.nn.losses import SHIFT_MARGIN

    loss = script_default("LOSS")  # the default model's loss
    weights = [float(w) for w in os.environ.get("POINTLIFT_SHIFT_W", "10").split(",")]
    designs: dict[str, tuple] = {"default loss": ("rgb_default", {}, "--loss", loss)}
    for w in weights:
        designs[f"+ shift x{w:g}"] = (f"shift{w:g}", {}, "--loss", loss, "--shift", f"{w:g}")
    work = REPO / ".cache/bench_shift"
    rows, ctx = train_designs("POINTLIFT_SHIFT", work, designs)
    orbit = ctx["eval"] / "orbit"
    shipped = grid_dependence(REPO / "models/default/model.onnx", orbit, 2 if QUICK else 8)
    for row, run_dir in zip(rows, ctx["runs"]):
        g = grid_dependence(run_dir / "model.onnx", orbit, 2 if QUICK else 8)
        row |= {"grid dependence": g["grid dependence"], "edit": g["edit"]}
        stereo = ctx["eval"] / "stereo"
        out = run_dir / "eval-stereo"
        if stereo.exists() and not (out / "eval.json").exists():
            from _variants import pl

            pl("eval", str(stereo), "--model", str(run_dir / "model.onnx"), "--out", str(out), "--no-progress")
        if (out / "eval.json").exists():
            for depth, blk in json.loads((out / "eval.json").read_text()).get("stereo", {}).items():
                if depth != "all":
                    row[f"stereo {depth}"] = round(blk["ratio"], 3)
    return {
        "name": "shift",
        "title": "Shift-term ablation: the default loss with and without the shift term, grid dependence, ST-LPIPS, 1-SSIM and flicker",
        "rows": rows,
        "notes": [
            f"fast net (default design), {ctx['steps']} steps of batch 8 at 128 px crops, loss {loss} "
            f"(scripts/train_default.sh), temporal weight 0.5, from the shipped default model, same seed, data "
            f"{ctx['data']}; scored by pointlift eval (onnxruntime) on {ctx['subjects']}",
            "+ shift xW: W x mean over the overlap of |f(crop cut (dy, dx) px further) - f(crop) moved by (dy, dx)|, "
            f"(dy, dx) random and not a multiple of the 8 px cell, {SHIFT_MARGIN} px of each window's border left out",
            "grid dependence: mean over the person of |f(x moved k px) - f(x) moved k px|, k = 1..7, on 8 orbit views "
            f"(the shipped model: {shipped['grid dependence']}, its edit {shipped['edit']}); edit: mean |f(x) - x| "
            "on the person; stereo: twarp(output) / twarp(input) between the eyes, 63 mm apart",
        ],
    }
