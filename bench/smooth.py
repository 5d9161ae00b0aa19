"""The fast net's reconstruction filter (``FastNet(smooth=SIGMA)``): steadiness in motion against sharpness.

A splat square snaps from pixel to pixel as its point moves, so a texture edge in the splat image
jumps where the target's glides, and a network that sees one frame cannot tell where between two
pixels the edge is: on a walking person the default model without the filter changed from frame
to frame almost as much as its input (walk flicker 0.96 / 0.95 at 1 / 2 m), most of it on stripes
and seams inside the body. A fixed 3x3 Gaussian before the net's clip, over the pixels the splats
cover only (a normalised convolution: no white background bleeds into the outline, which a plain
blur did and which cost stereo at 6 m, 0.975 -> 1.10 of the input's at σ 0.5; covered: the splat
code above 0, so white cloth is filtered too), trades a little sharpness for steadiness. Here a
model's weights (POINTLIFT_SMOOTH_BASE, default the shipped model) run with the filter at each
SIGMA, not retrained (what the filter alone does), beside any trained models given, all scored by `pointlift eval` (onnxruntime) on the test people of
scripts/train_default.sh: ST-LPIPS and 1-SSIM per density, flicker on an orbit (0.5 degrees a
frame) and on a walking person seen by a still camera at 72 Hz, and stereo (eyes 63 mm apart),
each model / raw input.

A second table gives ST-LPIPS and 1-SSIM per depth: the test people at all four densities and the
walking person's frames. No one sigma suits every depth (bench/results: POINTLIFT_SMOOTH_BASE the
57-unit default of 0.75 px, `git show 75d01e5:models/default/model.onnx`): flicker at 1 m needs 0.75
(walk 0.94 at 0.5), while from 2 m on 0.5 scores better ST-LPIPS (the test people 0.608x against 0.675x
at 2 m, 0.504x against 0.558x at 3 m; the walking person's crisp prints on 4-px splats at 2 m 1.06x
against 1.62x) and keeps the motion and stereo targets. So the default model's sigma follows the
distance (RULES, model_meta.filter_sigma: 0.75 px at 1 m to 0.5 px from 2 m), its row: ST-LPIPS
0.850 / 0.751 / 0.565 / 0.372 of the input at 10 k - 300 k points against 0.855 / 0.763 / 0.593 /
0.393 at 0.75 px, orbit flicker at 2 m 0.892, walk 0.871. Without the filter the same weights score
ST-LPIPS 0.83 / 0.72 / 0.54 / 0.38, but flicker 0.95 / 0.98 (orbit) and 0.99 / 0.99 (walk) and stereo
at 6 m 1.05: the filter buys the motion and stereo targets with perception, and even unfiltered 10 k /
30 k stay above the issue's 0.5x. At 6 m every sigma leaves ST-LPIPS above the input's (1.24x - 1.31x).

Evaluation sets: POINTLIFT_SMOOTH_EVAL (a folder with density/, orbit/, walk/ and stereo/, e.g.
scripts/train_default.sh's eval folder), else small ones generated once into .cache/bench_smooth.
POINTLIFT_SMOOTH_SIGMAS (default 0,0.35,0.5,0.75,1); POINTLIFT_SMOOTH_RULES: sigmas by distance, a JSON list of
[[metres, px], ...] knot lists (default RULES; [] for none); POINTLIFT_SMOOTH_MODELS: more ONNX files to
score (comma-separated, e.g. a model trained with the filter); POINTLIFT_SMOOTH_VIEWS: density
views scored (default all).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from _variants import HUMANS, QUICK, REPO, TEST, _path, evaluation_sets, pl

BASE = Path(os.environ.get("POINTLIFT_SMOOTH_BASE", REPO / "models/default/model.onnx"))
WALKER = HUMANS / "animated/cesiumman/CesiumMan.glb"


def eval_sets(work: Path) -> Path:
    """The folder of density/, orbit/, walk/ and stereo/ sets (made once when not given)."""
    if os.environ.get("POINTLIFT_SMOOTH_EVAL"):
        return Path(os.environ["POINTLIFT_SMOOTH_EVAL"])
    ev = evaluation_sets("POINTLIFT_SMOOTH", work)
    size, frames = ("64", "3") if QUICK else ("256", "8")
    if not (ev / "walk/manifest.json").exists():
        pl("generate", str(WALKER), "--out", str(ev / "walk"), "--size", size, "--views-per-depth", frames,
           "--depths", "1,2", "--seed", "1", "--orbit", "0", "--frame-dt", "0.0139")  # fmt: skip
    if not (ev / "stereo/manifest.json").exists():
        pl("generate", *map(_path, TEST), "--out", str(ev / "stereo"), "--size", size, "--views-per-depth",
           "1" if QUICK else "2", "--seed", "1", "--stereo", "0.063")  # fmt: skip
    return ev


def with_filter(sigma: float | list, out: Path) -> Path:
    """BASE's weights in its design with the filter at ``sigma`` (0: none; knots: by distance), exported afresh (seconds):
    the scores are kept under the exported file's digest, so a changed filter is scored again."""
    from pointlift.export import export_model
    from pointlift.model_meta import read_metadata
    from pointlift.nn.arch import build
    from pointlift.nn.checkpoint import design_of, init_weights

    design = {k: v for k, v in design_of(BASE, "fast").items() if k != "smooth"}
    net = build("fast", **design, **({"smooth": sigma} if sigma else {}))
    init_weights(BASE, net, "fast")
    auto = ("arch", "input_name", "output_name", "stride", "input_channels", "layout", "format", "eval")
    export_model(net, out, {k: v for k, v in read_metadata(BASE).items() if k not in auto})
    return out


