"""Can a network tell the splats' spill from the person? The lever bench/spill found, learned.

bench/spill: the squares at a sparse cloud's outline stick out past the person, and removing that
spill (with the target's help) would take the input to 0.44x / 0.47x (ST-LPIPS / 1-SSIM) at 10 k
points; the shipped model clears none of it. An L1-type loss makes a net that is unsure of a pixel
keep the square's colour (the median), so this asks the question as a classification instead:
classifiers of "person or background" for the pixels a splat covers, trained by binary
cross-entropy against the target's mask on the same pairs, crops, seed and budget, each scored on
the test people of scripts/train_default.sh by

- the share of the spill they remove and of the person's covered pixels they wrongly remove
  (covered pixels whose probability of person is below 0.5);
- ST-LPIPS and 1-SSIM / the raw input of the shipped model's output with those pixels set to the
  background (hard), and composited over it by the probability (soft), beside the shipped model
  alone and the oracle (the spill removed with the target's mask);
- their cost in GMAC at 720² beside the shipped model's.

Classifiers (each logit 0 at the start: a pixel is person; RGB + the splat code as input):

- ``head``: 16 logits per 4x4 cell read linearly from the shipped fast net's MLP units (the trunk
  frozen): what a fourth output channel of the shipped design would know;
- ``head + 32 units``: 32 hidden units of its own per cell over the trunk's context and the
  cell's RGB + code, then the 16 logits;
- ``wide CNN``: a plain net at 1/2 resolution with dilated convs (receptive field ~70 px), not a
  design for the viewer but a measure of what more context buys.

Why a classifier finds so little of it: the splats are flat squares in the tangent plane, sized to
cover randomly placed points without holes (the law's edge is 2.55x the point spacing), and a flat
square of half-edge h on a surface of radius R reaches sqrt(R² + h²) - R past its silhouette. At
10 k points and 1 m (a 35 px edge) that is ~12 px for a finger (R 8 mm), ~5 px for an arm (40 mm)
and ~1 px for the torso (150 mm); at 30 k (20 px) 5.6, 1.6 and 0.4 px. How far inside the squares
the true outline lies depends on R, which the squares hide.

Data: POINTLIFT_COVERAGE_DATA, else pairs of every shared person but the script's test and
validation people, 512 px, 10 k-100 k points, generated once into .cache/bench_coverage.
Evaluation set: bench/spill's (POINTLIFT_SPILL_EVAL). Budget: POINTLIFT_COVERAGE_STEPS (default
3000; 4 with POINTLIFT_BENCH_QUICK=1), batch 8 crops of 128 px holding some of the outline.
"""

from __future__ import annotations

import math
import os
import random
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from spill import LEVELS, MODEL, Scores, eval_set, ratio_rows, score

from _variants import HUMANS, QUICK, REPO, _path, pl, script_default, splat_tag

STEPS = int(os.environ.get("POINTLIFT_COVERAGE_STEPS", "4" if QUICK else "3000"))
CROP, BATCH, LR = (32, 2, 2e-3) if QUICK else (128, 8, 2e-3)


class Head(nn.Module):
    """Per-cell logits of the person from the fast net's MLP units ``h`` (1/4 resolution), with
    ``own`` hidden units of its own over them and the cell's RGB + code, or linearly (``own`` 0)."""

    def __init__(self, hidden: int, own: int = 0):
        super().__init__()
        self.own = own
        if own:
            self.mix = nn.Conv2d(hidden, own, 1)
            self.cells = nn.Conv2d(4, own, 4, stride=4, bias=False)
        self.out = nn.Conv2d(own or hidden, 16, 1)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, h: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        if self.own:
            h = F.relu(self.mix(h) + self.cells(x))
        return F.pixel_shuffle(self.out(h), 4)


