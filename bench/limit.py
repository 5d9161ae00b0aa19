"""What a sparse cloud can carry: the best any reconstruction of its colours could score.

N points spread over a person's surface area A are one colour sample per A / N of surface: at
10 k points a sample every ~1.4 cm, 11 px at 1 m at 720². Detail finer than that (a shirt's
stripes, an eyebrow) is not in the cloud. An oracle that knows the target draws what the samples
could at best hold, each on the target's own outline (no spill, no holes):

- footprint average: the target's colour averaged over squares of the sample spacing
  sqrt(A / N) in pixels at the view's depth, then smoothly interpolated (bilinear) - an ideal
  low-pass of the surface at the cloud's sampling rate, better than a real cloud, whose point
  colours are point samples and alias;
- the same, blocky (nearest): each footprint one flat colour, as the splats draw it;
- at half the spacing: what 4x the points could carry;

and one reconstruction that needs no oracle: the input's colours smoothed over half a footprint
(a Gaussian of sigma = spacing / 2 over the covered pixels), what averaging the aliased samples
recovers.

Each is scored as `pointlift eval` scores (ST-LPIPS alex and 1-SSIM against the dense target) over
the raw (bent) input of the same view, beside the shipped model over the same input (the model
card's ratio). A ratio the oracles do not reach needs detail the samples do not hold (a learned
prior over clothing: invented texture); one they reach is within what the cloud carries, and the
distance from the model to them is the model's. The oracle's colours are the surface's true
averages; a cloud's are point samples of it, which alias (a striped shirt at 10 k points is random
pink and black blocks), so the oracles bound from below what a network can do from a cloud.

Views: bent.py's (the test people of scripts/train_default.sh, 2 per depth, person and density at
720², 1 at 256² with POINTLIFT_BENCH_QUICK=1) at 10 k and 30 k points, with point colours
(generate --colors point, the rule before footprint colours; bench/footprint.py compares the two).
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F

from _variants import REPO, _path
from bent import views
from spill import MODEL, level_views

LEVELS = (10_000, 30_000)
IMAGES = (
    "model",
    "footprint average",
    "footprint average, blocky",
    "footprint average at half the spacing",
    "input smoothed over half a footprint (no oracle)",
)


def surface_area(name: str) -> float:
    """The person's surface area in m² (rest pose), as `pointlift generate` loads it."""
    from pointlift.assets import load_subject
    from pointlift.assets.sample import surface_area

    mesh = load_subject(_path(name)).mesh(None)
    assert mesh is not None
    return surface_area(mesh)


def footprint(target: torch.Tensor, person: torch.Tensor, edge: float, mode: str) -> torch.Tensor:
    """The target's colour averaged over ``edge``-pixel squares of the person (the background does
    not bleed in), interpolated back to full size by ``mode``, on the target's own outline."""
    f = max(1, round(edge))
    if f == 1:
        return target
    h, w = target.shape[-2:]
    area = F.avg_pool2d(person, f, ceil_mode=True)
    mean = F.avg_pool2d(target * person, f, ceil_mode=True) / area.clamp_min(1e-6)
    if mode == "bilinear":  # empty cells would pull the colour towards black: fill them from their neighbours
        filled = (area > 0).float()
        mean = (
            F.avg_pool2d(mean * filled, 3, 1, 1) / F.avg_pool2d(filled, 3, 1, 1).clamp_min(1e-6) * (1 - filled)
            + mean * filled
        )
    up = F.interpolate(mean, scale_factor=f, mode=mode, **({"align_corners": False} if mode == "bilinear" else {}))
    return up[..., :h, :w] * person + target * (1 - person)


def smoothed(image: torch.Tensor, covered: torch.Tensor, sigma: float) -> torch.Tensor:
    """``image`` blurred by a Gaussian of ``sigma`` px over the covered pixels only (normalised
    convolution: the background does not bleed in); uncovered pixels as they were."""
    r = max(1, int(3 * sigma))
    t = torch.arange(-r, r + 1, dtype=torch.float32)
    g = torch.exp(-(t**2) / (2 * sigma**2))
    g = g / g.sum()

    def blur(a: torch.Tensor) -> torch.Tensor:
        c = a.shape[1]
        a = F.conv2d(F.pad(a, (r, r, 0, 0), mode="replicate"), g.view(1, 1, 1, -1).repeat(c, 1, 1, 1), groups=c)
        return F.conv2d(F.pad(a, (0, 0, r, r), mode="replicate"), g.view(1, 1, -1, 1).repeat(c, 1, 1, 1), groups=c)

    return torch.where(covered > 0, blur(image * covered) / blur(covered).clamp_min(1e-6), image)


