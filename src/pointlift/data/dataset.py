"""torch Datasets over a pointlift dataset folder (contract 3, ``manifest.json``).

``PairDataset`` gives whole views (input, target, mask as float tensors, plus the
view record); ``CropStream`` gives the training crops. With ``first_frames`` a
track (views sharing ``ViewRecord.track``, e.g. a ``--pair-step 2`` pair) counts
once, as its frame 0, so an epoch means the same with and without pairs; its
next frame is the view's *partner* (``partner_of``), the frame b of the
temporal loss, cut at the same window and flipped together with frame a. Training order and
crops are pure functions of (seed, global sample position): position ``k`` is
view ``perm_e[k mod N]`` of the seeded permutation of epoch ``e = k // N``, cut
at a crop drawn from a generator seeded by (seed, k). So a resumed run sees
exactly the samples an uninterrupted one would, and ``StepSampler`` shards
each global batch across DDP ranks (rank r takes its slice) without any RNG
state to carry.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from PIL import Image

from ..errors import fail
from ..splat.fill import edge_px, fill_holes, fill_radius
from ..splat.params import SplatParams
from .manifest import DENSITY_KEY, Manifest, ViewRecord

PERSON_BIAS = 0.85
"""Probability that a crop is centred on a person pixel (from the mask) rather than anywhere."""


def _read_png(path: str | os.PathLike[str], mode: str, what: str) -> np.ndarray:
    """A PNG as a uint8 array in Pillow ``mode``, or a one-line error naming the file. For
    ``RGBA`` the file must have alpha of its own (converting would invent an opaque one)."""
    try:
        with Image.open(path) as im:
            if mode == "RGBA" and not (im.mode in ("RGBA", "LA") or "transparency" in im.info):
                raise fail(
                    path,
                    "has no alpha, the splat code the model reads (as input or as its filter's coverage; regenerate the dataset)",
                )
            return np.array(im.convert(mode), dtype=np.uint8)
    except (OSError, ValueError) as exc:
        raise fail(path, f"cannot read {what} ({exc})") from None


def load_rgb(path: str | os.PathLike[str]) -> torch.Tensor:
    """PNG -> float32 CHW RGB in [0, 1]."""
    return load_input(path, 3)


def load_input(path: str | os.PathLike[str], channels: int = 3) -> torch.Tensor:
    """Input PNG -> float32 CHW in [0, 1]: RGB, or (``channels=4``) RGB and the splat code its
    alpha holds (see model_meta.LAYOUTS)."""
    mode = "RGB" if channels == 3 else "RGBA"
    return torch.from_numpy(_read_png(path, mode, "image")).permute(2, 0, 1).float().div_(255.0)


def read_density(path: str | os.PathLike[str]) -> float:
    """The density scale an input PNG's splats were drawn at (its DENSITY_KEY text chunk), or a
    one-line error naming the file."""
    try:
        with Image.open(path) as im:
            text = getattr(im, "text", {}).get(DENSITY_KEY)
    except (OSError, ValueError) as exc:
        raise fail(path, f"cannot read image ({exc})") from None
    try:
        density = float(text) if text is not None else math.nan
    except ValueError:
        density = math.nan
    if not (math.isfinite(density) and density > 0):
        what = "no" if text is None else f"a bad ({text[:20]!r})"
        raise fail(path, f"has {what} {DENSITY_KEY}, which the model's hole fill needs (regenerate the dataset)")
    return density


def load_mask(path: str | os.PathLike[str]) -> torch.Tensor:
    """8-bit mask PNG -> float32 1HW in [0, 1]."""
    return torch.from_numpy(_read_png(path, "L", "mask"))[None].float().div_(255.0)


class PairDataset(torch.utils.data.Dataset):
    """Whole views of a dataset folder, optionally only some subjects; ``first_frames``: only lone
    views and frame 0 of each track (the others stay reachable as partners); ``channels``: of
    the input (3: RGB, 4: RGB + splat code, see ``load_input``); ``fill``: the model's hole fill
    (model metadata ``fill``'s close, 0: none), applied to each input as the viewer applies it
    (``splat.fill``; the input as drawn is always the sample's ``raw``)."""

    def __init__(
        self,
        folder: str | os.PathLike[str],
        subjects: Iterable[str] | None = None,
        first_frames: bool = False,
        channels: int = 3,
        fill: float = 0.0,
    ) -> None:
        self.folder = Path(folder)
        self.channels = 4 if fill > 0 else channels  # the fill finds its gaps from the splat code
        self.fill = fill
        self.manifest = Manifest.load(self.folder)
        self.params = SplatParams.from_dict(self.manifest.splat)
        names = {s.name for s in self.manifest.subjects}
        if subjects is not None:
            unknown = sorted(set(subjects) - names)
            if unknown:
                raise fail(
                    self.folder / "manifest.json",
                    f"no subject(s) {', '.join(unknown)} (have: {', '.join(sorted(names))})",
                )
            keep = set(subjects)
            self.views = [v for v in self.manifest.views if v.subject in keep]
        else:
            self.views = list(self.manifest.views)
        self.views.sort(key=lambda v: v.id)
        # frame 1 of each track (the pair's frame b), by track name
        self._second = {v.track: v for v in self.views if v.track and v.frame == 1}
        if first_frames:
            self.views = [v for v in self.views if not v.track or v.frame == 0]

    def partner_of(self, i: int) -> ViewRecord | None:
        """The next frame of view ``i``'s track when ``i`` is its frame 0, else None."""
        v = self.views[i]
        return self._second.get(v.track) if v.track and v.frame == 0 else None

    def load(self, v: ViewRecord) -> dict[str, Any]:
        """One view's tensors (see ``__getitem__``)."""
        x = load_input(self.folder / v.input, self.channels)
        sample = {
            "input": x,  # what the model takes: the splat image, filled where the model has a fill
            "raw": x,  # the splat image as drawn (the baseline)
            "target": load_rgb(self.folder / v.target),
            "mask": load_mask(self.folder / v.mask),
            "depth": float(v.depth),
            "id": v.id,
        }
        if self.fill > 0:
            edge = edge_px(self.params, v.depth, read_density(self.folder / v.input), v.intrinsics[0][0])
            sample["input"] = fill_holes(x[None], fill_radius(self.fill, edge))[0]
        return sample

    def __len__(self) -> int:
        return len(self.views)

    def __getitem__(self, i: int) -> dict[str, Any]:
        return self.load(self.views[i])


def subjects_of(folder: str | Path) -> list[str]:
    """Subject names of a dataset, in manifest order."""
    return [s.name for s in Manifest.load(folder).subjects]


def spread_over_depths(views: Sequence[ViewRecord], n: int | None, levels: bool = False) -> list[int]:
    """Up to ``n`` indices into ``views`` (all when None), taken round-robin over
    depths and, within a depth, over subjects, so every depth and person counts.
    ``levels``: the views are cameras at a few input densities (``generate --points-levels``);
    then round-robin over (depth, density), so every density counts as well."""
    if n is None or n >= len(views):
        return list(range(len(views)))
    group = (lambda v: (v.depth, v.points or 0)) if levels else (lambda v: (v.depth,))
    by_group: dict[tuple, list[int]] = {}
    seen: dict[tuple, int] = {}
    rank: list[int] = []
    for i, v in enumerate(views):
        key = (*group(v), v.subject)
        rank.append(seen.get(key, 0))
        seen[key] = rank[-1] + 1
        by_group.setdefault(group(v), []).append(i)
    order = sorted(by_group)
    ds, ps = sorted({g[0] for g in order}), sorted({g[-1] for g in order})
    cell = {g: (ds.index(g[0]), ps.index(g[-1]) if levels else 0) for g in order}  # (row, column) of the table
    if levels:  # diagonals of the depth x density table first: a few views already span both
        order.sort(key=lambda g: ((cell[g][1] - cell[g][0]) % len(ps), cell[g][0]))
    # each group's queue of people turned by its row + column: every depth and every density sees them all
    turn = subject_turns([v.subject for v in views])

    def queue(g: tuple) -> list[int]:
        k = sum(cell[g])
        return sorted(by_group[g], key=lambda i: (rank[i], turn(views[i].subject, k), i))

    lists = [queue(g) for g in order]
    out: list[int] = []
    while len(out) < n:
        for lst in lists:
            if lst and len(out) < n:
                out.append(lst.pop(0))
    return sorted(out)


def subject_turns(subjects: Sequence[str]) -> Callable[[str, int], int]:
    """``turn(subject, k)``: the subject's place in a group's queue of a round-robin pick, the queue
    (people in name order) turned by ``k``. Unturned, every group put the same person first, and 16
    views over the 16 groups of depth x density showed one validation person of three."""
    names = sorted(set(subjects))
    return lambda subject, k: (names.index(subject) - k) % len(names)


def has_levels(manifest: Manifest) -> bool:
    """Whether a dataset shows every camera at a few densities (``generate --points-levels``)."""
    return isinstance(manifest.input_points, dict) and "levels" in manifest.input_points


def _mix(*ints: int) -> int:
    """A 63-bit seed from integers (splitmix-style), so nearby positions differ."""
    h = 0x9E3779B97F4A7C15
    for x in ints:
        h = (h ^ (int(x) + 0x9E3779B97F4A7C15 + (h << 6) + (h >> 2))) & 0xFFFFFFFFFFFFFFFF
        h = (h * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
        h ^= h >> 31
    return h & 0x7FFFFFFFFFFFFFFF


def person_crop(mask: torch.Tensor, size: int, gen: torch.Generator, bias: float = PERSON_BIAS) -> tuple[int, int]:
    """Top-left (y, x) of a ``size`` crop, centred on a random person pixel with
    probability ``bias`` (else uniform), clamped inside the image."""
    h, w = mask.shape[-2:]
    u = torch.rand(3, generator=gen)
    cy: int | None = None
    cx: int | None = None
    if u[0] < bias:
        ys, xs = torch.nonzero(mask[0] > 0.5, as_tuple=True)
        if len(ys):
            j = int(u[1] * len(ys)) % len(ys)
            cy, cx = int(ys[j]), int(xs[j])
    if cy is None or cx is None:  # both set together
        cy, cx = int(u[1] * h), int(u[2] * w)
    y = min(max(cy - size // 2, 0), h - size)
    x = min(max(cx - size // 2, 0), w - size)
    return y, x


CROP_KEYS = ("input", "target", "mask")
PARTNER_KEYS = {"input": "input2", "target": "target2", "mask": "mask2"}
"""Batch keys of the partner frame (``CropStream(partners=True)``); ``paired`` is 1.0 where there is one."""
SHIFT_KEY = "input_shifted"
"""Batch key of the input window displaced by ``shift`` = (dy, dx) pixels (``CropStream(shift=S)``)."""
CHANNEL_ORDERS = ((0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0))
"""The non-identity orders of R, G, B (``CropStream(recolour=P)``)."""


IMAGE_KEYS = ("input", "target", PARTNER_KEYS["input"], PARTNER_KEYS["target"], SHIFT_KEY)
"""The sample keys that hold images (the others: masks, displacement, depth)."""


def recolour_images(sample: dict[str, Any], order: Sequence[int]) -> dict[str, Any]:
    """``sample`` with the RGB channels of its images in ``order`` (a fourth channel, the splat
    code, stays where it is; masks are not images)."""
    out = dict(sample)
    for key in IMAGE_KEYS:
        if key in out:
            t = out[key]
            out[key] = t[[*order, *range(3, t.shape[0])]]
    return out


class CropStream(torch.utils.data.Dataset):
    """Training crops indexed by global sample position (see module docstring). ``partners``: each
    sample also brings its partner frame's crop (``PARTNER_KEYS``, same window and flip; frame a
    itself where the view has no partner, with ``paired`` 0.0). The partner draws no random
    numbers, so frame a's crops are the same with and without it. ``shift`` = S (the net's stride):
    each sample also brings its input cut ``shift`` = (dy, dx) pixels further (``SHIFT_KEY``, so that
    ``shifted[i, j] == input[i + dy, j + dx]``), (dy, dx) not both multiples of S, drawn from a
    generator of its own so that the crops are the same with and without it. ``recolour`` = P: a
    fraction P of the samples have the RGB channels of all their images in another order
    (``CHANNEL_ORDERS``, from a generator of its own): white and black stay, a red shirt turns
    green or blue, so the network cannot lean on the training people's palette."""

    def __init__(
        self,
        pairs: PairDataset,
        crop: int,
        seed: int,
        flip: bool = True,
        partners: bool = False,
        shift: int = 0,
        recolour: float = 0.0,
    ) -> None:
        if len(pairs) == 0:
            raise fail(pairs.folder / "manifest.json", "no training views")
        w, h = pairs.manifest.size
        if crop > min(w, h):
            raise fail(pairs.folder / "manifest.json", f"crop {crop} is larger than the images ({w}x{h})")
        if shift and crop + shift > min(w, h):
            raise fail(pairs.folder / "manifest.json", f"crop {crop} + shift {shift} is larger than the images")
        self.pairs, self.crop, self.seed, self.flip, self.partners = pairs, crop, seed, flip, partners
        self.shift, self.recolour = shift, recolour
        self._perms: dict[int, torch.Tensor] = {}

    def view_index(self, k: int) -> int:
        n = len(self.pairs)
        epoch = k // n
        if epoch not in self._perms:
            if len(self._perms) > 4:
                self._perms.pop(min(self._perms))
            g = torch.Generator().manual_seed(_mix(self.seed, 1, epoch))
            self._perms[epoch] = torch.randperm(n, generator=g)
        return int(self._perms[epoch][k % n])

    def __len__(self) -> int:  # positions are unbounded; the sampler decides how many
        return 2**62

    def __getitem__(self, k: int) -> dict[str, Any]:
        i = self.view_index(k)
        s = self.pairs[i]
        gen = torch.Generator().manual_seed(_mix(self.seed, 2, k))
        y, x = person_crop(s["mask"], self.crop, gen)
        c = self.crop
        out = {key: s[key][:, y : y + c, x : x + c] for key in CROP_KEYS}
        if self.partners:
            partner = self.pairs.partner_of(i)
            b = self.pairs.load(partner) if partner is not None else s
            out |= {PARTNER_KEYS[key]: b[key][:, y : y + c, x : x + c] for key in CROP_KEYS}
        if self.shift:
            dy, dx = self._shift(k, y, x, s["input"].shape[-2:])
            out[SHIFT_KEY] = s["input"][:, y + dy : y + dy + c, x + dx : x + dx + c]
        flipped = self.flip and bool(torch.rand(1, generator=gen) < 0.5)
        if flipped:  # a mirrored person is still a person
            out = {key: t.flip(-1) for key, t in out.items()}
        if self.shift:  # mirrored, the displacement along x changes sign
            out["shift"] = torch.tensor([dy, -dx if flipped else dx])
        if self.recolour:
            g = torch.Generator().manual_seed(_mix(self.seed, 4, k))
            u = torch.rand(2, generator=g)
            if u[0] < self.recolour:
                out = recolour_images(out, CHANNEL_ORDERS[int(u[1] * len(CHANNEL_ORDERS)) % len(CHANNEL_ORDERS)])
        out["depth"] = s["depth"]
        if self.partners:
            out["paired"] = 1.0 if partner is not None else 0.0
        return out

    def _shift(self, k: int, y: int, x: int, hw: Sequence[int]) -> tuple[int, int]:
        """(dy, dx) in (-S, S), not both multiples of S, signs chosen so the window stays in the image."""
        g = torch.Generator().manual_seed(_mix(self.seed, 3, k))
        s, c = self.shift, self.crop
        d = int(torch.randint(1, s * s, (1,), generator=g))  # 0 would be no shift at all
        signs = torch.randint(0, 2, (2,), generator=g) * 2 - 1
        dy, dx = d // s * int(signs[0]), d % s * int(signs[1])
        dy = -dy if not 0 <= y + dy <= hw[0] - c else dy
        dx = -dx if not 0 <= x + dx <= hw[1] - c else dx
        return dy, dx


class StepSampler(torch.utils.data.Sampler):
    """Global sample positions for steps [start, stop) on one DDP rank:
    step s, rank r -> positions s*B*W + r*B + j, j < B."""

    def __init__(self, start: int, stop: int, batch: int, rank: int = 0, world: int = 1) -> None:
        self.start, self.stop, self.batch, self.rank, self.world = start, stop, batch, rank, world

    def __iter__(self) -> Iterator[int]:
        b, w = self.batch, self.world
        for s in range(self.start, self.stop):
            base = s * b * w + self.rank * b
            yield from range(base, base + b)

    def __len__(self) -> int:
        return max(0, self.stop - self.start) * self.batch
