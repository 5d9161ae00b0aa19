"""Density-aware splat size in the viewer: coverage and spill per density and depth, next to Python.

The viewer half of ``density.py``, side by side in one run. ``pointlift sample`` writes one
MakeHuman person that no test uses (density.PERSON) at 10 k, 30 k, 100 k and 300 k points
into a temporary folder; the real ``pointlift view`` server serves them; headless Chromium
(``web/bench/density.mjs``, SwiftShader) loads each cloud alone and draws it with the
DEFAULT SplatParams from the Python rig cameras (``ring_camera``: 1, 2, 3 and 6 m, a few
azimuths, elevation 0, 256² px), set through window.pointlift.setCamera; "before" = density
scaling off (spacing 0, set with setParams), "after" = the rule. The viewer's splat mask is
the pixels that are not the background colour (background magenta: no person colour is
near it; Python's mask is the alpha channel). Both halves are scored against the SAME
target masks, the mesh outline and its camera-facing part rendered by Python
(``splat.fit.FacingMesh``), with ``coverage_spill``; the Python renderer draws the same
PLY files from the same cameras. "py ≠ viewer" = pixels where the two splat masks differ,
over the outline's pixels.
"""

from __future__ import annotations

import base64
import importlib.util
import json
import os
import subprocess
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from _web import run_web_bench

REPO = Path(__file__).resolve().parents[1]
QUICK = os.environ.get("POINTLIFT_BENCH_QUICK") == "1"
# density.py's person, densities, depths and size: imported by path (bench/ is not a package)
_spec = importlib.util.spec_from_file_location("bench_density", REPO / "bench" / "density.py")
_density = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_density)
HUMANS, PERSON, DENSITIES, DEPTHS, SIZE = (
    _density.HUMANS,
    _density.PERSON,
    _density.DENSITIES,
    _density.DEPTHS,
    _density.SIZE,
)
BACKGROUND = [1.0, 0.0, 1.0]  # the viewer's mask = not this colour
TOL = 8  # per channel, in 8-bit levels (as the e2e harness's foreground)
SEED = 1


def _sample(out: Path) -> list[Path]:
    files = []
    for n in DENSITIES:
        ply = out / f"{PERSON}_{n // 1000}k.ply"
        subprocess.run(
            [
                str(REPO / ".venv" / "bin" / "pointlift"),
                "sample",
                str(HUMANS / PERSON),
                "--points",
                str(n),
                "--seed",
                str(SEED),
                "--out",
                str(ply),
            ],
            check=True,
            capture_output=True,
        )
        files.append(ply)
    return files


def _viewer(files: list[Path], job: dict, tmp: Path) -> dict:
    (tmp / "job.json").write_text(json.dumps(job))
    run_web_bench("density.mjs", str(tmp / "job.json"), str(tmp / "viewer.json"), files=files, timeout=1800)
    return json.loads((tmp / "viewer.json").read_text())


def _unpack(m: dict) -> np.ndarray:
    bits = np.frombuffer(base64.b64decode(m["bits"]), np.uint8)
    return np.unpackbits(bits)[: m["width"] * m["height"]].reshape(m["height"], m["width"]).astype(bool)


