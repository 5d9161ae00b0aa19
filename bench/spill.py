"""Where the error of a sparse cloud is: the outline's spill, the holes, or the inside.

At 10 k and 30 k points the shipped model is far from the issue's hole-filling targets (ST-LPIPS
0.5x the raw input). This splits the input's error by what an oracle that knows the target can
remove, each scored as `pointlift eval` scores (ST-LPIPS alex, 1-SSIM, model / raw input):

- spill removed: pixels a splat covers outside the person (the target's mask) set to the
  background, the rest of the input as it is;
- holes filled: pixels inside the person that no splat covers taken from the target;
- both;
- blind erosion: covered pixels within ``ERODE`` x the splat's edge (in pixels, at the view's
  depth and density) of the background set to it, no target needed; on the input and on the
  shipped model's output;
- pull-push: the holes given the input's own colours, the covered pixels' mean at the finest level
  of a 2x pyramid that has any (``pull_push``), once where the target says the holes are (the
  oracle's where, the input's what) and once where a closing of ``CLOSE`` x the splat's edge fills
  the coverage (no target needed), on the input and on the shipped model's output.

On domed splats (bench/results, 24 views per density) the pull-push rows part the holes' error in
two. Their colours are nearly the target's: the true holes pull-pushed score ST-LPIPS 0.701x / 0.586x
the input at 10 k / 30 k points, filled from the target 0.693x / 0.582x. Where they are is the hard
part: at 10 k points most holes are the rims of fingers and thin limbs that too few points reach,
and a blind closing finds some of them and fills gaps between limbs too (0.851x / 0.678x). Even so,
at 30 k points the blind fill alone beats the shipped model (0.714x), and on the model's output it
takes it to 0.839x / 0.711x: a fill before the net, trained with it, is where to look next.

The squares at the outline stick out past the person by up to half a splat, tens of pixels at
10 k points and 1 m: a net that knew where the outline is would remove most of the error there.
A blind erosion of one radius cannot tell a splat's overhang from a finger.

Evaluation set: POINTLIFT_SPILL_EVAL (a `pointlift generate --points-levels` dataset, e.g.
scripts/train_default.sh's eval folder's density/), else one generated once into .cache/bench_spill
from the script's test people.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import torch

from _variants import QUICK, REPO, _path, pl, script_default, splat_tag
from pointlift.splat.fill import closing, edge_px, grow, pull_push

MODEL = Path(os.environ.get("POINTLIFT_SPILL_MODEL", REPO / "models/default/model.onnx"))
LEVELS = (10000, 30000)
ERODE = 0.15
"""Blind erosion radius as a share of the splat's edge (0.3 and 0.45 were worse at both densities)."""
CLOSE = 0.15
"""Closing radius of the blind pull-push fill as a share of the splat's edge (0.25, 0.35 and 0.5 were
worse at 10 k points, 0.25 the same at 30 k)."""


def eval_set(work: Path) -> Path:
    if os.environ.get("POINTLIFT_SPILL_EVAL"):
        return Path(os.environ["POINTLIFT_SPILL_EVAL"])
    size, views = ("256", "1") if QUICK else ("720", "2")
    out = work / f"density_{size}_{views}_{splat_tag()}"
    if not (out / "manifest.json").exists():
        people = [_path(n) for n in script_default("TEST_SUBJECTS").split(",")]
        pl("generate", *people, "--out", str(out), "--size", size, "--views-per-depth", views, "--seed", "1",
           "--points-levels", ",".join(map(str, LEVELS)), "--no-progress")  # fmt: skip
    return out


def splat_px(manifest, view) -> float:
    """The splat's edge in pixels at the view's depth, its spacing scaled from the law's reference
    density (100 k points) by sqrt(100 k / points): what the viewer's density-aware size draws."""
    from pointlift.splat.params import SplatParams

    params = SplatParams.from_dict(manifest.splat)
    return edge_px(params, view.depth, math.sqrt(1e5 / view.points), view.intrinsics[0][0])


Scores = dict[tuple[int, str], list[tuple[float, float]]]
"""(points, image name) -> (ST-LPIPS, 1-SSIM) against the target, one per view."""


def score(scores: Scores, points: int, images: dict[str, torch.Tensor], target: torch.Tensor, stlpips) -> None:
    """Each image's ST-LPIPS and 1-SSIM against ``target``, added to ``scores`` under (points, its name)."""
    from pointlift.nn import metrics as M

    for name, img in images.items():
        scores.setdefault((points, name), []).append(
            (float(stlpips(img, target)[0]), float(M.one_minus_ssim(img, target)[0]))
        )


def level_views(pairs, levels, stride: int):
    """(view, input, target, person) of each view of ``pairs`` at one of ``levels`` points: the
    input (RGB + splat code) and target as 1CHW cut to ``stride``, person the target's mask (bool)."""
    from pointlift.nn.arch import crop_to_stride

    for i, view in enumerate(pairs.views):
        if view.points in levels:
            sample = pairs[i]
            yield (view, crop_to_stride(sample["input"], stride)[None], crop_to_stride(sample["target"], stride)[None],
                   crop_to_stride(sample["mask"], stride)[None] > 0.5)  # fmt: skip