def run() -> dict:
    import onnxruntime as ort

    from pointlift.data.dataset import PairDataset
    from pointlift.evaluate import density_key, depth_key
    from pointlift.export import run_onnx
    from pointlift.model_meta import data_channels, read_metadata
    from pointlift.nn import metrics as M
    from pointlift.nn.arch import rgb_of

    meta = read_metadata(MODEL)
    chans = max(4, data_channels(meta))  # the splat code says which pixels a splat covers
    # point colours (generate --colors point): what the oracles bound is a cloud whose colours alias
    pairs = PairDataset(
        views(REPO / ".cache" / "bench_bent", "bent", {"bend": True}, colors="point"), None, channels=chans
    )
    sess = ort.InferenceSession(str(MODEL), providers=["CPUExecutionProvider"])
    s = int(meta.get("stride", 1))
    stlpips = M.get("stlpips_alex")
    areas = {name: surface_area(name) for name in sorted({v.subject for v in pairs.views})}
    scores: dict[tuple[int, str, str], list[tuple[float, float]]] = {}
    with torch.no_grad():
        for view, x, y, inside in level_views(pairs, LEVELS, s):
            person = inside.float()
            covered = (x[:, 3:4] > 0).float()
            edge = view.intrinsics[0][0] * math.sqrt(areas[view.subject] / view.points) / view.depth
            images = {
                "input": rgb_of(x),
                "model": rgb_of(run_onnx(sess, x[:, : data_channels(meta)], meta, view.depth)),
                "footprint average": footprint(y, person, edge, "bilinear"),
                "footprint average, blocky": footprint(y, person, edge, "nearest"),
                "footprint average at half the spacing": footprint(y, person, edge / 2, "bilinear"),
                "input smoothed over half a footprint (no oracle)": smoothed(rgb_of(x), covered, max(0.3, edge / 2)),
            }
            for name, img in images.items():
                score = (float(stlpips(img, y)[0]), float(M.one_minus_ssim(img, y)[0]))
                for depth in ("all", depth_key(view.depth)):
                    scores.setdefault((view.points, depth, name), []).append(score)
    rows, per_depth = [], []
    depths = sorted({d for _, d, _ in scores if d != "all"}, key=lambda d: float(d[:-1]))
    for points in LEVELS:
        base = np.mean(scores[(points, "all", "input")], axis=0)
        for name in IMAGES:
            value = np.mean(scores[(points, "all", name)], axis=0) / base
            rows.append({"points": density_key(points), "image": name,
                         "ST-LPIPS ×input": round(float(value[0]), 3), "1-SSIM ×input": round(float(value[1]), 3)})  # fmt: skip
        for depth in depths:
            base_d = np.mean(scores[(points, depth, "input")], axis=0)
            row: dict = {"points": density_key(points), "depth": depth, "input ST-LPIPS": round(float(base_d[0]), 4)}
            for name in IMAGES:
                row[name] = round(float(np.mean(scores[(points, depth, name)], axis=0)[0] / base_d[0]), 3)
            per_depth.append(row)
    n = len(scores[(LEVELS[0], "all", "input")])
    return {
        "name": "limit",
        "title": "What a sparse cloud can carry: oracle reconstructions at the cloud's sample spacing beside the model",
        "rows": rows,
        "tables": [
            {
                "title": "ST-LPIPS ×input per depth (the mean over depths weighs 1 m most: its raw scores are largest)",
                "rows": per_depth,
            }
        ],
        "notes": [
            f"{n} views per density ({pairs.manifest.size[0]} px, bent splats; the test people of scripts/train_default.sh, "
            f"1-6 m); model {MODEL.relative_to(REPO)}; every figure over the raw input of the same views (the model "
            "card's ratio), ST-LPIPS alex and 1-SSIM against the dense target as pointlift eval scores them",
            "footprint average: the target averaged over squares of the sample spacing sqrt(area / points) at the "
            "view's depth (surface areas " + ", ".join(f"{k} {v:.2f} m²" for k, v in areas.items()) + "), "
            "bilinear back to full size, on the target's outline: the best the cloud's colours could hold",
        ],
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
