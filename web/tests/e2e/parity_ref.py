"""Reference frames for the viewer parity test: the Python renderer on the same inputs.

usage: parity_ref.py JOB.json   JOB = {"ply": path, "out": path, "width": W, "height": H,
                                       "eye": [...], "target": [...], "fov": deg, "params": {...}}
Writes raw RGBA8 bytes (row 0 = top) of pointlift.splat.render.Renderer to JOB["out"].
"""
import json
import sys

from pointlift.assets.ply import read_ply
from pointlift.data.cameras import Camera, look_at
from pointlift.splat.params import SplatParams
from pointlift.splat.render import Renderer

jobs = json.load(open(sys.argv[1]))
with Renderer() as renderer:
    for job in jobs:
        cloud = read_ply(job["ply"])
        camera = Camera(look_at(job["eye"], job["target"]), job["width"], job["height"], job["fov"])
        frame = renderer.render_cloud(cloud, camera, SplatParams.from_dict(job["params"]))
        with open(job["out"], "wb") as fh:
            fh.write(frame.data.tobytes())
