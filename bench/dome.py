"""Domed splats (``SplatParams.dome``) against flat squares: the raw input, the model on it, its motion, its cost.

Flat squares of one surface overlap (a splat is wider than the point spacing, or there are holes),
and the depth test keeps whichever square is a hair in front: a pixel often shows a point a whole
half-splat away while a nearer one lies under it, and as the body moves the winner of a wide patch
flips at once. Domed, each fragment's depth is pushed back by ``dome`` x its distance from its
point (``shaders/splat.frag``), so overlaps are shared as a Voronoi diagram shares them (each pixel
the nearest point's colour) and move as smoothly as the points do; surfaces further apart than a
dome's height still hide each other.

Scores: the test people of scripts/train_default.sh at 10 k-300 k points, 1-6 m, 720² (1 view per
depth, person and density; 256² with POINTLIFT_BENCH_QUICK=1), drawn from the same clouds and
cameras at each dome: L1, 1-SSIM and ST-LPIPS of the input against the dense target, over the flat
input's, and the shipped model's on each input, over the flat input's and over its own input's.
Motion: the card's walking person (CesiumMan, a still camera at 72 Hz, 12 frames at 1 and 2 m):
twarp of each input and of the model's output (``pointlift eval``), over the flat input's.
Cost: the viewer's frame time at each dome (``web/bench/bent.mjs``, SwiftShader, as bench/patch.py).
"""

from __future__ import annotations

import json

import numpy as np
import torch

from _variants import HUMANS, QUICK, REPO, pl, splat_tag
from _web import run_web_bench
from bent import LEVELS, views
from spill import MODEL, level_views

DOMES = (0.0, 0.5, 1.0)
WALKER = HUMANS / "animated" / "cesiumman" / "CesiumMan.glb"


def _splat(dome: float) -> dict:
    return {"dome": dome}


def scores() -> tuple[list[dict], int]:
    import onnxruntime as ort

    from pointlift.data.dataset import PairDataset
    from pointlift.evaluate import density_key
    from pointlift.export import run_onnx
    from pointlift.model_meta import data_channels, read_metadata
    from pointlift.nn import metrics as M
    from pointlift.nn.arch import rgb_of

    work = REPO / ".cache" / "bench_dome"
    meta = read_metadata(MODEL)
    chans = max(4, data_channels(meta))
    sess = ort.InferenceSession(str(MODEL), providers=["CPUExecutionProvider"])
    s = int(meta.get("stride", 1))
    stlpips = M.get("stlpips_alex")
    got: dict[tuple[int, float], list[list[float]]] = {}  # (points, dome) -> per view: input L1, 1-SSIM, ST; model's
    with torch.no_grad():
        for dome in DOMES:
            pairs = PairDataset(views(work, f"dome{dome}", _splat(dome), 1), None, channels=chans)
            for view, x, y, _ in level_views(pairs, LEVELS, s):
                rgb = x[:, :3]
                out = rgb_of(run_onnx(sess, x[:, : data_channels(meta)], meta, view.depth))
                got.setdefault((view.points, dome), []).append(
                    [float(f(img, y)[0]) for img in (rgb, out) for f in (M.l1, M.one_minus_ssim, stlpips)]
                )
    rows = []
    for points in LEVELS:
        flat = np.mean(got[(points, 0.0)], axis=0)[:3]
        for dome in DOMES:
            m = np.mean(got[(points, dome)], axis=0)
            inp, out = m[:3], m[3:]
            row = {"points": density_key(points), "dome": dome}
            for k, name in enumerate(("L1", "1-SSIM", "ST-LPIPS")):
                row[f"input {name} ×flat input"] = round(float(inp[k] / flat[k]), 3)
            for k, name in enumerate(("L1", "1-SSIM", "ST-LPIPS")):
                row[f"model {name} ×flat input"] = round(float(out[k] / flat[k]), 3)
            row["model ST-LPIPS ×own input"] = round(float(out[2] / inp[2]), 3)
            rows.append(row)
    return rows, len(got[(LEVELS[0], 0.0)])