class WideCnn(nn.Module):
    """A plain classifier with a wide view: 1/2 resolution, residual dilated 3x3 convs, full-resolution end."""

    def __init__(self, width: int = 32):
        super().__init__()
        self.down = nn.Conv2d(4, width, 4, stride=2, padding=1)
        self.body = nn.ModuleList([nn.Conv2d(width, width, 3, padding=d, dilation=d) for d in (1, 2, 4, 8, 1)])
        self.up = nn.ConvTranspose2d(width, 16, 2, stride=2)
        self.fine = nn.Conv2d(16 + 4, 16, 3, padding=1)
        self.out = nn.Conv2d(16, 1, 1)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, h: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        z = F.relu(self.down(x))
        for conv in self.body:
            z = F.relu(z + conv(z))
        return self.out(F.relu(self.fine(torch.cat([F.relu(self.up(z)), x], 1))))


def training_pairs(work: Path) -> Path:
    if os.environ.get("POINTLIFT_COVERAGE_DATA"):
        return Path(os.environ["POINTLIFT_COVERAGE_DATA"])
    size, views = ("64", "1") if QUICK else ("512", "6")
    out = work / f"train_{size}_{views}_{splat_tag()}"
    if not (out / "manifest.json").exists():
        held = set(script_default("TEST_SUBJECTS").split(",")) | set(script_default("VAL_SUBJECTS").split(","))
        names = sorted(p.name for p in (HUMANS / "makehuman").iterdir() if p.is_dir())
        names += sorted(p.stem for p in (HUMANS / "anny").glob("*.glb"))
        people = [_path(n) for n in names if n not in held]
        pl("generate", *people, "--out", str(out), "--size", size, "--views-per-depth", views, "--seed", "3",
           "--points-range", "10000,100000", "--estimated-normals", "0.3", "--noise", "0.3", "--no-progress")  # fmt: skip
    return out


def outline_crops(pairs, rng: random.Random):
    """Endless batches of crops (input, person mask) that hold some of the outline, from views kept in memory."""
    cache: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}

    def crop():
        i = rng.randrange(len(pairs.views))
        if i not in cache:
            s = pairs[i]
            cache[i] = (s["input"], s["mask"])
        x, k = cache[i]
        for _ in range(20):  # a crop with person and background in it
            y0, x0 = rng.randrange(0, x.shape[1] - CROP + 1, 8), rng.randrange(0, x.shape[2] - CROP + 1, 8)
            if 0.05 < float(k[:, y0 : y0 + CROP, x0 : x0 + CROP].mean()) < 0.95:
                break
        return x[:, y0 : y0 + CROP, x0 : x0 + CROP], k[:, y0 : y0 + CROP, x0 : x0 + CROP]

    while True:
        xs, ks = zip(*[crop() for _ in range(BATCH)])
        yield torch.stack(xs), torch.stack(ks)


def train(classifier: nn.Module, net, pairs) -> float:
    """``STEPS`` of BCE over the covered pixels (cosine learning rate); returns the seconds it took."""
    torch.manual_seed(0)
    batches = outline_crops(pairs, random.Random(0))
    opt = torch.optim.Adam(classifier.parameters(), lr=LR)
    t0 = time.perf_counter()
    for step in range(STEPS):
        x, k = next(batches)
        with torch.no_grad():
            h = net.cell_features(x[:, : net.in_ch])
        logit = classifier(h, x)
        covered = (x[:, 3:4] > 0).float()
        bce = F.binary_cross_entropy_with_logits(logit, (k > 0.5).float(), reduction="none")
        loss = (bce * covered).sum() / covered.sum().clamp_min(1)
        for group in opt.param_groups:
            group["lr"] = LR * 0.5 * (1 + math.cos(math.pi * step / STEPS))
        opt.zero_grad()
        loss.backward()
        opt.step()
    return time.perf_counter() - t0


