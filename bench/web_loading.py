"""Loading a cloud without normals: the viewer's worker (web/src/io/prepare.ts) vs Python, per stage.

The same files, side by side in one run: a real Kinect v1 frame (organised binary_compressed
PCD, 307 k points with holes) when ../shared/data/real is there, and a person sampled at
100 k and 1 M points written as normal-less PLY. Python: read_pcd / read_ply, the
normalisation, estimate_normals (scipy cKDTree + batched eigh) and cloud_spacing. Viewer:
headless Chromium (``web/bench/loading.mjs``) loading each file through the loading worker
(uniform-grid kNN, Jacobi eigenvectors), which reports its ms per stage; "frames during"
counts the frames the page drew while the worker ran (the page never blocks).
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

from _web import run_web_bench

REPO = Path(__file__).resolve().parents[1]
REAL = Path(os.environ.get("POINTLIFT_REAL", REPO.parent / "shared" / "data" / "real")) / "pcl_grabber_sequence"
HUMAN = Path(os.environ.get("POINTLIFT_HUMANS", REPO.parent / "shared" / "data" / "humans")) / "makehuman"


def _python_ms(path: Path) -> dict:
    from pointlift.assets.normalise import normalise_up_axis
    from pointlift.assets.normals import estimate_normals
    from pointlift.assets.pcd import read_pcd
    from pointlift.assets.ply import read_ply
    from pointlift.splat.spacing import cloud_spacing

    t0 = time.perf_counter()
    cloud = read_pcd(path) if path.suffix == ".pcd" else read_ply(path)
    t1 = time.perf_counter()
    n = normalise_up_axis(cloud.positions, "auto", "auto", cloud.frame)
    cloud = n.cloud(cloud)
    t2 = time.perf_counter()
    estimate_normals(cloud.positions, cloud.viewpoint)
    t3 = time.perf_counter()
    cloud_spacing(cloud.positions)
    t4 = time.perf_counter()
    return {
        "parse": 1e3 * (t1 - t0),
        "normalise": 1e3 * (t2 - t1),
        "normals": 1e3 * (t3 - t2),
        "spacing": 1e3 * (t4 - t3),
    }


def _fixtures(out: Path, quick: bool) -> list[Path]:
    from dataclasses import replace

    from pointlift.assets.ply import read_ply, write_ply

    files = sorted(REAL.glob("*.pcd"))[:1] if REAL.is_dir() else []
    person = next(p for p in sorted(HUMAN.iterdir()) if p.is_dir())
    for n in (100_000,) if quick else (100_000, 1_000_000):
        ply = out / f"person_{n // 1000}k.ply"
        subprocess.run(
            [str(REPO / ".venv" / "bin" / "pointlift"), "sample", str(person), "--points", str(n), "--out", str(ply)],
            check=True,
            capture_output=True,
        )
        write_ply(replace(read_ply(ply), normals=None), ply)
        files.append(ply)
    return files


def run() -> dict:
    quick = os.environ.get("POINTLIFT_BENCH_QUICK") == "1"
    with tempfile.TemporaryDirectory(prefix="pointlift-bench-") as tmp:
        files = _fixtures(Path(tmp), quick)
        python = {f.name: _python_ms(f) for f in files}
        web = json.loads(run_web_bench("loading.mjs", files=files, timeout=1800).strip().splitlines()[-1])["rows"]
    rows = []
    for w in web:
        py = python[w["name"]]
        rows.append(
            {
                "file": w["name"],
                "points": w["points"],
                "viewer parse ms": round(w["parseMs"], 1),
                "python parse ms": round(py["parse"], 1),
                "viewer normals ms": round(w["gridMs"] + w["normalsMs"], 1),
                "python normals ms": round(py["normals"], 1),
                "viewer spacing ms": round(w["spacingMs"], 1),
                "python spacing ms": round(py["spacing"], 1),
                "viewer wall ms": round(w["wallMs"]),
                "frames during": w["framesDuring"],
                "viewer / python (parse+normals+spacing)": round(
                    (w["parseMs"] + w["gridMs"] + w["normalsMs"] + w["spacingMs"])
                    / (py["parse"] + py["normals"] + py["spacing"]),
                    2,
                ),
            }
        )
    return {
        "name": "web_loading",
        "title": "Loading a cloud without normals: viewer worker vs Python, per stage",
        "rows": rows,
        "notes": [
            "viewer normals = its kNN grid + PCA; python normals = cKDTree + batched eigh. "
            "Chromium is headless (SwiftShader), the worker runs on the CPU either way; "
            "'frames during' = frames the page drew while the worker parsed and estimated."
        ],
    }
