"""Training pairs per second (`pointlift generate`): image size, input points, workers.

One pair = splat the sparse input + render the dense target mesh + encode and write
three PNGs (input, target, mask), exactly as ``pointlift.data.generate`` does. The
subject is a real MakeHuman person from the shared human assets when present, else a
synthetic textured body-sized mesh. Rows are measured side by side in one run; the
ratios, not the absolute numbers, are what carries over to another machine.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from _variants import script_default
from pointlift.atomic import atomic_write
from pointlift.data.generate import GenerateConfig, camera_of, generate, plan_views, png_bytes, prepare_scene
from pointlift.splat.render import get_renderer

QUICK = os.environ.get("POINTLIFT_BENCH_QUICK") == "1"
HUMANS = Path(os.environ.get("POINTLIFT_HUMANS", Path(__file__).resolve().parents[2] / "shared/data/humans"))
PERSON = HUMANS / "makehuman" / "m_young_african"


class SyntheticBody:
    """A 1.7 m textured cylinder standing on the floor: the fallback subject."""

    name, source, kind, licence = "synthetic_body", "synthetic", "mesh", "CC0-1.0"

    def __init__(self, segments=256, rings=128):
        from pointlift.assets.normalise import Normalisation
        from pointlift.assets.types import Mesh, MeshPart

        self.normalisation = Normalisation()  # made in pointlift's frame already: Y up, metres

        a = np.linspace(0, 2 * np.pi, segments + 1)
        y = np.linspace(0.05, 1.75, rings + 1)
        aa, yy = np.meshgrid(a, y)
        r = 0.16 + 0.04 * np.sin(yy * 7)
        pos = np.stack([r * np.cos(aa), yy, r * np.sin(aa)], -1).reshape(-1, 3).astype(np.float32)
        uvs = np.stack([aa / (2 * np.pi), (yy - 0.05) / 1.7], -1).reshape(-1, 2).astype(np.float32)
        i = np.arange(rings)[:, None] * (segments + 1) + np.arange(segments)[None]
        quads = np.stack([i, i + 1, i + segments + 2, i + segments + 1], -1).reshape(-1, 4)
        faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]).astype(np.int32)
        tex = np.zeros((512, 512, 4), np.uint8)
        check = (np.add.outer(np.arange(512) // 32, np.arange(512) // 32) % 2).astype(bool)
        tex[check], tex[~check], tex[..., 3] = (200, 120, 90, 255), (40, 60, 120, 255), 255
        self._mesh = Mesh([MeshPart(pos, faces, uvs=uvs, texture=tex)], name=self.name)

    def mesh(self, time=None):
        return self._mesh

    def cloud(self, time=None):
        return None


def subject():
    if PERSON.exists():
        from pointlift.assets import load_subject

        return load_subject(PERSON), f"MakeHuman person `{PERSON.name}` (shared human assets)"
    return SyntheticBody(), "synthetic textured cylinder (shared human assets not found)"


def time_pairs(subj, sizes, point_counts, reps: int) -> dict:
    """Median per-pair time of the generate pipeline, split into its stages, for every
    (size, points) setting. Settings take turns within each repetition, so a change in
    the machine's load hits them all alike."""
    cfgs = {
        (size, n): GenerateConfig(views_per_depth=reps, depths=(2.0,), size=size, input_points=n)
        for size in sizes
        for n in point_counts
    }
    scenes = {n: prepare_scene(subj, 0, cfgs[(sizes[0], n)]) for n in point_counts}
    jobs = {key: plan_views([(scenes[key[1]].record.name, 0, scenes[key[1]].center)], cfg) for key, cfg in cfgs.items()}
    renderer = get_renderer()
    stages = {key: {"splat": [], "target": [], "png": [], "total": []} for key in cfgs}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for d in ("input", "target", "mask"):
            (out / d).mkdir()
        for k in range(-1, reps):  # round -1 warms caches and is dropped
            for key, cfg in cfgs.items():
                scene, rec = scenes[key[1]], jobs[key][max(k, 0)].record
                cam = camera_of(rec, cfg, scene.center)
                t0 = time.perf_counter()
                sparse = renderer.render_cloud(scene.sparse, cam, cfg.splat)
                t1 = time.perf_counter()
                target = renderer.render_mesh(scene.target_mesh, cam, cfg.splat)
                t2 = time.perf_counter()
                atomic_write(out / rec.input, png_bytes(sparse.rgb8()))
                atomic_write(out / rec.target, png_bytes(target.rgb8()))
                atomic_write(out / rec.mask, png_bytes(target.mask8()))
                t3 = time.perf_counter()
                if k >= 0:
                    for name, dt in (("splat", t1 - t0), ("target", t2 - t1), ("png", t3 - t2), ("total", t3 - t0)):
                        stages[key][name].append(dt)
    return {key: {name: statistics.median(v) for name, v in st.items()} for key, st in stages.items()}