def gmac(classifier: nn.Module, hidden: int, size: int = 720) -> float:
    from pointlift.nn.arch import macs_of

    return macs_of(classifier, torch.zeros(1, hidden, size // 4, size // 4), torch.zeros(1, 4, size, size)) / 1e9


def run() -> dict:
    from pointlift.data.dataset import PairDataset
    from pointlift.nn import metrics as M
    from pointlift.nn.arch import build, count_macs, crop_to_stride
    from pointlift.nn.checkpoint import design_of, init_weights

    torch.set_num_threads(os.cpu_count() or 1)
    work = REPO / ".cache" / "bench_coverage"
    pairs = PairDataset(training_pairs(work), None, channels=4)
    net = build("fast", **design_of(MODEL, "fast"))
    init_weights(MODEL, net, "fast")
    net.eval()
    for p in net.parameters():
        p.requires_grad_(False)
    hidden = net.mix.out_channels
    classifiers = {"head": Head(hidden), "head + 32 units": Head(hidden, 32), "wide CNN": WideCnn()}
    seconds = {name: train(c, net, pairs) for name, c in classifiers.items()}

    data = eval_set(REPO / ".cache" / "bench_spill")
    views = PairDataset(data, None, channels=4)
    stlpips = M.get("stlpips_alex")
    scores: Scores = {}
    counts: dict[tuple[int, str], np.ndarray] = {}
    with torch.no_grad():
        for i, view in enumerate(views.views):
            if view.points not in LEVELS:
                continue
            sample = views[i]
            x, y, k = (crop_to_stride(sample[n], net.stride)[None] for n in ("input", "target", "mask"))
            person, covered = k > 0.5, x[:, 3:4] > 0
            out = net(x, view.depth)
            white = torch.ones_like(out)
            spill = covered & ~person
            images = {"raw input": x[:, :3], "shipped model": out,
                      "shipped model, spill removed (oracle)": torch.where(spill, white, out)}  # fmt: skip
            h = net.cell_features(x[:, : net.in_ch])
            for name, c in classifiers.items():
                p = torch.sigmoid(c(h, x))
                removed = covered & (p < 0.5)
                images[f"model + {name}, hard"] = torch.where(removed, white, out)
                images[f"model + {name}, soft"] = torch.where(covered, p * out + (1 - p) * white, out)
                n = np.array([(removed & spill).sum(), spill.sum(), (removed & person).sum(), (covered & person).sum()])
                counts[(view.points, name)] = counts.get((view.points, name), 0) + n.astype(float)
            score(scores, view.points, images, y, stlpips)
    rows, found = [], []
    for points in LEVELS:
        rows += ratio_rows(scores, points)
        for name in classifiers:
            hit, spill, wrong, person = counts[(points, name)]
            found.append({"points": f"{points // 1000}k", "classifier": name,
                          "spill removed %": round(100 * hit / spill, 1),
                          "person removed %": round(100 * wrong / person, 3)})  # fmt: skip
    cost = [{"classifier": name, "GMAC at 720²": round(gmac(c, hidden), 3),
             "train s": round(seconds[name], 1)} for name, c in classifiers.items()]  # fmt: skip
    cost.insert(0, {"classifier": "(the shipped model)", "GMAC at 720²": round(count_macs(net) / 1e9, 3)})
    n_views = len(scores[(LEVELS[0], "raw input")])
    return {
        "name": "coverage",
        "title": "Telling spill from person: classifiers of the covered pixels, and the shipped model trimmed by them",
        "rows": rows,
        "tables": [
            {"title": "The spill each classifier removes, and the person it removes with it", "rows": found},
            {"title": "Cost (720², beside the shipped model) and training time", "rows": cost},
        ],
        "notes": [
            f"{STEPS} steps of batch {BATCH}, {CROP} px crops holding some of the outline, Adam {LR} with a cosine "
            f"schedule, BCE against the target's mask over the covered pixels; pairs {pairs.folder.name} "
            f"({len(pairs.views)} views of {len(pairs.manifest.subjects)} people, none of them test or validation "
            "people); the shipped fast net's weights frozen",
            f"{n_views} views per density of {data.name} ({views.manifest.size[0]} px; the test people of "
            "scripts/train_default.sh), scored as pointlift eval scores, / the raw input of the same views",
            "hard: covered pixels whose probability of person is below 0.5 set to the background; soft: covered "
            "pixels composited over the background by it; removed: the share of the spill (covered pixels outside "
            "the target's mask) and of the person's covered pixels that hard sets to the background",
            "the heads' GMAC is what they add to the fast net (they read its MLP units); the wide CNN's is its own",
        ],
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
