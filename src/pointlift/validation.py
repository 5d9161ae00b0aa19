"""What a training run validates on, and how: ``best.pt`` is chosen on ``density_ratio``, the model
card's density table (ST-LPIPS model / input per input density) averaged over the densities, of
the validation people's views; the monitor (test) people are scored the same way, never chosen on.

A mean of raw ST-LPIPS over mixed densities is ruled by the sparsest views, and over the default
run's validations it moved against the test people's (Pearson -0.46); a ratio per density, each
density weighing the same, is the quantity the acceptance table reports.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from .data.dataset import PairDataset, has_levels, spread_over_depths
from .data.manifest import Manifest
from .errors import fail
from .nn import metrics
from .nn.arch import crop_to_stride, rgb_of

VAL_METRIC = "stlpips_alex"
VAL_SCORE = "density_ratio"
"""What best.pt is chosen on (``density_ratio`` of VAL_METRIC); recorded in run.json."""


@torch.no_grad()
def score_views(
    model: torch.nn.Module, pairs: PairDataset, idx: list[int], device: torch.device, s: int, what: str = "model"
) -> list[float]:
    """ST-LPIPS (alex) of each view in ``idx``: of the model's output, or of the raw input (unfilled)."""
    fn = metrics.get(VAL_METRIC, device)
    was_training = model.training
    model.eval()
    vals = []
    for i in idx:
        sample = pairs[i]
        x = crop_to_stride(sample["input" if what == "model" else "raw"], s)[None].to(device)
        y = crop_to_stride(sample["target"], s)[None].to(device)
        out = rgb_of(model(x, sample["depth"]) if what == "model" else x)
        vals.append(float(fn(out.float(), y).mean()))
    model.train(was_training)
    return vals


def density_ratio(model: list[float], inputs: list[float], points: list[int | None]) -> float:
    """The validation score: per input density, the views' mean model score over their mean input score
    (a row of the model card's density table), then the mean over the densities, so each weighs the same.
    Views of continuous densities (training pairs) each form their own density: a mean of per-view ratios."""
    by: dict[object, tuple[list[float], list[float]]] = {}
    for i, (m, x, p) in enumerate(zip(model, inputs, points, strict=True)):
        mm, xx = by.setdefault(p if p is not None else ("view", i), ([], []))
        mm.append(m)
        xx.append(x)
    ratios = [np.mean(m) / np.mean(x) for m, x in by.values() if np.mean(x) > 0]
    return float(np.mean(ratios)) if ratios else float("nan")


def scoring_data(
    flag: str, folder: str, manifest: Manifest, unseen: list[str], channels: int, fill: float = 0.0
) -> PairDataset:
    """The dataset of ``--val-data`` / ``--monitor-data``: its views (frame 0 of tracks), rendered by the
    training data's splat pass, showing none of the people in ``unseen`` (who train or are scored apart);
    ``channels`` and ``fill`` as PairDataset's."""
    pairs = PairDataset(folder, first_frames=True, channels=channels, fill=fill)
    where = Path(folder) / "manifest.json"
    shared = sorted({v.subject for v in pairs.views} & set(unseen))
    if shared:
        raise fail(where, f"{flag}: shows {', '.join(shared)}, who train or are scored apart")
    if pairs.manifest.splat != manifest.splat:
        raise fail(where, f"{flag}: rendered with other splat parameters than the training data")
    if not pairs.views:
        raise fail(where, f"{flag}: no views")
    return pairs


class Scored:
    """Views scored at every validation (the validation or the monitor people): their input scores are
    taken once, so a validation runs the model alone."""

    def __init__(self, pairs: PairDataset, n: int) -> None:
        self.pairs = pairs
        self.idx = spread_over_depths(pairs.views, n, levels=has_levels(pairs.manifest))
        self.points = [pairs.views[i].points for i in self.idx]
        self.inputs: list[float] = []

    @property
    def ids(self) -> list[str]:
        return [self.pairs.views[i].id for i in self.idx]

    def baseline(self, model: torch.nn.Module, device: torch.device, s: int, saved: list | None) -> float:
        """The inputs' mean ST-LPIPS; their per-view scores from run.json when it has them for these views."""
        self.inputs = (
            list(saved)
            if saved and len(saved) == len(self.idx)
            else score_views(model, self.pairs, self.idx, device, s, what="input")
        )
        return float(np.mean(self.inputs))

    def score(self, model: torch.nn.Module, device: torch.device, s: int) -> tuple[float, float]:
        """(mean ST-LPIPS of the model's output, ``density_ratio``)."""
        out = score_views(model, self.pairs, self.idx, device, s)
        return float(np.mean(out)), density_ratio(out, self.inputs, self.points)


def ratio_curve(rows: list[dict], info: dict, name: str) -> list[tuple[int, float]]:
    """(step, score) of each validation in log.csv ``rows`` for ``name`` ("val" or "monitor"): the
    ``density_ratio`` column, after step 0's (the weights a run started from, in run.json), or in a
    log from before it, the mean ST-LPIPS over the input's."""
    if rows and f"{name}_ratio" in rows[0]:
        start = (info.get("init_scores") or {}).get(name)
        steps = [(int(r["step"]), float(r[f"{name}_ratio"])) for r in rows if r.get(f"{name}_ratio")]
        return ([(0, float(start))] if start is not None else []) + steps
    base = info.get(f"{name}_baseline")
    col = f"{name}_stlpips_alex"
    return [(int(r["step"]), float(r[col]) / base) for r in rows if r.get(col)] if base else []