def time_generate(subj, cfg: GenerateConfig, workers: int) -> float:
    """Wall-clock pairs/s of a whole `generate` run (sampling and process start included)."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        pairs = len(generate([subj], tmp, cfg, workers=workers, progress=False).views)
        return pairs / (time.perf_counter() - t0)


def time_workers(subj, workers: int, size: int, points: int, views: int) -> float:
    cfg = GenerateConfig(views_per_depth=views, depths=(2.0,), size=size, input_points=points)
    return time_generate(subj, cfg, workers)


WALKER = HUMANS / "animated" / "cesiumman" / "CesiumMan.glb"


def time_walk(subj, workers: int, size: int, views: int) -> float:
    """Pairs/s of a walk run as scripts/train_default.sh renders its walkers: every camera poses the
    body at its own time (--time-range), a second frame 1/72 s later, so no two views share a pose."""
    t0, t1 = (float(t) for t in script_default("WALK_TIME").split(","))
    cfg = GenerateConfig(
        views_per_depth=views,
        depths=(2.0,),
        size=size,
        pair_step=1.0,
        frame_dt=float(script_default("WALK_DT")),
        time_range=(t0, t1),
    )
    return time_generate(subj, cfg, workers)


def run() -> dict:
    load = os.getloadavg()[0]
    subj, what = subject()
    reps = 3 if QUICK else 7
    sizes, counts = (720, 256), (10_000, 100_000, 1_000_000)
    timed = time_pairs(subj, sizes, counts, reps)
    base = timed[(720, 100_000)]["total"]
    rows = []
    for (size, points), t in timed.items():
        rows.append(
            {
                "size": f"{size}²",
                "input points": f"{points:,}",
                "workers": 1,
                "pairs/s": 1 / t["total"],
                "splat ms": 1000 * t["splat"],
                "target ms": 1000 * t["target"],
                "png ms": 1000 * t["png"],
                "speed vs 720² 100k": base / t["total"],
            }
        )
    wviews, rounds = (8, 1) if QUICK else (16, 2)
    runs = {1: [], 2: []}
    for _ in range(rounds):  # alternate 1 and 2 workers
        for w in runs:
            runs[w].append(time_workers(subj, w, 256, 100_000, wviews))
    per_workers = {w: max(v) for w, v in runs.items()}
    for w, pps in per_workers.items():
        rows.append(
            {
                "size": "256²",
                "input points": "100,000",
                "workers": w,
                "pairs/s": pps,
                "speed vs 1 worker": pps / per_workers[1],
            }
        )
    if WALKER.exists():
        from pointlift.assets import load_subject

        walker, walk = load_subject(WALKER), {1: [], 2: []}
        for _ in range(rounds):
            for w in walk:
                walk[w].append(time_walk(walker, w, 256, wviews // 2))
        for w, v in walk.items():
            rows.append(
                {
                    "size": "256²",
                    "input points": "100,000 (walk)",
                    "workers": w,
                    "pairs/s": max(v),
                    "speed vs 1 worker": max(v) / max(walk[1]),
                }
            )
    renderer = get_renderer()
    return {
        "name": "pairs",
        "title": "Training pairs per second (pointlift generate)",
        "rows": rows,
        "notes": [
            f"subject: {what}; camera at 2 m; GL: {renderer.gl_renderer}",
            "a pair = sparse splat render + dense textured mesh render + 3 PNG writes; "
            f"stage columns are medians of {reps} pairs per setting in one warm process, "
            "the settings taking turns",
            f"worker rows: best of {rounds} whole `generate` runs of {wviews} views (sampling 100k points "
            "and process start-up included), 1 and 2 processes alternating, each with its own EGL context",
            f"walk rows: CesiumMan, {wviews // 2} cameras each posing it at its own time with a second frame "
            f"{script_default('WALK_DT')} s later (`--time-range {script_default('WALK_TIME')} --frame-dt "
            f"{script_default('WALK_DT')} --pair-step 1`, scripts/train_default.sh): each worker poses it itself",
            f"{os.cpu_count()} CPU cores, load average {load:.1f} at the start (other work running): "
            "read the ratios; with llvmpipe one process already uses every core, so extra workers "
            "only pay off with spare cores or on a GPU",
        ],
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
