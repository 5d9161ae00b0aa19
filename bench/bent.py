"""Splats bent over their point's curvature vs flat squares: the spill past the outline, and the holes.

A flat square of half-edge h tangent to a limb of radius R reaches sqrt(R^2 + h^2) - R past the
silhouette (bench/coverage.py's docstring): at 10 k points and 1 m, ~12 px for a finger and ~5
for an arm, and no network trained so far removes much of it (bench/coverage.py). Bent over a
sphere of the point's curvature (``SplatParams.bend``, ``splat.curvature``; ``shaders/splat.vert``
maps each patch corner onto that sphere), a splat never reaches past the sphere's silhouette and
stays flat where the surface is.

Measured on the test people of scripts/train_default.sh at 10 k-300 k points, 1-6 m, drawn both
ways from the same clouds and cameras (the same seed): each input's spill and holes, ST-LPIPS and
1-SSIM of the input and of the shipped model on it, as ratios to the flat input (what the viewer
drew before) and, for the model, to the input it was given; and the oracle of bench/spill.py (the
flat input with its spill removed by the target's mask).

Views: 2 per depth, person and density at 720² (1 at 256² with POINTLIFT_BENCH_QUICK=1).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from _variants import QUICK, REPO, _path, pl, script_default, splat_tag
from spill import MODEL

LEVELS = (10_000, 30_000, 100_000, 300_000)
IMAGES = (
    "flat input",
    "bent input",
    "model on the flat input",
    "model on the bent input",
    "flat input, spill removed (oracle)",
)


def views(work: Path, name: str, splat: dict, per_depth: int = 2, colors: str | None = None) -> Path:
    """The test people at every level, drawn with ``splat`` over the SplatParams defaults and
    ``colors`` (``generate --colors``; None: its default) (made once, seed 1: the same clouds and
    cameras for any ``splat`` and ``colors``)."""
    size, per_depth = (256, 1) if QUICK else (720, per_depth)
    out = work / f"density_{size}_{per_depth}_{name}_{splat_tag(splat, colors)}"
    if not (out / "manifest.json").exists():
        params = work / f"{out.name}.json"
        params.parent.mkdir(parents=True, exist_ok=True)
        params.write_text(json.dumps(splat))
        people = [_path(n) for n in script_default("TEST_SUBJECTS").split(",")]
        pl("generate", *people, "--out", str(out), "--size", str(size), "--views-per-depth", str(per_depth), "--seed", "1",
           "--points-levels", ",".join(map(str, LEVELS)), "--splat", str(params), "--no-progress",
           *(("--colors", colors) if colors else ()))  # fmt: skip
    return out


def run() -> dict:
    import onnxruntime as ort

    from pointlift.data.dataset import PairDataset
    from pointlift.evaluate import density_key
    from pointlift.export import run_onnx
    from pointlift.model_meta import data_channels, read_metadata
    from pointlift.nn import metrics as M
    from pointlift.nn.arch import crop_to_stride, rgb_of

    work = REPO / ".cache" / "bench_bent"
    meta = read_metadata(MODEL)
    chans = max(4, data_channels(meta))
    sets = {
        bend: PairDataset(views(work, "bent" if bend else "flat", {"bend": bend}), None, channels=chans)
        for bend in (False, True)
    }
    sess = ort.InferenceSession(str(MODEL), providers=["CPUExecutionProvider"])
    s = int(meta.get("stride", 1))
    stlpips = M.get("stlpips_alex")
    scores: dict[tuple[int, str], list[tuple[float, float]]] = {}
    cover: dict[tuple[int, str], list[tuple[float, float]]] = {}
    with torch.no_grad():
        for i, view in enumerate(sets[False].views):
            assert sets[True].views[i].id == view.id  # the same seed: the same views
            images = {}
            for bend, pairs in sets.items():
                kind = "bent" if bend else "flat"
                sample = pairs[i]
                x = crop_to_stride(sample["input"], s)[None]
                y = crop_to_stride(sample["target"], s)[None]
                person = crop_to_stride(sample["mask"], s)[None] > 0.5
                rgb, covered = x[:, :3], x[:, 3:4] > 0
                images[f"{kind} input"] = rgb
                images[f"model on the {kind} input"] = rgb_of(
                    run_onnx(sess, x[:, : data_channels(meta)], meta, view.depth)
                )
                if not bend:
                    images["flat input, spill removed (oracle)"] = torch.where(person, rgb, torch.ones_like(rgb))
                cover.setdefault((view.points, kind), []).append(
                    (float((covered & ~person).float().mean()), float((person & ~covered).float().mean()))
                )
            for name, img in images.items():
                scores.setdefault((view.points, name), []).append(
                    (float(stlpips(img, y)[0]), float(M.one_minus_ssim(img, y)[0]))
                )
    rows, outline = [], []
    for points in LEVELS:
        flat = np.mean(scores[(points, "flat input")], axis=0)
        for name in IMAGES:
            value = np.mean(scores[(points, name)], axis=0)
            own = None
            if name.startswith("model on the"):
                own = value / np.mean(scores[(points, name.replace("model on the ", ""))], axis=0)
            rows.append({
                "points": density_key(points), "image": name,
                "ST-LPIPS": round(float(value[0]), 4), "ST-LPIPS ×flat input": round(float(value[0] / flat[0]), 3),
                "1-SSIM ×flat input": round(float(value[1] / flat[1]), 3),
                "ST-LPIPS ×own input": "" if own is None else round(float(own[0]), 3),
                "1-SSIM ×own input": "" if own is None else round(float(own[1]), 3),
            })  # fmt: skip
        for kind in ("flat", "bent"):
            spill, holes = np.mean(cover[(points, kind)], axis=0) * 100
            outline.append({"points": density_key(points), "splats": kind, "spill % of the image": round(float(spill), 2),
                            "holes % of the image": round(float(holes), 2)})  # fmt: skip
    n = len(cover[(LEVELS[0], "flat")])
    return {
        "name": "bent",
        "title": "Splats bent over their point's curvature vs flat squares: scores, spill and holes per density",
        "rows": rows,
        "tables": [{"title": "The spill and the holes of each input", "rows": outline}],
        "notes": [
            f"{n} views per density ({sets[False].manifest.size[0]} px; the test people of scripts/train_default.sh, "
            "1-6 m), drawn from the same clouds and cameras as flat squares (bend off) and bent ones (the default); "
            f"model {MODEL.relative_to(REPO)}, trained on {'bent' if meta['splat'].get('bend') else 'flat'} splats; "
            "ST-LPIPS alex and 1-SSIM against "
            "the dense target, as pointlift eval scores them",
            "×flat input: over the flat input on the same views (what the viewer drew before); ×own input: the model "
            "over the input it was given (the model card's ratio)",
            "spill: pixels a splat covers outside the person (the target's mask); holes: pixels of the person no splat covers",
        ],
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
