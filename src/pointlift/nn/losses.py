"""Training losses: weighted sums of the metrics of ``pointlift.nn.metrics``.

A loss is given as a spec string ``name[:weight]`` joined by ``+``, e.g.
``stlpips_alex+vgg:1.0`` or ``l1:1+ssim:0.5``; the weight defaults to 1. Names
are those of ``metrics.METRICS`` (``l1``, ``ssim`` = 1-SSIM, ``stlpips_alex``,
``stlpips_vgg``, ``lpips``, ``vgg``, ``npbg``). Each term is the batch mean of
its metric, so a loss of identical images is 0.
"""

from __future__ import annotations

from typing import cast

import torch
from torch import nn

from ..errors import PointliftError
from . import metrics

DEFAULT_LOSS = "stlpips_alex+l1:1.0"
# the terms train adds beside the image loss, each with its own weight (train --temporal/--outline/--shift)
EXTRA_TERMS = ("temporal", "outline", "shift")


def parse_loss(spec: str) -> list[tuple[str, float]]:
    """``'stlpips_alex+vgg:0.5'`` -> ``[('stlpips_alex', 1.0), ('vgg', 0.5)]``."""
    terms: list[tuple[str, float]] = []
    for part in str(spec).split("+"):
        part = part.strip()
        name, _, weight = part.partition(":")
        name = name.strip()
        if name not in metrics.METRICS:
            raise PointliftError(
                f"--loss {spec!r}: unknown term {name or part!r} "
                f"(expected name[:weight] joined by '+', names: {', '.join(metrics.METRICS)})"
            )
        try:
            w = float(weight) if weight.strip() else 1.0
        except ValueError:
            raise PointliftError(f"--loss {spec!r}: weight {weight!r} of {name!r} is not a number") from None
        if not w > 0:
            raise PointliftError(f"--loss {spec!r}: weight of {name!r} must be > 0")
        if any(n == name for n, _ in terms):
            raise PointliftError(f"--loss {spec!r}: {name!r} given twice")
        terms.append((name, w))
    return terms


def format_loss(terms: list[tuple[str, float]]) -> str:
    """Canonical spec string of parsed terms."""
    return "+".join(f"{n}:{w:g}" for n, w in terms)


class Loss(nn.Module):
    """Weighted sum of metric terms; ``forward`` returns (total, {name: value})."""

    def __init__(self, spec: str, device: str | torch.device = "cpu") -> None:
        super().__init__()
        self.terms = parse_loss(spec)
        self.spec = format_loss(self.terms)
        # built now so a missing weights file fails before training starts
        self.fns = nn.ModuleDict({n: metrics.get(n, device) for n, _ in self.terms})

    def forward(self, pred: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        parts = {}
        total = 0.0
        for name, w in self.terms:
            value = self.fns[name](pred, target).mean()
            parts[name] = value
            total = total + w * value
        return cast(torch.Tensor, total), parts  # a sum of at least one term


def temporal_loss(
    out_a: torch.Tensor,
    out_b: torch.Tensor,
    target_a: torch.Tensor,
    target_b: torch.Tensor,
    mask_a: torch.Tensor,
    mask_b: torch.Tensor,
    paired: torch.Tensor | None = None,
) -> torch.Tensor:
    """LookinGood-style temporal term of two frames a, b (NCHW, masks N1HW in [0, 1]): per sample the
    mean over its foreground (the union of the two target masks) and the channels of
    ``|(out_b - out_a) - (target_b - target_a)|`` (the output should change as the target does), then
    the batch mean, like every other term (so DDP's averaged gradients equal one process's).
    ``paired`` (N, 1.0/0.0): a sample without a frame b, like one without foreground, adds 0."""
    fg = torch.maximum(mask_a, mask_b)
    diff = ((out_b - out_a) - (target_b - target_a)).abs()
    area = fg.sum(dim=(1, 2, 3)) * diff.shape[1]
    per_sample = (diff * fg).sum(dim=(1, 2, 3)) / area.clamp_min(1e-6)
    if paired is not None:
        per_sample = per_sample * paired.to(per_sample.dtype)
    return per_sample.mean()


SHIFT_MARGIN = 16
"""Pixels of each window's border the shift term leaves out: there the two windows see different
zero padding, which is not the grid's phase."""


def shift_loss(
    out: torch.Tensor, out_shifted: torch.Tensor, shift: torch.Tensor, margin: int = SHIFT_MARGIN
) -> torch.Tensor:
    """Grid-shift consistency of two outputs for the same image content, ``out_shifted`` for the input
    window displaced by ``shift`` (N, 2: dy, dx px; ``shifted[i, j] == input[i + dy, j + dx]``): the
    mean over the channels and the windows' overlap, less ``margin`` px of either window's border, of
    ``|out_shifted[i, j] - out[i + dy, j + dx]|``, then the batch mean. A net that works on 8x8 cells
    (the fast net's space-to-depth) gives another image when the scene moves by a pixel, which a moving
    camera, and each eye, sees as shimmer; a translation-equivariant net scores 0."""
    h, w = out.shape[-2:]
    per_sample = []
    for a, b, (dy, dx) in zip(out, out_shifted, shift.tolist()):
        y0, y1 = margin + max(0, -dy), h - margin - max(0, dy)
        x0, x1 = margin + max(0, -dx), w - margin - max(0, dx)
        if y1 <= y0 or x1 <= x0:
            per_sample.append(out.new_zeros(()))
            continue
        per_sample.append((b[:, y0:y1, x0:x1] - a[:, y0 + dy : y1 + dy, x0 + dx : x1 + dx]).abs().mean())
    return torch.stack(per_sample).mean()


OUTLINE_BAND = 4
"""Pixels the outline term's region is widened by on each side (at 720², a 10 k cloud's squares are
tens of pixels wide): a colour fringe drawn beside the outline, where the splats and the person
already agree, costs as much as the spill it replaces."""


def outline_loss(pred: torch.Tensor, target: torch.Tensor, inp: torch.Tensor, mask: torch.Tensor,
                 background: tuple[float, float, float] = (1.0, 1.0, 1.0),
                 band: int = OUTLINE_BAND) -> torch.Tensor:  # fmt: skip
    """The raw input's silhouette error, weighted on its own: the mean over all pixels and channels of
    ``|pred - target|`` where the splats and the person disagree (``mask`` N1HW, the target's alpha, vs
    the input's coverage: a pixel differs from ``background`` in some channel), that region widened by
    ``band`` pixels. Normalised by the image's pixels, not the region's, so it fades with the spill as
    the cloud grows denser: at 10 k points the squares' spill past the outline is about a tenth of the
    person's area, at 300 k the term is a third of that. An image without such a region adds 0."""
    bg = inp.new_tensor(background).view(1, -1, 1, 1)
    covered = ((inp - bg).abs() > 0.5 / 255).any(dim=1, keepdim=True).to(mask.dtype)
    region = (covered - mask).abs()
    if band > 0:
        region = torch.nn.functional.max_pool2d(region, 2 * band + 1, stride=1, padding=band)
    return ((pred - target).abs() * region).mean()
