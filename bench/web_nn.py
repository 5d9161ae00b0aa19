"""Browser enhancement engines: ms per 720² tile, gl vs ort-wasm (and ort-webgpu where
it runs), `fast` vs `paper`, all in one headless Chromium run.

The networks are freshly initialised (seeded) exports of pointlift.nn.arch through
pointlift.export (speed does not depend on the weights). The browser side is
web/tests/e2e/nn-bench.mjs on the engine test page; each time is one full run of the
network on a 720×720 input, finished (read back) before the clock stops, median of
the repeats after one untimed run that compiles shaders / kernels.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from pointlift.nn.arch import FILTER_DESIGN

REPO = Path(__file__).resolve().parents[1]
WEB = REPO / "web"
OUT = REPO / ".cache" / "bench-web-nn"  # inside the repo: the dev server serves only files under it
TILE = 720


# "fast + filter": the fast net with its reconstruction filter (bench/smooth.py): its network in the engine,
# then the filter in the viewer's composite pass (tests/e2e/nn-page.ts runs it as the viewer does)
DESIGNS = {"fast": ("fast", {}), "paper": ("paper", {}), "fast + filter": ("fast", FILTER_DESIGN)}


def _models() -> dict[str, str]:
    sys.path.insert(0, str(REPO / "src"))
    import torch

    from pointlift.export import export_model
    from pointlift.nn.arch import build
    from pointlift.splat.params import SplatParams

    OUT.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, (arch, kwargs) in DESIGNS.items():
        path = OUT / f"{name.replace(' + ', '_')}_{TILE}.onnx"
        if not path.exists():
            torch.manual_seed(0)
            meta = {
                "tile": TILE,
                "splat": SplatParams().to_dict(),
                "input_points": {},
                "eval": {},
                "training": {"untrained": True, "purpose": "benchmark"},
            }
            export_model(build(arch, **kwargs), path, meta)
        paths[name] = str(path)
    return paths


def nn_bench(cfg: dict) -> dict:
    """web/tests/e2e/nn-bench.mjs run on ``cfg``: its report ({"info": ..., "results": [...]})."""
    proc = subprocess.run(
        ["node", str(WEB / "tests/e2e/nn-bench.mjs"), json.dumps(cfg)],
        cwd=WEB,
        capture_output=True,
        text=True,
        timeout=3600,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"nn-bench.mjs failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run() -> dict:
    quick = os.environ.get("POINTLIFT_BENCH_QUICK") == "1"
    engines = ["gl", "ort-wasm", "ort-webgpu"] if quick else ["gl", "gl-ubo", "gl16", "ort-wasm", "ort-webgpu"]
    cfg = {
        "models": _models(),
        "engines": engines,
        "size": TILE,
        "repeats": 1 if quick else 2,
        "timeoutMs": 90_000 if quick else 180_000,
        "profile": False,
    }
    report = nn_bench(cfg)
    info, results = report["info"], report["results"]

    by = {(r["model"], r["engine"]): r for r in results}
    rows = []
    for r in results:
        gl = by.get((r["model"], "gl"), {})
        row = {"network": r["model"], "engine": r["engine"]}
        if "error" in r:
            row.update(
                {"ms per 720² tile": None, "first run + load ms": None, "speed vs gl": None, "note": r["error"][:120]}
            )
        else:
            row.update(
                {
                    "ms per 720² tile": round(r["ms"], 1),
                    "first run + load ms": round(r["loadMs"], 0),
                    "speed vs gl": round(gl["ms"] / r["ms"], 2) if gl.get("ms") else None,
                    "note": "",
                }
            )
        rows.append(row)
    for eng in engines:
        f, p = by.get(("fast", eng), {}), by.get(("paper", eng), {})
        if f.get("ms") and p.get("ms"):
            rows.append(
                {
                    "network": "paper / fast",
                    "engine": eng,
                    "ms per 720² tile": None,
                    "first run + load ms": None,
                    "speed vs gl": None,
                    "note": f"fast is {p['ms'] / f['ms']:.2f}× faster than paper",
                }
            )
        ff = by.get(("fast + filter", eng), {})
        if f.get("ms") and ff.get("ms"):
            rows.append(
                {
                    "network": "fast + filter / fast",
                    "engine": eng,
                    "ms per 720² tile": None,
                    "first run + load ms": None,
                    "speed vs gl": None,
                    "note": f"fast + filter takes {ff['ms'] / f['ms']:.2f}× fast's time",
                }
            )
    notes = [
        f"browser WebGL2 renderer: {info.get('webgl')}; WebGPU adapter: {info.get('webgpu')}; "
        f"cross-origin isolated: {info.get('isolated')} ({info.get('threads')} hardware threads).",
        "gl = pointlift's WebGL2 shader engine (float32 activations, conv weights in textures), "
        "gl-ubo = conv weights in uniform blocks (one draw per output group), gl16 = float16 activations; "
        "ort-* = onnxruntime-web 1.30 (wasm: SIMD + threads when isolated).",
        "On SwiftShader (a CPU implementation of the GPU) every texture fetch is emulated, so the gl engine is "
        "CPU-bound here; on a real GPU the ranking can differ (run this on the target browser).",
        "Times include the read-back that waits for the result (gl: the output texture; ort: the output tensor).",
        "An ort row with the filter also uploads the result, composites it with the code and reads the image back "
        "(WebGL on SwiftShader here), which an ort row without it does not: its ratio to fast is not the filter's cost; "
        "the gl rows, which composite or read back alike, are.",
    ]
    return {
        "name": "web_nn",
        "title": "Enhancement ms per 720² tile in the browser (gl vs onnxruntime-web)",
        "rows": rows,
        "notes": notes,
        "machine": {"browser": info},
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
