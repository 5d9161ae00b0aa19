"""Temporal-loss ablation: what the temporal term buys in flicker and costs in ST-LPIPS.

Each weight W of the temporal term trains the fast net for the same short budget from the same
start (the shipped default model) on the same pairs, seed and crops; every model is then scored
by `pointlift eval` on held-out people: ST-LPIPS and 1-SSIM over every density, and flicker on
an orbit (camera turning 0.5 degrees per frame). The rows differ only in W.

Data: POINTLIFT_TEMPORAL_DATA (a dataset made with --pair-step, e.g. the one of
scripts/train_default.sh), else a small one generated once from ../shared/data/humans into
.cache/bench_temporal; evaluation sets likewise (POINTLIFT_TEMPORAL_EVAL: a folder holding
`density/` and `orbit/` datasets of people the training never sees).
Budget: POINTLIFT_TEMPORAL_STEPS (default 200; 4 with POINTLIFT_BENCH_QUICK=1);
weights: POINTLIFT_TEMPORAL_WEIGHTS (default 0,1); density views scored: POINTLIFT_TEMPORAL_VIEWS
(default all).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
QUICK = os.environ.get("POINTLIFT_BENCH_QUICK") == "1"
HUMANS = Path(os.environ.get("POINTLIFT_HUMANS", REPO.parent / "shared/data/humans"))
WORK = REPO / ".cache/bench_temporal"
TRAIN_PEOPLE = ["f_young_asian", "m_young_african", "m_old_asian_thin", "anny_f_young_caucasian"]
VAL = ["m_middleage_caucasian_lean"]
TEST = ["m_young_caucasian_tall", "anny_m_young_african_muscular"]
VARY = ["--points-range", "10000,300000", "--estimated-normals", "0.3", "--noise", "0.3", "--lit", "0.2"]


def _pl(*args: str) -> None:
    exe = REPO / ".venv/bin/pointlift"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pointlift.cli"]
    subprocess.run(cmd + list(args), check=True, stdout=subprocess.DEVNULL)


def _path(name: str) -> str:
    return str(
        HUMANS
        / ("anny" if name.startswith("anny_") else "makehuman")
        / (f"{name}.glb" if name.startswith("anny_") else name)
    )


def _datasets() -> tuple[Path, Path]:
    data = os.environ.get("POINTLIFT_TEMPORAL_DATA")
    ev = os.environ.get("POINTLIFT_TEMPORAL_EVAL")
    size, views = ("64", "1") if QUICK else ("256", "6")
    if not data:
        data = str(WORK / f"pairs_{size}")
        _pl("generate", *map(_path, TRAIN_PEOPLE + VAL), "--out", data, "--size", size, "--views-per-depth", views,
            *VARY, "--pair-step", "2")  # fmt: skip
    if not ev:
        ev = str(WORK / f"eval_{size}")
        people = list(map(_path, TEST))
        _pl("generate", *people, "--out", f"{ev}/density", "--size", size, "--views-per-depth", "2" if QUICK else "3",
            "--seed", "1", "--points-levels", "10000,30000,100000,300000")  # fmt: skip
        _pl("generate", *people, "--out", f"{ev}/orbit", "--size", size, "--views-per-depth", "3" if QUICK else "8",
            "--depths", "1,2", "--seed", "1", "--orbit", "0.5")  # fmt: skip
    return Path(data), Path(ev)


def run() -> dict:
    data, ev = _datasets()
    steps = os.environ.get("POINTLIFT_TEMPORAL_STEPS", "4" if QUICK else "200")
    weights = [float(w) for w in os.environ.get("POINTLIFT_TEMPORAL_WEIGHTS", "0,1").split(",")]
    from pointlift.data.manifest import Manifest

    names = {s.name for s in Manifest.load(data).subjects}
    val = [v for v in VAL if v in names] or [sorted(names)[0]]
    crop = "32" if QUICK else "128"
    rows = []
    for w in weights:
        run_dir = WORK / f"run_w{w:g}_{steps}_{data.name}"
        if not (run_dir / "model.onnx").exists():
            t0 = time.perf_counter()
            _pl("train", str(data), "--out", str(run_dir), "--arch", "fast", "--steps", steps, "--batch", "4",
                "--crop", crop, "--lr", "5e-4", "--val-subjects", ",".join(val), "--save-every", steps,
                "--temporal", f"{w:g}", "--init", str(REPO / "models/default/model.onnx"), "--no-progress")  # fmt: skip
            (run_dir / "bench_train_s.txt").write_text(f"{time.perf_counter() - t0:.1f}\n")
            _pl("export", str(run_dir), "--out", str(run_dir / "model.onnx"))
        scores = {}
        for kind in ("density", "orbit"):
            out = run_dir / f"eval-{kind}"
            views = os.environ.get("POINTLIFT_TEMPORAL_VIEWS") if kind == "density" else None
            if not (out / "eval.json").exists():
                _pl("eval", str(ev / kind), "--model", str(run_dir / "model.onnx"), "--out", str(out), "--no-progress",
                    *(["--views", views] if views else []))  # fmt: skip
            scores[kind] = json.loads((out / "eval.json").read_text())
        dens, orbit = scores["density"], scores["orbit"]
        row = {"temporal weight": w, "steps": int(steps)}
        for label, blk in dens.get("density", {}).items():
            row[f"ST-LPIPS {label} ×input"] = round(blk["ratio"]["stlpips_alex"], 3)
        row["1-SSIM all ×input"] = round(dens["table"]["ratio"]["all"]["ssim"], 3)
        for depth, blk in orbit.get("temporal", {}).items():
            if depth != "all":
                row[f"flicker {depth}"] = round(blk["flicker"], 3)
        row["train s"] = float((run_dir / "bench_train_s.txt").read_text())
        rows.append(row)
    base = rows[0]
    for r in rows:
        r["train time ×W=0"] = round(r["train s"] / base["train s"], 2)
    return {
        "name": "temporal",
        "title": "Temporal-loss ablation: ST-LPIPS per density and orbit flicker against the temporal weight",
        "rows": rows,
        "notes": [
            f"fast net, {steps} steps of batch 4 at {crop} px crops from the shipped default model, same seed, data "
            f"{data.name}; scored by pointlift eval (onnxruntime) on {', '.join(scores['orbit']['subjects'])}",
            "ST-LPIPS columns: model / raw input per input density (lower is better); flicker: "
            "twarp(output) / twarp(input) on an orbit of 0.5 deg per frame (below 1: steadier than the input)",
            "train time: a weight above 0 runs the net on both frames of each pair",
        ],
    }
