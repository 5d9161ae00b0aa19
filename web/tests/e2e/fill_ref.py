"""Reference for the viewer's hole fill test: a splat image from the Python renderer and splat.fill.fill_holes of it.

usage: fill_ref.py JOB.json   JOB = {"ply": path, "dir": path, "width": W, "height": H, "eye": [...],
                                     "target": [...], "fov": deg, "params": {...}, "radii": [r, ...]}
Writes into JOB["dir"] float32 NCHW (1, 4, H, W) files, row 0 = top: input.f32 (RGB and the splat
code) and fill_R.f32 for each radius R, and the same of JOB["cut"] = [y0, y1, x0, x1], a window whose
border cuts through the person (cut_input.f32, cut_fill_R.f32); prints {"covered": n, "gaps": {R: n},
"cut": {"shape": [h, w], "border": covered px on its border, "gaps": {R: n}}} as JSON.
"""

import json
import sys

import numpy as np
import torch

from pointlift.assets.ply import read_ply
from pointlift.data.cameras import Camera, look_at
from pointlift.splat.fill import closing, fill_holes
from pointlift.splat.params import SplatParams
from pointlift.splat.render import Renderer

with open(sys.argv[1]) as fh:
    job = json.load(fh)
with Renderer() as renderer:
    camera = Camera(look_at(job["eye"], job["target"]), job["width"], job["height"], job["fov"])
    frame = renderer.render_cloud(read_ply(job["ply"]), camera, SplatParams.from_dict(job["params"]))


def write(x: torch.Tensor, prefix: str) -> dict:
    x.numpy().tofile(f"{job['dir']}/{prefix}input.f32")
    covered = x[:, 3:4] > 0
    gaps = {}
    for r in job["radii"]:
        fill_holes(x, r).numpy().astype(np.float32).tofile(f"{job['dir']}/{prefix}fill_{r}.f32")
        gaps[r] = int((closing(covered, r) & ~covered).sum())
    c = covered[0, 0]
    border = int(c[0].sum() + c[-1].sum() + c[1:-1, 0].sum() + c[1:-1, -1].sum())
    return {"shape": list(c.shape), "covered": int(c.sum()), "border": border, "gaps": gaps}


x = torch.from_numpy(np.ascontiguousarray(frame.rgba.transpose(2, 0, 1)))[None].float()
y0, y1, x0, x1 = job["cut"]
out = write(x, "")
out["cut"] = write(x[:, :, y0:y1, x0:x1].contiguous(), "cut_")
print(json.dumps(out))
