"""The hole fill before the network (contract 5): the reference both halves are tested against.

At low density the splat image has holes: gaps between splats narrower than a splat, on the
rims of fingers and thin limbs that too few points reach. A model that fills them sees its
input's colours only where the splats are, so a model with a ``fill`` (model metadata, its
``close`` fraction) is run on the splat image with those gaps filled first:

1. **where**: the pixels a *closing* of the coverage (splat code > 0) adds: a dilation then an
   erosion by a (2r + 1)² square, r = ``fill_radius`` (``close`` x the splat's edge in pixels
   at the person's distance, ``edge_px``). Gaps narrower than about 2r close; the outline does
   not grow (the erosion takes back what the dilation added outside), so no spill is added.
2. **what**: *pull-push* colours (a normalised-convolution pyramid of ``LEVELS`` halvings): a
   gap pixel gets the mean of the covered pixels in its 2^l block at the finest level l that has
   any, bilinear between blocks. The splat code stays as drawn (0 in a gap: the model still
   knows the pixel was a hole).

bench/spill.py measured it on the test people: with no network it lowers ST-LPIPS to 0.678x the
raw input's at 30 k points (the network alone: 0.714x). The viewer runs the same passes in GLSL
on each crop before either engine (web/src/nn/fill.ts, tested against this file).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from .params import SplatParams

LEVELS = 8
"""Halvings of the pull-push pyramid (720 px -> 3 px); a gap pixel is filled from a level near log2(2r)."""


def edge_px(params: SplatParams, dist: float, density: float, focal_px: float) -> float:
    """The splat's edge in pixels for a person ``dist`` metres from the eye, drawn at the splat
    pass's ``density`` scale (``splat.spacing.density_scale``), with a focal length of ``focal_px``."""
    return focal_px * float(params.size(dist)) * density / dist


def fill_radius(close: float, edge: float) -> int:
    """The closing's half-width in pixels: ``close`` x the splat edge, rounded half up, at least 1."""
    return max(1, math.floor(close * edge + 0.5))


def grow(mask: torch.Tensor, r: int) -> torch.Tensor:
    """``mask`` (N, 1, H, W bool) dilated by a (2r + 1)² square (off the image counts as empty)."""
    return F.max_pool2d(mask.float(), 2 * r + 1, 1, r) > 0


def closing(covered: torch.Tensor, r: int) -> torch.Tensor:
    """``covered`` closed by a (2r + 1)² square: gaps narrower than about 2r filled."""
    return ~grow(~grow(covered, r), r)


def pull_push(rgb: torch.Tensor, covered: torch.Tensor) -> torch.Tensor:
    """Each uncovered pixel's colour from the covered ones (see the module doc); covered pixels keep theirs."""
    w = covered.to(rgb.dtype)
    levels = [(rgb * w, w)]
    for _ in range(LEVELS):  # 2x2 blocks (an odd edge's last row or column alone): only c / w matters
        c, wl = levels[-1]
        levels.append((F.avg_pool2d(c, 2, ceil_mode=True), F.avg_pool2d(wl, 2, ceil_mode=True)))
    c, wl = levels[-1]
    colour = c / wl.clamp_min(1e-8)
    for c, wl in reversed(levels[:-1]):
        up = F.interpolate(colour, size=c.shape[-2:], mode="bilinear", align_corners=False)
        colour = torch.where(wl > 0, c / wl.clamp_min(1e-8), up)
    return colour


def fill_holes(x: torch.Tensor, r: int) -> torch.Tensor:
    """The splat image ``x`` (N, 4, H, W: RGB and the splat code) with the gaps a closing of
    radius ``r`` finds given pull-push colours; the code, and every other pixel, as they were."""
    rgb, covered = x[:, :3], x[:, 3:4] > 0
    gap = closing(covered, r) & ~covered
    return torch.cat([torch.where(gap, pull_push(rgb, covered), rgb), x[:, 3:]], 1)
