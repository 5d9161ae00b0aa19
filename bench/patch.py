"""The patch a bent splat is drawn on (``SplatParams.patch``): what each size costs and what it scores.

A bent splat is a grid of patch x patch vertices, each bent onto the sphere of its point's
curvature: 4 x 4 (18 triangles, the default, what the default model trained on), 3 x 3 (8) or
2 x 2 (the square's own 2 triangles, its 4 corners bent in: the cost of a flat square). Every
corner lies on the sphere, so no patch reaches past a limb's silhouette; a coarser one cuts
more of the splat off with its chords and leaves more holes.

Scores: the test people of scripts/train_default.sh at 10 k-300 k points, 1-6 m, 720² (1 view
per depth, person and density; 256² with POINTLIFT_BENCH_QUICK=1), drawn from the same clouds and
cameras as flat squares and on each patch; ST-LPIPS and 1-SSIM of the input and of the shipped
model on it against the dense target, over the default (4 x 4) input, and the model over its own
input (the model card's ratio); each input's spill and holes.

Cost: the viewer's frame time for each (``web/bench/bent.mjs``: one person of 10 k and 100 k points
at 2 m, the expanded and the instanced draw paths), side by side in one browser. On a machine
without a GPU that is SwiftShader, a CPU rasteriser: its ratios say what the triangles cost where
vertex work is dear, not a headset's milliseconds.
"""

from __future__ import annotations

import json

import numpy as np
import torch

from _variants import QUICK, REPO
from _web import run_web_bench
from bent import LEVELS, views
from spill import MODEL, level_views

# what each row draws: its data set's name and splat parameters, and its triangles per splat
KINDS = {
    "flat squares": ("flat", {"bend": False}, 2),
    "bent, 2 x 2": ("patch2", {"patch": 2}, 2),
    "bent, 3 x 3": ("patch3", {"patch": 3}, 8),
    "bent, 4 x 4": ("patch4", {"patch": 4}, 18),
}
DEFAULT = "bent, 4 x 4"


def scores() -> tuple[list[dict], int]:
    import onnxruntime as ort

    from pointlift.data.dataset import PairDataset
    from pointlift.evaluate import density_key
    from pointlift.export import run_onnx
    from pointlift.model_meta import data_channels, read_metadata
    from pointlift.nn import metrics as M
    from pointlift.nn.arch import rgb_of

    work = REPO / ".cache" / "bench_bent"
    meta = read_metadata(MODEL)
    chans = max(4, data_channels(meta))
    sets = {
        kind: PairDataset(views(work, name, splat, 1), None, channels=chans) for kind, (name, splat, _) in KINDS.items()
    }
    sess = ort.InferenceSession(str(MODEL), providers=["CPUExecutionProvider"])
    s = int(meta.get("stride", 1))
    stlpips = M.get("stlpips_alex")
    # (points, kind) -> per view: ST-LPIPS and 1-SSIM of the input, of the model; spill and holes
    got: dict[tuple[int, str], list[list[float]]] = {}
    with torch.no_grad():
        for kind, pairs in sets.items():
            for view, x, y, person in level_views(pairs, LEVELS, s):
                rgb, covered = x[:, :3], x[:, 3:4] > 0
                out = rgb_of(run_onnx(sess, x[:, : data_channels(meta)], meta, view.depth))
                got.setdefault((view.points, kind), []).append([
                    float(stlpips(rgb, y)[0]), float(M.one_minus_ssim(rgb, y)[0]),
                    float(stlpips(out, y)[0]), float(M.one_minus_ssim(out, y)[0]),
                    float((covered & ~person).float().mean()) * 100, float((person & ~covered).float().mean()) * 100,
                ])  # fmt: skip
    rows = []
    for points in LEVELS:
        ref = np.mean(got[(points, DEFAULT)], axis=0)
        for kind in KINDS:
            st_in, ss_in, st_out, ss_out, spill, holes = np.mean(got[(points, kind)], axis=0)
            rows.append({
                "points": density_key(points), "splats": kind, "triangles per splat": KINDS[kind][2],
                "input ST-LPIPS ×4x4 input": round(float(st_in / ref[0]), 3),
                "model ST-LPIPS ×4x4 input": round(float(st_out / ref[0]), 3),
                "model ST-LPIPS ×own input": round(float(st_out / st_in), 3),
                "input 1-SSIM ×4x4 input": round(float(ss_in / ref[1]), 3),
                "model 1-SSIM ×4x4 input": round(float(ss_out / ref[1]), 3),
                "spill %": round(float(spill), 2), "holes %": round(float(holes), 2),
            })  # fmt: skip
    return rows, len(got[(LEVELS[0], DEFAULT)])


def frame_times() -> tuple[list[dict], str]:
    counts = "10000" if QUICK else "10000,100000"
    result = json.loads(run_web_bench("bent.mjs", "--counts", counts, "--patches", "2,3,4").strip().splitlines()[-1])
    flat = {(r["count"], r["mode"]): r["medianMs"] for r in result["rows"] if not r["bend"]}
    rows = []
    for r in result["rows"]:
        kind = f"bent, {r['patch']} x {r['patch']}" if r["bend"] else "flat squares"
        rows.append({"points": r["count"], "draw path": "expanded" if r["mode"] == "splat" else "instanced", "splats": kind,
                     "ms per frame": round(r["medianMs"], 1), "×flat": round(r["medianMs"] / flat[(r["count"], r["mode"])], 2),
                     "frames": r["frames"]})  # fmt: skip
    return rows, "640x480, one person at 2 m, SwiftShader (headless Chromium)"


def run() -> dict:
    rows, n = scores()
    cost, where = frame_times()
    return {
        "name": "patch",
        "title": "The patch a bent splat is drawn on (SplatParams.patch): scores and the viewer's frame time",
        "rows": rows,
        "tables": [{"title": f"The viewer's frame time ({where}, median of the timed frames)", "rows": cost}],
        "notes": [
            f"{n} views per density (the test people of scripts/train_default.sh, 1-6 m), each drawn from the same clouds "
            f"and cameras as flat squares and bent on each patch; model {MODEL.relative_to(REPO)} (trained on 4 x 4); "
            "ST-LPIPS alex and 1-SSIM against the dense target as pointlift eval scores them",
            "×4x4 input: over the default input of the same views; ×own input: the model over the input it was given "
            "(the model card's ratio); spill: pixels a splat covers outside the person; holes: person pixels no splat covers",
            "the viewer draws flat squares as the plain 2 x 2 square whatever the patch; bent 2 x 2 is that square with its "
            "corners bent in, so it costs what flat costs",
        ],
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
