"""Viewer frame time: adaptive splats (instanced / expanded quads) vs THREE.Points, 10 k-1 M points, 1 vs 30 people.

Serves the built viewer (web/dist) with ``pointlift.serve`` on a free loopback port and
drives it in headless Chromium (``web/bench/viewer.mjs``, playwright-core). Each case
loads synthetic people (exact point counts, no asset files), stops the live loop and
times frames back to back, each finished on the GPU by a 1-pixel read-back; splats and
points are measured one after the other in the same browser, so their ratio is fair even
on a loaded machine. On a machine without a GPU, Chromium's WebGL2 is SwiftShader (CPU):
absolute numbers are then far below a headset's, the ratios still say what the splat
shader costs over the plainest draw.
"""

from __future__ import annotations

import json
import os

from _web import run_web_bench


def run() -> dict:
    quick = os.environ.get("POINTLIFT_BENCH_QUICK") == "1"
    stdout = run_web_bench("viewer.mjs", "--size", "640x480", *(["--quick"] if quick else []))
    result = json.loads(stdout.strip().splitlines()[-1])

    rows = []
    for r in result["rows"]:
        m = r["modes"]
        quads, inst, pts = (m[k]["medianMs"] for k in ("splat", "instanced", "points"))
        rows.append(
            {
                "people": r["people"],
                "points per person": r["count"],
                "points drawn": m["splat"]["points"],
                "splat instanced ms": round(inst, 2),
                "splat quads ms": round(quads, 2),
                "THREE.Points ms": round(pts, 2),
                "instanced / points": round(inst / pts, 2),
                "quads / points": round(quads / pts, 2),
                "instanced / quads": round(inst / quads, 2),
                "frames timed": m["splat"]["frames"],
            }
        )
    one = next((r for r in rows if r["people"] == 1 and r["points per person"] == 10000), None)
    crowd = next((r for r in rows if r["people"] == 30), None)
    notes = [
        f"WebGL renderer: {result['gl']}; canvas {result['width']}x{result['height']}; median ms of the timed frames "
        "(each finished on the GPU by a 1-pixel read-back).",
        "splat quads = shaders/splat.vert+frag on non-instanced quads (4 vertices per point, the viewer's default); "
        "splat instanced = the same GLSL on one instanced quad per point (the Python renderer's draw); "
        "THREE.Points = PointsMaterial, one attenuated screen square per point (no size law, no normal facing).",
        "Paper (Unity, GTX 1660 Ti): 120 vs 120 FPS for one person, 60 vs 83 FPS with 30 people.",
    ]
    if one and crowd:
        notes.append(
            f"30 people vs 1 (10 k points each): instanced {crowd['splat instanced ms'] / one['splat instanced ms']:.1f}x "
            f"the frame time, quads {crowd['splat quads ms'] / one['splat quads ms']:.1f}x, "
            f"points {crowd['THREE.Points ms'] / one['THREE.Points ms']:.1f}x."
        )
    return {
        "name": "viewer",
        "title": "Viewer frame time: adaptive splats vs THREE.Points",
        "rows": rows,
        "notes": notes,
        "machine": {"webgl": result["gl"]},
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
