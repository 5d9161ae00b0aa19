"""Shared by the training ablations (`temporal.py`, `context.py`, `code.py`): train the fast net once per
variant for the same budget from the same start on the same pairs, seed and crops, then score
each model with `pointlift eval` on people the training never sees. Variants differ only in the
`pointlift train` flags they add.

Data: ``{PREFIX}_DATA`` (a dataset made with ``--pair-step``, e.g. the one of
scripts/train_default.sh), else a small one generated once from ../shared/data/humans;
evaluation sets likewise (``{PREFIX}_EVAL``: a folder holding ``density/`` and ``orbit/``
datasets of people the training never sees). Budget: ``{PREFIX}_STEPS``; density views scored:
``{PREFIX}_VIEWS`` (default all).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
QUICK = os.environ.get("POINTLIFT_BENCH_QUICK") == "1"
HUMANS = Path(os.environ.get("POINTLIFT_HUMANS", REPO.parent / "shared/data/humans"))
TRAIN_PEOPLE = ["f_young_asian", "m_young_african", "m_old_asian_thin", "anny_f_young_caucasian"]
VAL = ["m_middleage_caucasian_lean"]
TEST = ["m_young_caucasian_tall", "anny_m_young_african_muscular"]
VARY = ["--points-range", "10000,300000", "--estimated-normals", "0.3", "--noise", "0.3", "--lit", "0.2"]


def script_default(var: str) -> str:
    """A default of scripts/train_default.sh (its people and loss are the one definition)."""
    script = REPO / "scripts" / "train_default.sh"
    m = re.search(rf"^{var}=\$\{{{var}:?-(.*)\}}\s*$", script.read_text(), re.MULTILINE)  # JSON may hold braces
    if not m:
        raise RuntimeError(f"{script.name} has no {var} default")
    value = m.group(1)
    return value[1:-1] if len(value) > 1 and value[0] == value[-1] == "'" else value  # '{"json": 1}': bash's quotes


def splat_tag(overrides: dict | None = None, colors: str | None = None) -> str:
    """8 hex digits of the splat parameters a data set is drawn with (the SplatParams defaults
    under ``overrides``) and its colour rule (``generate --colors``, default its default): part of
    each cached data set's folder name, so that a changed default (bent splats, another size law,
    footprint colours) draws a new set instead of reusing the old one unseen."""
    from pointlift.data.generate import GenerateConfig
    from pointlift.splat.params import SplatParams

    drawn = SplatParams.from_dict(overrides or {}).to_json() + (colors or GenerateConfig().colors)
    return hashlib.sha1(drawn.encode()).hexdigest()[:8]


def pl(*args: str) -> None:
    exe = REPO / ".venv/bin/pointlift"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pointlift.cli"]
    subprocess.run(cmd + list(args), check=True, stdout=subprocess.DEVNULL)


def _path(name: str) -> str:
    return str(
        HUMANS
        / ("anny" if name.startswith("anny_") else "makehuman")
        / (f"{name}.glb" if name.startswith("anny_") else name)
    )


def datasets(prefix: str, work: Path) -> tuple[Path, Path]:
    """The training pairs and the folder of evaluation sets (``evaluation_sets``)."""
    data = os.environ.get(f"{prefix}_DATA")
    size, views = ("64", "1") if QUICK else ("256", "6")
    if not data:
        data = str(work / f"pairs_{size}_{splat_tag()}")
        pl("generate", *map(_path, TRAIN_PEOPLE + VAL), "--out", data, "--size", size, "--views-per-depth", views,
           *VARY, "--pair-step", "2")  # fmt: skip
    return Path(data), evaluation_sets(prefix, work)


def evaluation_sets(prefix: str, work: Path) -> Path:
    """``{prefix}_EVAL``, else density/ and orbit/ sets of the TEST people generated once under ``work``."""
    ev = os.environ.get(f"{prefix}_EVAL")
    size = "64" if QUICK else "256"
    if not ev:
        ev = str(work / f"eval_{size}_{splat_tag()}")
        people = list(map(_path, TEST))
        pl("generate", *people, "--out", f"{ev}/density", "--size", size, "--views-per-depth", "2" if QUICK else "3",
           "--seed", "1", "--points-levels", "10000,30000,100000,300000")  # fmt: skip
        pl("generate", *people, "--out", f"{ev}/orbit", "--size", size, "--views-per-depth", "3" if QUICK else "8",
           "--depths", "1,2", "--seed", "1", "--orbit", "0.5")  # fmt: skip
    return Path(ev)


def train_and_score(prefix: str, work: Path, variants: list[tuple[str, list[str]]], default_steps: str,
                    base: list[str]) -> tuple[list[dict], dict]:  # fmt: skip
    """One row per variant ``(label, extra train flags)``: the eval figures and the training time.
    ``base``: the train flags every variant shares (batch, crop, lr, temporal, init...)."""
    data, ev = datasets(prefix, work)
    steps = os.environ.get(f"{prefix}_STEPS", "4" if QUICK else default_steps)
    from pointlift.data.manifest import Manifest

    names = {s.name for s in Manifest.load(data).subjects}
    val = [v for v in VAL if v in names] or [sorted(names)[0]]
    rows, scores, runs = [], {}, []
    for label, flags in variants:
        run_dir = work / f"run_{label}_{steps}_{data.name}"
        runs.append(run_dir)
        if not (run_dir / "model.onnx").exists():
            t0 = time.perf_counter()
            pl("train", str(data), "--out", str(run_dir), "--arch", "fast", "--steps", steps,
               "--crop", "32" if QUICK else "128", "--val-subjects", ",".join(val), "--save-every", steps,
               *base, *flags, "--no-progress")  # fmt: skip
            (run_dir / "bench_train_s.txt").write_text(f"{time.perf_counter() - t0:.1f}\n")
            pl("export", str(run_dir), "--out", str(run_dir / "model.onnx"))
        for kind in ("density", "orbit"):
            out = run_dir / f"eval-{kind}"
            views = os.environ.get(f"{prefix}_VIEWS") if kind == "density" else None
            if not (out / "eval.json").exists():
                pl("eval", str(ev / kind), "--model", str(run_dir / "model.onnx"), "--out", str(out), "--no-progress",
                   *(["--views", views] if views else []))  # fmt: skip
            scores[kind] = json.loads((out / "eval.json").read_text())
        dens, orbit = scores["density"], scores["orbit"]
        best = json.loads((run_dir / "run.json").read_text()).get("best_step")  # the checkpoint export picked
        row: dict = {"variant": label, "steps": int(steps), "best step": best}
        levels = sorted(dens.get("density", {}).items(), key=lambda kv: kv[1]["points"])  # sparse to dense
        for lvl, blk in levels:
            row[f"ST-LPIPS {lvl} ×input"] = round(blk["ratio"]["stlpips_alex"], 3)
        for lvl, blk in levels:
            row[f"1-SSIM {lvl} ×input"] = round(blk["ratio"]["ssim"], 3)
        for depth, blk in orbit.get("temporal", {}).items():
            if depth != "all":
                row[f"flicker {depth}"] = round(blk["flicker"], 3)
        row["train s"] = float((run_dir / "bench_train_s.txt").read_text())
        rows.append(row)
    first = rows[0]
    for r in rows:
        r[f"train time ×{first['variant']}"] = round(r["train s"] / first["train s"], 2)
    context = {"steps": steps, "data": data.name, "subjects": ", ".join(scores["orbit"]["subjects"]), "eval": ev,
               "runs": runs, "views": int(v) if (v := os.environ.get(f"{prefix}_VIEWS")) else None}  # fmt: skip
    return rows, context


def train_designs(prefix: str, work: Path, designs: dict[str, tuple]) -> tuple[list[dict], dict]:
    """The fast net's design ablations (``context.py``, ``code.py``, ``loss.py``): each design ``label ->
    (run name, FastNet keywords, *extra train flags)`` trained by ``train_and_score`` with the same flags (batch 8,
    lr 5e-4, temporal weight 0.5, from the shipped default model); rows gain the design's GMAC at
    720² and parameters. ``{prefix}_STEPS`` (default 900), ``{prefix}_VAL`` / ``{prefix}_MONITOR``."""
    from pointlift.nn.arch import build, count_macs, count_params

    steps = os.environ.get(f"{prefix}_STEPS", "4" if QUICK else "900")
    base = ["--batch", "8", "--lr", "5e-4", "--temporal", "0.5", "--init", str(REPO / "models/default/model.onnx"),
            "--save-every", str(max(1, int(steps) // 2))]  # fmt: skip
    for flag, env in (("--val-subjects", "VAL"), ("--monitor-subjects", "MONITOR")):
        if os.environ.get(f"{prefix}_{env}"):
            base += [flag, os.environ[f"{prefix}_{env}"]]
    variants = [(name, ["--arch-kwargs", json.dumps(kw), *extra]) for name, kw, *extra in designs.values()]
    rows, ctx = train_and_score(prefix, work, variants, steps, base)
    for row, (label, (_, kw, *_extra)) in zip(rows, designs.items()):
        net = build("fast", **kw)
        row["variant"] = label
        row["GMAC 720²"] = round(count_macs(net) / 1e9, 3)
        row["params"] = count_params(net)
    return rows, ctx