def run() -> dict:
    from pointlift.assets import load_subject
    from pointlift.assets.ply import read_ply
    from pointlift.assets.types import center_of
    from pointlift.data.cameras import ring_camera
    from pointlift.splat.fit import FacingMesh, coverage_spill
    from pointlift.splat.params import SplatParams
    from pointlift.splat.render import get_renderer
    from pointlift.splat.spacing import density_scale

    views = 2 if QUICK else 6  # as density.py
    azimuths = [15 + k * 360 / views for k in range(views)]
    mesh = load_subject(HUMANS / PERSON).mesh()
    renderer = get_renderer()
    centre = center_of(np.concatenate([p.positions for p in mesh.parts]))
    cams = [(d, az, ring_camera(centre, d, az, 0.0, SIZE, SIZE)) for d in DEPTHS for az in azimuths]
    facing = FacingMesh(mesh)
    targets = [facing.masks(renderer, c) for _, _, c in cams]  # (outline, front) per view
    after = replace(SplatParams(), background=BACKGROUND)
    variants = {"before": replace(after, spacing=0.0), "after": after}
    job = {
        "width": SIZE,
        "height": SIZE,
        "tol": TOL,
        "variants": {k: v.to_dict() for k, v in variants.items()},
        "views": [
            {"eye": [float(x) for x in c.eye], "target": [float(x) for x in centre], "fov": c.fov_y_deg}
            for _, _, c in cams
        ],
    }

    with tempfile.TemporaryDirectory(prefix="pointlift-bench-") as tmp:
        files = _sample(Path(tmp))
        clouds = {f.name: read_ply(f) for f in files}
        job["mins"] = {name: [float(x) for x in c.positions.min(0)] for name, c in clouds.items()}
        python = {}  # name -> variant -> [mask per view]
        for name, cloud in clouds.items():
            python[name] = {
                label: [renderer.render_cloud(cloud, c, p).mask for _, _, c in cams] for label, p in variants.items()
            }
        # the viewer's colour mask read the Python way: how far it is from the alpha mask
        check = renderer.render_cloud(clouds[files[0].name], cams[0][2], after)
        colour = (np.abs(check.rgb8().astype(int) - np.array(BACKGROUND) * 255) > TOL).any(-1)
        colour_vs_alpha = int((colour != check.mask).sum())
        web = _viewer(files, job, Path(tmp))

    rows, worst = [], {"python": {}, "viewer": {}}
    for w in web["clouds"]:
        name, cloud = w["name"], clouds[w["name"]]
        spacing = renderer.spacing(cloud)
        for d in DEPTHS:
            idx = [i for i, (depth, _, _) in enumerate(cams) if depth == d]
            for label in variants:
                row = {
                    "points": len(cloud),
                    "depth m": d,
                    "variant": label,
                    "scale": density_scale(variants[label], spacing),
                }
                halves = {"python": python[name][label], "viewer": [_unpack(m) for m in w["masks"][label]]}
                stats = {}
                for half, masks in halves.items():
                    cov = [coverage_spill(masks[i], targets[i][1])[0] for i in idx]
                    spill = [coverage_spill(masks[i], targets[i][0])[1] for i in idx]
                    stats[half] = {
                        "cover min": min(cov),
                        "cover mean": float(np.mean(cov)),
                        "spill mean": float(np.mean(spill)),
                    }
                    worst[half][label] = min(worst[half].get(label, 1.0), *cov)
                for key in ("cover min", "cover mean", "spill mean"):  # the two halves side by side
                    row.update({f"{half} {key}": stats[half][key] for half in halves})
                row["py ≠ viewer %"] = 100 * float(
                    np.mean(
                        [(halves["python"][i] != halves["viewer"][i]).sum() / max(1, targets[i][0].sum()) for i in idx]
                    )
                )
                rows.append(row)
    spacings = [
        {
            "points": len(clouds[w["name"]]),
            "python spacing mm": 1e3 * renderer.spacing(clouds[w["name"]]),
            "viewer spacing mm": 1e3 * w["spacing"],
            "python scale": density_scale(after, renderer.spacing(clouds[w["name"]])),
            "viewer scale": w["densityScale"],
            "viewer offset mm": 1e3 * max(abs(x) for x in w["offset"]),
            "viewer s": w["seconds"],
        }
        for w in web["clouds"]
    ]
    notes = [
        f"{PERSON} sampled by `pointlift sample --seed {SEED}`, {views} azimuth(s) per depth "
        f"({', '.join(f'{a:g}' for a in azimuths)} deg) at elevation 0, {SIZE}² px, default SplatParams "
        f"(spacing {1e3 * after.spacing:.2f} mm); viewer: headless Chromium, {web['gl']}",
        "before: density scaling off (SplatParams.spacing = 0); after: size x cloud spacing / SplatParams.spacing. "
        "cover = share of the mesh's camera-facing outline covered (min and mean over the azimuths); spill = splat "
        "pixels outside the outline / outline pixels (mean); both halves against the same Python target masks",
        "worst view with the rule: python {:.3f}, viewer {:.3f} (target >= 0.97); without it: python {:.3f}, "
        "viewer {:.3f}".format(
            worst["python"]["after"], worst["viewer"]["after"], worst["python"]["before"], worst["viewer"]["before"]
        ),
        f"the viewer's mask is 'not the background colour' (tolerance {TOL}/255); read that way, a Python frame "
        f"differs from its own alpha mask in {colour_vs_alpha} px of {SIZE * SIZE}",
        "py ≠ viewer: the rasterisers differ in sub-pixel precision, so pixels near a splat edge may flip; where the "
        "splats leave holes (10 k before, far away) a flip shows background, hence the larger share there",
        f"viewer s = the viewer drawing and reading back one cloud's 2 x {len(cams)} frames (load excluded)",
    ]
    return {
        "name": "web_density",
        "title": "Density-aware splat size in the viewer vs Python: coverage and spill per density and depth",
        "rows": rows,
        "notes": notes,
        "machine": {"webgl": web["gl"]},
        "tables": [{"title": "Point spacing and density scale as each half computes it", "rows": spacings}],
    }
