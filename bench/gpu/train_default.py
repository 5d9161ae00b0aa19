"""Stage 4, training the default model with the minutes left: pairs rendered there on
EGL from the carried people (.gpu/humans), then `pointlift train` for what is left of the
budget, stopped by Ctrl-C (SIGINT: train.py saves last.pt and exits 130), exported and
scored on the test people next to the shipped models/default/model.onnx.

Resumable: a run brought back earlier (.gpu/run/, unpacked by bench/gpu/collect.py) is
continued with --resume; the pairs are re-rendered byte-identically from the same people
and seed. The run comes back as STAGE_OUT/train_run.tar (checkpoints, run.json, log,
model.onnx, eval.json; no image grid).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tarfile
from pathlib import Path

from common import REPO, Stage, humans_dir

from _variants import script_default  # common put bench/ on the path

CARRIED_RUN = REPO / ".gpu" / "run"
SHIPPED = REPO / "models" / "default" / "model.onnx"
PACK = (
    "last.pt",
    "best.pt",
    "run.json",
    "log.csv",
    "loss.png",
    "model.onnx",
    "eval_new/eval.json",
    "eval_new/eval.md",
    "eval_default/eval.json",
)


def cli(*args, timeout: float) -> None:
    cmd = [sys.executable, "-m", "pointlift.cli", *map(str, args)]
    print("+", " ".join(cmd[2:]), flush=True)
    subprocess.run(cmd, cwd=REPO, check=True, timeout=timeout)


def people(humans: Path, dry: bool) -> tuple[list[Path], list[str], list[str]]:
    """(subject paths, validation names, test names) among the people present."""
    found = sorted(p for p in (humans / "makehuman").glob("*") if p.is_dir()) + sorted((humans / "anny").glob("*.glb"))
    names = {p.stem if p.suffix else p.name: p for p in found}
    val = [n for n in script_default("VAL_SUBJECTS").split(",") if n in names]
    test = [n for n in script_default("TEST_SUBJECTS").split(",") if n in names]
    if dry:  # one person of each role
        train = [n for n in names if n not in val + test][:1]
        val, test = val[:1], test[:1]
        names = {n: names[n] for n in train + val + test}
    if not val or not test or len(names) <= len(val) + len(test):
        raise RuntimeError(
            f"{humans}: needs training, validation ({script_default('VAL_SUBJECTS')}) and test "
            f"({script_default('TEST_SUBJECTS')}) people; found {', '.join(names) or 'none'}"
        )
    return list(names.values()), val, test


def train_until(args: list, run: Path, seconds: float) -> int:
    """`pointlift train` for about ``seconds`` of training, then Ctrl-C (it saves last.pt and
    exits 130). The clock starts at its first logged step: a SIGINT during its start-up
    (imports, the baseline validation) would stop it before its handler saves anything."""
    import time

    cmd = [sys.executable, "-m", "pointlift.cli", "train", *map(str, args)]
    print("+", " ".join(cmd[2:]), flush=True)
    log = run / "log.csv"
    before = log.stat().st_size if log.exists() else 0
    proc = subprocess.Popen(cmd, cwd=REPO)
    start, started = time.perf_counter(), None
    while proc.poll() is None:
        if started is None and log.exists() and log.stat().st_size > before:
            started = time.perf_counter()
        if started is None and time.perf_counter() - start > seconds + 180:
            started = start  # never logged a step: stop it anyway
        if started is not None and time.perf_counter() - started >= seconds:
            proc.send_signal(signal.SIGINT)
            try:
                return proc.wait(timeout=90)
            except subprocess.TimeoutExpired:
                proc.kill()
                return proc.wait()
        time.sleep(0.2)
    return proc.returncode


def stlpips_ratio(eval_json: Path) -> float:
    """The density table's ST-LPIPS model / input, averaged over the densities (train's density_ratio)."""
    density = json.loads(eval_json.read_text())["density"]
    return sum(d["ratio"]["stlpips_alex"] for d in density.values()) / len(density)


def main(argv=None) -> int:
    st = Stage("train_default", "training the default model (fast) with the minutes left", argv)
    env = os.environ
    if st.dry:
        size, views, steps, batch, crop, save_every, depths = 64, 1, 100_000, 2, 32, 2, "2"
    else:
        size = int(env.get("GPU_TRAIN_SIZE", 720))
        views = int(env.get("GPU_TRAIN_VIEWS", 10))
        steps = int(env.get("GPU_TRAIN_STEPS", 20_000))
        batch, crop = int(env.get("GPU_TRAIN_BATCH", 16)), int(env.get("GPU_TRAIN_CROP", 256))
        save_every, depths = 1000, "1,2,3,6"
    eval_views = 4 if st.dry else int(env.get("GPU_EVAL_VIEWS", 48))
    os.chdir(REPO)  # paths in run.json stay relative, so a later run resumes wherever the repo is
    work = Path(".cache") / ("gpu-train-dry" if st.dry else "gpu-train")
    if st.dry and work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True, exist_ok=True)
    data, run = work / f"pairs_{size}_{views}", work / "run"
    loss = script_default("LOSS")
    subjects, val, test = people(humans_dir(), st.dry)
    st.extra.update({"subjects": [p.name for p in subjects], "val_subjects": val, "test_subjects": test})

    t = st.left()
    workers = 1 if st.dry else min(8, os.cpu_count() or 1)

    def generate(paths: list[Path], out: Path, per_depth: int, share: float, *extra: str) -> None:
        """`pointlift generate` under the viewer's conditions, as the CPU-trained default."""
        args = ["--views-per-depth", per_depth, "--size", size, "--depths", depths, "--seed", 0, "--workers", workers]
        cli("generate", *paths, "--out", out, *args, *script_default("VARY").split(), *extra,
            timeout=max(30, st.left() * share))  # fmt: skip

    generate(subjects, data, views, 0.4)
    walkers = sorted((humans_dir() / "walkers").glob("*.glb"))  # pack.sh makes them
    if st.dry and not walkers:  # here anny is installed: one walker made on the spot
        walkers = [work / "walker0.glb"]
        cli("human", "--seed", 0, "--animate", "walk", "--out", walkers[0], timeout=600)
    if walkers:  # beside the people, as scripts/train_default.sh: each camera its own phase of the walk
        walking = work / f"walk_{size}_{len(walkers)}"
        walk = ("--frame-dt", script_default("WALK_DT"), "--time-range", script_default("WALK_TIME"))
        generate(walkers, walking, max(1, views // 2), 0.3, *walk)
        cli("join", data, walking, "--out", f"{data}_walk", timeout=120)
        data = Path(f"{data}_walk")
        st.extra["walkers"] = [w.name for w in walkers]
    subprocess.run(
        [sys.executable, "-m", "pointlift.data.split", data, "--test", ",".join(test)],
        cwd=REPO,
        check=True,
        timeout=120,
    )
    # validation and test people on cameras of their own at the model card's densities, as the CPU script
    by_name = {p.stem if p.suffix else p.name: p for p in subjects}
    density = {}
    for role, names in (("val", val), ("test", test)):
        density[role] = work / f"{role}-density_{size}"
        cli("generate", *(by_name[n] for n in names), "--out", density[role], "--views-per-depth", 1 if st.dry else 4,
            "--size", size, "--depths", depths, "--seed", 1, "--workers", workers,
            "--points-levels", script_default("DENSITY_LEVELS"), timeout=max(30, st.left() * 0.1))  # fmt: skip
    gen_s = t - st.left()

    resumed_from = None
    if not (run / "last.pt").exists() and (CARRIED_RUN / "last.pt").exists() and not st.dry:
        shutil.copytree(CARRIED_RUN, run, dirs_exist_ok=True)
    if (run / "last.pt").exists():
        from pointlift.nn.checkpoint import load_checkpoint_dict  # weights only: a carried file runs no code

        resumed_from = load_checkpoint_dict(run / "last.pt")["step"]
    reserve = 25 if st.dry else 60  # export + two evaluations + packing
    # the recipe's design; where it is left to --init (as train_default.sh does), the shipped model's own,
    # since this run starts from scratch
    from pointlift.nn.checkpoint import design_of

    shipped = design_of(SHIPPED, "fast")
    design = script_default("ARCH_KWARGS") or (json.dumps(shipped, separators=(",", ":")) if shipped else "")
    args = (
        [
            f"{data}.trainval",
            "--out",
            run,
            "--arch",
            "fast",
            "--loss",
            loss,
            "--steps",
            steps,
            "--batch",
            batch,
            "--crop",
            crop,
            "--lr",
            "5e-4",
            "--val-subjects",
            ",".join(val),
            "--val-data",
            density["val"],
            "--monitor-data",
            density["test"],
            "--val-views",
            eval_views,
            "--temporal",
            script_default("TEMPORAL"),
            "--outline",
            script_default("OUTLINE"),
            "--shift",
            script_default("SHIFT"),
            "--recolour",
            script_default("RECOLOUR"),
            "--save-every",
            save_every,
            "--seed",
            0,
            "--no-progress",
        ]
        + (["--arch-kwargs", design] if design else [])
        + (["--resume"] if resumed_from is not None else [])
        + (["--device", "cpu", "--workers", "0"] if st.dry else [])
    )
    train_s = 3.0 if st.dry else max(20.0, st.left() - reserve - 30)  # 30 s: train's own start-up
    rc = train_until(args, run, train_s)
    if rc not in (0, 130):
        raise RuntimeError(f"pointlift train exited {rc}")
    info = json.loads((run / "run.json").read_text())
    cli("export", run, "--out", run / "model.onnx", timeout=120)
    evals = {}
    for key, model in (("new", run / "model.onnx"), ("default", SHIPPED)):
        st.part(
            f"eval {key}",
            cli,
            "eval",
            density["test"],
            "--model",
            model,
            "--out",
            run / f"eval_{key}",
            "--views",
            eval_views,
            "--no-progress",
            timeout=max(30, st.left()),
        )
        if (run / f"eval_{key}" / "eval.json").exists():
            evals[key] = stlpips_ratio(run / f"eval_{key}" / "eval.json")
    with tarfile.open(st.out / "train_run.tar", "w") as tar:
        for name in PACK:
            if (run / name).exists():
                tar.add(run / name, arcname=f"run/{name}")
    st.rows.append(
        {
            "run": "this (GPU)",
            "steps done": info.get("step"),
            "of steps": info.get("steps"),
            "resumed from": resumed_from if resumed_from is not None else "",
            "status": info.get("status"),
            "batch × crop": f"{batch} × {crop}²",
            "train s (total)": info.get("wall_s"),
            "best val ST-LPIPS / input": info.get("best_val"),
            "test ST-LPIPS / input": evals.get("new"),
        }
    )
    st.rows.append({"run": "models/default (CPU, shipped)", "test ST-LPIPS / input": evals.get("default")})
    beats = evals.get("new") is not None and evals.get("default") is not None and evals["new"] < evals["default"]
    st.extra.update(
        {"beats_default": beats, "train_exit": rc, "generate_s": round(gen_s, 1), "hardware": info.get("hardware")}
    )
    st.notes += [
        f"{len(subjects)} people carried ({', '.join(p.name for p in subjects)}); validation {', '.join(val)}; "
        f"test {', '.join(test)}; {views} views per depth at {size}², rendered here in {gen_s:.0f} s",
        f"train: fast, loss {loss}, lr 5e-4 cosine over {steps} steps, stopped by SIGINT after {train_s:.0f} s "
        f"(exit {rc}); continue it next time: bench/gpu/collect.py unpacks train_run.tar into .gpu/run",
        f"validation and test: the people's cameras at {script_default('DENSITY_LEVELS')} points; test figures: "
        f"ST-LPIPS (alex) of the output / of the raw input per density, averaged, on {eval_views} views of the "
        "test people, onnxruntime CPU; the shipped default on the same views. "
        + (
            "This run beats it: make it the default with scripts/train_default.sh's model card step."
            if beats
            else "The shipped default stays."
        ),
    ]
    st.write()
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as exc:  # the orchestrator records the error line
        print(f"train_default: {type(exc).__name__}: {exc}", file=sys.stderr)
        raise