RULES = [[[1.0, 0.75], [2.0, 0.5]]]
"""Sigmas by the person's distance ([metres, px] knots, model_meta.filter_sigma) scored beside the fixed ones."""


def sigma_label(sigma: float | list) -> str:
    if isinstance(sigma, list):
        return "filter σ by distance " + " → ".join(f"{px:g} px at {m:g} m" for m, px in sigma)
    return f"filter σ {sigma:g} px" if sigma else "no filter"


def digest_of(sigma: float | list) -> str:
    return f"{sigma:g}" if not isinstance(sigma, list) else hashlib.sha256(json.dumps(sigma).encode()).hexdigest()[:8]


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


METRICS = {"density": "l1,ssim,stlpips_alex", "walk": "l1,stlpips_alex", "orbit": "l1", "stereo": "l1"}
"""What each set is scored by: flicker and stereo are twarp, which needs no perceptual metric; the walk's
ST-LPIPS per depth shows what the filter costs on crisp prints (CesiumMan's suit)."""


def score(model: Path, ev: Path, out: Path) -> tuple[dict, list[dict]]:
    """One row, the model's figures / the input's on every set, and its rows of the per-depth table."""
    views = os.environ.get("POINTLIFT_SMOOTH_VIEWS")
    row: dict = {}
    by_depth: dict[str, dict] = {}
    for kind in ("density", "orbit", "walk", "stereo"):
        res = out / f"eval-{kind}"
        summary = json.loads((res / "eval.json").read_text()) if (res / "eval.json").exists() else {}
        if not set(METRICS[kind].split(",")) <= set(summary.get("metrics", [])):  # not yet scored so
            pl("eval", str(ev / kind), "--model", str(model), "--out", str(res), "--no-progress", "--metrics",
               METRICS[kind], *(["--views", views] if views and kind == "density" else []))  # fmt: skip
            summary = json.loads((res / "eval.json").read_text())
        if kind == "density":
            levels = sorted(summary["density"].items(), key=lambda kv: kv[1]["points"])
            for metric, name in (("stlpips_alex", "ST-LPIPS"), ("ssim", "1-SSIM")):
                row |= {f"{name} {lvl} ×input": round(blk["ratio"][metric], 3) for lvl, blk in levels}
        else:
            figures = summary["summary"]["stereo" if kind == "stereo" else "flicker"]
            row |= {f"{kind} {d}": round(v, 3) for d, v in figures.items() if d != "all" and v is not None}
        if kind in ("density", "walk"):  # per depth: the test people at every density, and the walking person
            person = "test people" if kind == "density" else "walking person"
            for d, ratio in summary["table"]["ratio"].items():
                if d.endswith("m"):  # the depth groups ("1m"), not the densities ("10k") or "all"
                    cell = by_depth.setdefault(f"{person} {d}", {})
                    cell |= {"ST-LPIPS ×input": round(ratio["stlpips_alex"], 3)}
                    cell |= {"1-SSIM ×input": round(ratio["ssim"], 3)} if "ssim" in ratio else {}
    return row, [{"views": k} | v for k, v in by_depth.items()]


def run() -> dict:
    work = REPO / ".cache/bench_smooth"
    ev = eval_sets(work)
    sigmas: list = [float(s) for s in os.environ.get("POINTLIFT_SMOOTH_SIGMAS", "0,0.35,0.5,0.75,1").split(",")]
    sigmas += json.loads(os.environ.get("POINTLIFT_SMOOTH_RULES", json.dumps(RULES)))
    rows, depth_rows = [], []
    models = [
        (f"{BASE.parent.name}/{BASE.name} weights, {sigma_label(sigma)}",
         with_filter(sigma, work / f"{BASE.stem}_s{digest_of(sigma)}.onnx"))
        for sigma in sigmas
    ]  # fmt: skip
    extras = filter(None, os.environ.get("POINTLIFT_SMOOTH_MODELS", "").split(","))
    models += [(f"{Path(p).parent.name}/{Path(p).name}", Path(p)) for p in extras]
    for label, model in models:
        row, per_depth = score(model, ev, work / f"model_{digest(model)}")
        rows.append({"model": label} | row)
        depth_rows += [{"model": label} | r for r in per_depth]
    return {
        "name": "smooth",
        "title": "Reconstruction filter: a model's weights with a fixed 3x3 Gaussian of σ px over the covered pixels",
        "rows": rows,
        "notes": [
            f"evaluation sets {ev.name}/ (density: {os.environ.get('POINTLIFT_SMOOTH_VIEWS') or 'all'} views; orbit, "
            "walk, stereo) of the test people and CesiumMan; pointlift eval with onnxruntime; every column model / "
            "raw input (below 1: better than the input)",
            "ST-LPIPS and 1-SSIM per input density; orbit / walk: flicker twarp(output) / twarp(input) per depth "
            "(orbit 0.5° a frame, walk: a still camera at 72 Hz); stereo: the same form between eyes 63 mm apart",
            f"rows: {BASE.parent.name}/{BASE.name}'s weights and MLP with the filter at each σ (0: none; by distance: "
            "linear between the knots, held beyond them, model_meta.filter_sigma), not retrained: "
            "what the filter alone does to the model (a model trained with it learns to sharpen where the losses ask); "
            "coverage: the pixels whose splat code is above 0",
        ],
        "tables": [
            {
                "title": "Per depth: ST-LPIPS and 1-SSIM / the raw input (the test people at all four densities; "
                "the walking person's frames)",
                "rows": sorted(depth_rows, key=lambda r: (r["views"].split(" ")[-1], r["views"])),
            }
        ],
    }
