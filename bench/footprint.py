"""Footprint colours against point colours: what a sparse cloud's own colours are worth.

A mesh sample stands for area / N of the surface. ``generate --colors point`` gives it the texel
at its point, which aliases: a striped shirt at 10 k points (a sample every ~2 cm) turns into
random pink and black blocks, and no network can tell which stripe each block came from
(bench/limit.py). ``--colors footprint`` (the default) averages the texture over the sample's
square, as a sensor pixel of that size integrates, and as the viewer's own sampler does
(web/src/splat/footprint.ts).

The same people, cameras and points (bent.py's views, seed 1, bent splats) under both rules;
per density, the raw input's and the shipped model's ST-LPIPS (alex), 1-SSIM and L1 against the
dense target, absolute (the target is the same under both rules), and the model / input ratio
that the model card reports. A strip of the first 1 m view at 10 k points (point input, footprint
input, target, the model on each) goes to .cache/bench_footprint/strip.png: it shows test people,
so it is never committed.
"""

from __future__ import annotations

import numpy as np
import torch

from _variants import REPO
from bent import LEVELS, views
from spill import MODEL, level_views

RULES = ("point", "footprint")


def run() -> dict:
    import onnxruntime as ort
    from PIL import Image

    from pointlift.data.dataset import PairDataset
    from pointlift.evaluate import density_key
    from pointlift.export import run_onnx
    from pointlift.model_meta import data_channels, read_metadata
    from pointlift.nn import metrics as M
    from pointlift.nn.arch import rgb_of

    meta = read_metadata(MODEL)
    chans = max(4, data_channels(meta))
    work = REPO / ".cache" / "bench_footprint"
    sets = {r: PairDataset(views(work, r, {"bend": True}, colors=r), None, channels=chans) for r in RULES}
    sess = ort.InferenceSession(str(MODEL), providers=["CPUExecutionProvider"])
    stlpips = M.get("stlpips_alex")
    s = int(meta.get("stride", 1))
    scores: dict[tuple[int, str, str], list[tuple[float, float, float]]] = {}
    strip = None
    with torch.no_grad():
        walks = [level_views(sets[r], LEVELS, s) for r in RULES]
        for (view, xp, y, _), (view_f, xf, y_f, _) in zip(*walks):
            assert (view.subject, view.points, view.depth) == (view_f.subject, view_f.points, view_f.depth)
            assert torch.equal(y, y_f)  # the colour rule changes the input only
            images = {}
            for rule, x in zip(RULES, (xp, xf)):
                images[(rule, "input")] = rgb_of(x)
                images[(rule, "model")] = rgb_of(run_onnx(sess, x[:, : data_channels(meta)], meta, view.depth))
            for (rule, image), img in images.items():
                score = (float(stlpips(img, y)[0]), float(M.one_minus_ssim(img, y)[0]), float(M.l1(img, y).mean()))
                scores.setdefault((view.points, rule, image), []).append(score)
            if strip is None and view.points == LEVELS[0] and abs(view.depth - 1.0) < 1e-6:
                order = [images[("point", "input")], images[("footprint", "input")], y,
                         images[("point", "model")], images[("footprint", "model")]]  # fmt: skip
                strip = torch.cat(order, dim=3)[0].clamp(0, 1).permute(1, 2, 0).numpy()
    if strip is not None:
        work.mkdir(parents=True, exist_ok=True)
        Image.fromarray((strip * 255 + 0.5).astype(np.uint8)).save(work / "strip.png")
    rows = []
    for points in LEVELS:
        for rule in RULES:
            inp = np.mean(scores[(points, rule, "input")], axis=0)
            out = np.mean(scores[(points, rule, "model")], axis=0)
            rows.append({"points": density_key(points), "colours": rule,
                         "input ST-LPIPS": round(float(inp[0]), 4), "model ST-LPIPS": round(float(out[0]), 4),
                         "input 1-SSIM": round(float(inp[1]), 4), "model 1-SSIM": round(float(out[1]), 4),
                         "input L1": round(float(inp[2]), 4), "model L1": round(float(out[2]), 4),
                         "ST-LPIPS model/input": round(float(out[0] / inp[0]), 3),
                         "1-SSIM model/input": round(float(out[1] / inp[1]), 3)})  # fmt: skip
    n = len(scores[(LEVELS[0], "point", "input")])
    return {
        "name": "footprint",
        "title": "Footprint colours against point colours: raw input and shipped model against the dense target",
        "rows": rows,
        "notes": [
            f"{n} views per density ({sets['point'].manifest.size[0]} px, bent splats; the test people of "
            f"scripts/train_default.sh, 1-6 m), the same cameras and points under both colour rules; model "
            f"{MODEL.relative_to(REPO)} (trained on point colours); scores against the dense target, which both "
            "rules share, so the absolute figures compare across rules and the ratios do not",
        ],
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