def walk() -> list[dict]:
    """twarp of the input and of the model's output on the walking person at each dome."""
    size, frames = ("256", "4") if QUICK else ("720", "12")
    got = {}
    for dome in DOMES:
        work = REPO / ".cache" / "bench_dome" / f"walk_{size}_{frames}_{splat_tag(_splat(dome))}"
        params = work.parent / f"{work.name}.json"
        if not (work / "data" / "manifest.json").exists():
            params.parent.mkdir(parents=True, exist_ok=True)
            params.write_text(json.dumps(_splat(dome)))
            pl("generate", str(WALKER), "--out", str(work / "data"), "--views-per-depth", frames, "--depths", "1,2",
               "--size", size, "--seed", "1", "--orbit", "0", "--frame-dt", "0.0139", "--splat", str(params),
               "--no-progress")  # fmt: skip
        pl("eval", str(work / "data"), "--model", str(MODEL), "--out", str(work / "eval"), "--no-progress")
        got[dome] = json.loads((work / "eval" / "eval.json").read_text())["temporal"]
    rows = []
    for depth in ("1m", "2m"):
        flat = got[0.0][depth]["input"]
        for dome in DOMES:
            t = got[dome][depth]
            rows.append({"depth": depth, "dome": dome, "input twarp ×flat input": round(t["input"] / flat, 3),
                         "model twarp ×flat input": round(t["output"] / flat, 3),
                         "model twarp ×own input (flicker)": round(t["flicker"], 3), "frame pairs": t["pairs"]})  # fmt: skip
    return rows


def frame_times() -> tuple[list[dict], str]:
    counts = "10000" if QUICK else "10000,100000"
    domes = ",".join(str(d) for d in DOMES)
    result = json.loads(
        run_web_bench("bent.mjs", "--counts", counts, "--patches", "4", "--domes", domes).strip().splitlines()[-1]
    )
    base = {(r["count"], r["bend"], r["mode"]): r["medianMs"] for r in result["rows"] if r["dome"] == 0}
    rows = []
    for r in result["rows"]:
        rows.append({"points": r["count"], "draw path": "expanded" if r["mode"] == "splat" else "instanced",
                     "splats": "bent, 4 x 4" if r["bend"] else "flat squares", "dome": r["dome"],
                     "ms per frame": round(r["medianMs"], 1),
                     "×dome 0": round(r["medianMs"] / base[(r["count"], r["bend"], r["mode"])], 2), "frames": r["frames"]})  # fmt: skip
    return rows, "640x480, one person at 2 m, SwiftShader (headless Chromium)"


def run() -> dict:
    from pointlift.model_meta import read_metadata

    trained = read_metadata(MODEL)["splat"].get("dome", 0.0)  # a model from before the dome has none: flat
    rows, n = scores()
    motion = walk()
    cost, where = frame_times()
    return {
        "name": "dome",
        "title": "Domed splats (SplatParams.dome) against flat squares: the input, the model on it, motion and cost",
        "rows": rows,
        "tables": [
            {
                "title": "The walking person (CesiumMan, a still camera at 72 Hz): frame-to-frame error (twarp)",
                "rows": motion,
            },
            {"title": f"The viewer's frame time ({where}, median of the timed frames)", "rows": cost},
        ],
        "notes": [
            f"{n} views per density (the test people of scripts/train_default.sh, 1-6 m), each drawn from the same clouds "
            f"and cameras at every dome; model {MODEL.relative_to(REPO)}, trained on dome {trained}; L1, 1-SSIM and ST-LPIPS alex against the dense "
            "target as pointlift eval scores them",
            "×flat input: over the flat squares' input (dome 0) on the same views; ×own input: the model over the input "
            "it was given (the model card's ratio)",
            "twarp: pointlift eval's temporal score, the mean over the foreground of |(x_t - x_t-1) - (g_t - g_t-1)|",
        ],
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