def ratio_rows(scores: Scores, points: int) -> list[dict]:
    """A row per image of one density: its mean ST-LPIPS and 1-SSIM / the raw input's on the same views."""
    base = np.mean(scores[(points, "raw input")], axis=0)
    rows = []
    for name in [k for p, k in scores if p == points and k != "raw input"]:
        st, ss = np.mean(scores[(points, name)], axis=0) / base
        rows.append({"points": f"{points // 1000}k", "image": name, "ST-LPIPS ×input": round(float(st), 3),
                     "1-SSIM ×input": round(float(ss), 3)})  # fmt: skip
    return rows


def run() -> dict:
    import onnxruntime as ort

    from pointlift.data.dataset import PairDataset
    from pointlift.export import run_onnx
    from pointlift.model_meta import data_channels, read_metadata
    from pointlift.nn import metrics as M
    from pointlift.nn.arch import rgb_of

    data = eval_set(REPO / ".cache" / "bench_spill")
    meta = read_metadata(MODEL)
    pairs = PairDataset(data, None, channels=max(4, data_channels(meta)))
    sess = ort.InferenceSession(str(MODEL), providers=["CPUExecutionProvider"])
    s = int(meta.get("stride", 1))
    stlpips = M.get("stlpips_alex")
    scores: Scores = {}
    share: dict[int, list[tuple[float, float]]] = {}
    with torch.no_grad():
        for view, x, y, person in level_views(pairs, LEVELS, s):
            rgb, covered = x[:, :3], x[:, 3:4] > 0
            white = torch.ones_like(rgb)
            out = rgb_of(run_onnx(sess, x[:, : data_channels(meta)], meta, view.depth))
            px = splat_px(pairs.manifest, view)
            near_bg = grow(~covered, max(1, round(ERODE * px)))
            filled = pull_push(rgb, covered)
            closed = closing(covered, max(1, round(CLOSE * px))) & ~covered
            images = {
                "raw input": rgb,
                "shipped model": out,
                "input, spill removed (oracle)": torch.where(person, rgb, white),
                "input, holes filled (oracle)": torch.where(person & ~covered, y, rgb),
                "input, both (oracle)": torch.where(person & ~covered, y, torch.where(person, rgb, white)),
                f"input, eroded {ERODE} splat": torch.where(near_bg, white, rgb),
                f"shipped model, eroded {ERODE} splat": torch.where(near_bg, white, out),
                "input, true holes pull-pushed (oracle where)": torch.where(person & ~covered, filled, rgb),
                f"input, closed {CLOSE} splat and pull-pushed": torch.where(closed, filled, rgb),
                f"shipped model, closed {CLOSE} splat and pull-pushed": torch.where(
                    closed, pull_push(out, covered), out
                ),
            }
            score(scores, view.points, images, y, stlpips)
            spill = covered & ~person
            cleared = spill & ((out - white).abs().amax(dim=1, keepdim=True) < 0.1)  # the model drew background there
            share.setdefault(view.points, []).append(
                (
                    float(spill.float().mean()),
                    float((person & ~covered).float().mean()),
                    float(cleared.sum() / spill.sum().clamp_min(1)),
                )
            )
    rows, outline = [], []
    for points in LEVELS:
        rows += ratio_rows(scores, points)
        spill, holes, cleared = np.mean(share[points], axis=0) * 100
        outline.append({"points": f"{points // 1000}k", "spill % of the image": round(float(spill), 2),
                        "holes % of the image": round(float(holes), 2),
                        "spill the model clears %": round(float(cleared), 1)})  # fmt: skip
    return {
        "name": "spill",
        "title": "Where a sparse cloud's error is: the outline's spill, the holes, the inside (model / raw input)",
        "rows": rows,
        "tables": [
            {
                "title": "The spill and the holes of the raw input, and the spill the shipped model clears",
                "rows": outline,
            }
        ],
        "notes": [
            f"{len(share[LEVELS[0]])} views per density of {data.name} ({pairs.manifest.size[0]} px; the test "
            f"people of scripts/train_default.sh, every camera at {', '.join(f'{p // 1000} k' for p in LEVELS)} points), "
            f"model {MODEL.name}; scored as pointlift eval scores (ST-LPIPS alex, 1-SSIM against the dense target)",
            "spill: pixels a splat covers outside the person (the target's mask); holes: pixels of the person no "
            "splat covers; oracle rows use the target, the eroded rows do not; the spill the model clears: the share of "
            "spill pixels its output draws as background (every channel within 0.1 of it), mean over views",
            f"eroded: covered pixels within {ERODE} x the splat's edge in pixels (at the view's depth, spacing "
            "scaled by sqrt(100 k / points)) of uncovered ones set to the background",
            "pull-pushed: pixels given the mean colour of the covered ones in the smallest 2^l block around them "
            f"that has any; where: the target's holes (oracle), or the pixels a closing of {CLOSE} x the splat's "
            "edge adds to the coverage (blind)",
        ],
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
