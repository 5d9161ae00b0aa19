"""The viewer's hole fill (web/src/nn/fill.ts) beside what it runs with: ms for a 720² crop at closing
radii 1, 3 and 6 px against the crop pass and the shipped design's network (fast + filter, gl engine),
all in one headless Chromium run (web/tests/e2e/nn-bench.mjs, median of the repeats).

A model with ``pointlift.fill`` runs the fill on every crop: three 1-D max passes (the closing), eight
halvings and eight push passes (pull-push), and one pass that writes the network's input, the closing's
fourth max inside it (read only at uncovered pixels).
"""

from __future__ import annotations

import json
import os

from web_nn import TILE, _models, nn_bench

RADII = [1, 3, 6]


def run() -> dict:
    quick = os.environ.get("POINTLIFT_BENCH_QUICK") == "1"
    model = _models()["fast + filter"]
    cfg = {"models": {"fast + filter": model}, "engines": ["gl"], "size": TILE, "repeats": 2 if quick else 5}
    cfg |= {"timeoutMs": 180_000, "profile": False, "fill": RADII}
    report = nn_bench(cfg)
    ms = {r["model"]: r.get("ms") for r in report["results"]}
    net, crop = ms.get("fast + filter"), ms.get("crop pass")
    rows = []
    for name in ["crop pass", *(f"fill r={r} pass" for r in RADII)]:
        t = ms.get(name)
        rows.append(
            {
                "pass": name.removesuffix(" pass"),
                "ms per 720² crop": round(t, 1) if t else None,
                "× the crop pass": round(t / crop, 2) if t and crop else None,
                "× the network (fast + filter, gl)": round(t / net, 3) if t and net else None,
            }
        )
    rows.append({"pass": "network (fast + filter, gl)", "ms per 720² crop": round(net, 1) if net else None})
    info = report["info"]
    return {
        "name": "web_fill",
        "title": "The hole fill's cost in the browser, beside the crop pass and the network (one run)",
        "rows": rows,
        "notes": [
            f"browser WebGL2 renderer: {info.get('webgl')}: the GPU emulated on the CPU, where each of the fill's "
            "full-resolution passes reads up to 2r + 1 texels per pixel (the closing) and the network's convolutions "
            "cost far more; on a GPU both are bandwidth, and a headset's figure is still to measure.",
            "The fill's share of a frame is its time over the network's: the closing's cost grows with r, pull-push's does not.",
        ],
        "machine": {"browser": info},
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
