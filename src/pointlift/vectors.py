"""Test vectors for the web viewer: the Python side's answers, as JSON and small files.

``python -m pointlift.vectors OUT_DIR`` writes into OUT_DIR

- ``vectors.json``: SplatParams defaults and field list, size-law samples of both
  laws (``splat_size``), parameter sets that must be refused, the hole fill's radius
  (``splat.fill``), rig cameras
  (``ring_camera``: eye, view, proj, intrinsics, ``project`` of sample points),
  ``look_at`` cases, and the GLSL ES 3.00 sources ``shader_source`` builds;
- ``ply/*.ply`` written by ``write_ply`` (ascii, binary little/big endian, uchar
  and float colours, with and without normals) plus broken files, and what
  ``read_ply`` makes of each;
- ``model.onnx``: a tiny model carrying pointlift metadata (``write_metadata``);
- "normals", "spacing", "curvature" and "footprint": estimated normals, point spacing, each
  point's curvature and footprint colours (``density_vectors``);
- ``normalise``, ``pcd/*.pcd`` (``pcd``, ``pcd_broken``) and ``ply/gsplat.ply``
  (``gsplat``): orientation and the PCD / 3DGS readers (``format_vectors.py``).

The web unit tests (web/tests/unit) read these, so both halves must agree. ``npm
test`` regenerates them into an ignored folder on every run: nothing generated
is committed, so nothing can go stale.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_write
from .data.cameras import FOV_Y_DEG, look_at, perspective, ring_camera
from .errors import PointliftError
from .model_meta import filter_sigma
from .shaders import shader_source
from .splat.fill import edge_px, fill_radius
from .splat.params import SplatParams, splat_size
from .fit_vectors import vectors as fit_vectors
from .format_vectors import gsplat_case, normalise_cases, pcd_cases
from .density_vectors import curvature_vectors, footprint_vectors, normals_vectors, spacing_vectors

DISTS = [0.05, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.5, 6.0, 8.0, 9.0, 20.0]


def _fill_cases() -> list[dict]:
    """The hole fill's radius (``splat.fill.edge_px``, ``fill_radius``) for a few laws, distances,
    densities and focals; two land on x.5 and just below it (rounded half up) and one on the floor of 1."""
    inverse = SplatParams(law="inverse", lam=0.01)
    cases = [
        (SplatParams(), 2.2, 1.0, 554.3, 0.15),
        (SplatParams(), 0.3, 2.5, 1000.0, 0.5),
        (SplatParams(), 12.0, 0.7, 300.0, 0.15),
        (SplatParams(law="inverse", lam=0.03, scale=1.7), 1.5, 1.3, 720.0, 0.3),
        (SplatParams(law="poly", a=1.0, b=4.0, c=0.022, d=0.001, e=0.0002), 3.0, 3.1, 960.0, 0.05),
        (inverse, 1.0, 1.0, 250.0, 1.0),
        (inverse, 1.0, 1.0, 249.9, 1.0),
        (SplatParams(), 4.0, 0.2, 100.0, 0.01),
    ]
    out = []
    for p, dist, density, focal, close in cases:
        edge = edge_px(p, dist, density, focal)
        out.append(
            {"params": p.to_dict(), "dist": dist, "density": density, "focal": focal, "close": close}
            | {"edge": edge, "radius": fill_radius(close, edge)}
        )
    return out


def _filter_sigma_cases() -> list[dict]:
    """The reconstruction filter's sigma by distance (``model_meta.filter_sigma``): a number, and knots
    before the first, on one, between two and past the last."""
    knots = [[1.0, 0.75], [2.0, 0.5], [4.0, 0.4]]
    cases: list[tuple[float | list, float]] = [
        (0.75, 3.0),
        (knots, 0.5),
        (knots, 1.0),
        (knots, 1.25),
        (knots, 2.0),
        (knots, 3.1),
        (knots, 9.0),
    ]
    cases += [([[1.5, 0.6]], 0.4), ([[1.5, 0.6]], 7.0)]
    return [{"sigma": sigma, "dist": dist, "px": filter_sigma(sigma, dist)} for sigma, dist in cases]


def _law_cases() -> list[dict]:
    cases = [
        SplatParams(),
        SplatParams(law="inverse"),
        SplatParams(law="inverse", lam=0.03, scale=1.7),
        SplatParams(law="poly", a=1.0, b=4.0, c=0.022, d=0.001, e=0.0002),
        SplatParams(law="poly", a=0.5, b=0.5, c=0.01, d=0.0, e=0.0, scale=0.5),
    ]
    return [
        {
            "params": p.to_dict(),
            "dists": DISTS,
            "sizes": [float(s) for s in np.asarray(splat_size(p, np.asarray(DISTS)))],
        }
        for p in cases
    ]


def _invalid_params() -> list[dict]:
    bad: list[dict[str, Any]] = [
        {"law": "cubic"},
        {"shape": "hexagon"},
        {"orient": "sideways"},
        {"a": 2.0, "b": 1.0},
        {"a": 0.0},
        {"unknown_field": 1},
        {"spacing": -0.001},
        {"bend": "yes"},
        {"lighting": 1},
        {"patch": 1},
        {"patch": 9},
        {"patch": 2.5},
        {"patch": True},
        {"dome": -0.5},
        {"dome": "0.5"},
    ]
    out = []
    for b in bad:
        try:
            SplatParams.from_dict(b)
        except (ValueError, TypeError):
            out.append(b)
        else:  # pragma: no cover - the vectors would lie
            raise AssertionError(f"SplatParams accepted {b}")
    return out


def _camera_cases() -> list[dict]:
    rng = np.random.default_rng(7)
    pts = rng.uniform([-0.4, 0.0, -0.3], [0.4, 1.8, 0.3], size=(6, 3))
    out = []
    for target, depth, az, el, w, h, fov in [
        ((0.0, 0.9, 0.0), 1.0, 0.0, 0.0, 64, 64, FOV_Y_DEG),
        ((0.0, 0.9, 0.0), 2.0, 90.0, 10.0, 128, 96, FOV_Y_DEG),
        ((0.1, 1.0, -0.2), 3.0, -135.0, 30.0, 96, 128, FOV_Y_DEG),
        ((0.0, 0.85, 0.0), 6.0, 200.0, -15.0, 720, 720, 40.0),
    ]:
        cam = ring_camera(target, depth, az, el, w, h, fov)
        out.append(
            {
                "target": list(target),
                "depth": depth,
                "azimuth": az,
                "elevation": el,
                "width": w,
                "height": h,
                "fov": fov,
                "eye": cam.eye.tolist(),
                "view": cam.view.tolist(),
                "proj": cam.proj.tolist(),
                "intrinsics": cam.intrinsics.tolist(),
                "points": pts.tolist(),
                "projected": cam.project(pts).tolist(),
            }
        )
    return out


def _look_at_cases() -> list[dict]:
    cases = [((0, 1, 3), (0, 1, 0)), ((2, 2, 2), (0, 0.5, 0)), ((0, 5, 0.001), (0, 0, 0)), ((0, 5, 0), (0, 0, 0))]
    return [{"eye": list(e), "target": list(t), "view": look_at(e, t).tolist()} for e, t in cases]


def _ply_cases(out: Path) -> tuple[list[dict], list[dict]]:
    from .assets.ply import read_ply, write_ply
    from .assets.types import PointCloud

    rng = np.random.default_rng(3)
    n = 37
    pos = rng.normal(size=(n, 3)).astype(np.float32)
    nrm = rng.normal(size=(n, 3)).astype(np.float32)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    col = rng.uniform(size=(n, 3)).astype(np.float32)
    folder = out / "ply"
    folder.mkdir(parents=True, exist_ok=True)
    cases = []
    for name, enc, ctype, normals in [
        ("ascii_uchar_normals.ply", "ascii", "uchar", True),
        ("le_uchar_normals.ply", "binary_little_endian", "uchar", True),
        ("be_float.ply", "binary_big_endian", "float", False),
        ("le_float_normals.ply", "binary_little_endian", "float", True),
        ("ascii_float.ply", "ascii", "float", False),
    ]:
        path = folder / name
        write_ply(PointCloud(pos, col, nrm if normals else None), path, encoding=enc, color_type=ctype)
        cloud = read_ply(path)
        assert isinstance(cloud, PointCloud)  # no faces: a cloud
        cases.append(
            {
                "file": f"ply/{name}",
                "count": len(cloud),
                "positions": cloud.positions.ravel().tolist(),
                "colors": cloud.colors.ravel().tolist(),
                "normals": None if cloud.normals is None else cloud.normals.ravel().tolist(),
            }
        )
    # a hand-written file: extra properties, an element before the vertices, no colours
    odd = folder / "extra_props.ply"
    odd.write_bytes(
        b"ply\nformat ascii 1.0\ncomment odd\nelement camera 1\nproperty float fx\n"
        b"element vertex 2\nproperty float x\nproperty float intensity\nproperty float y\n"
        b"property float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"
        b"500\n1 9 2 3\n\n4 9 5 6\n"
    )
    cloud = read_ply(odd)
    assert isinstance(cloud, PointCloud)  # an empty face element: still a cloud
    cases.append(
        {
            "file": "ply/extra_props.ply",
            "count": len(cloud),
            "positions": cloud.positions.ravel().tolist(),
            "colors": cloud.colors.ravel().tolist(),
            "normals": None,
        }
    )
    broken = []
    good = (folder / "le_uchar_normals.ply").read_bytes()
    for name, data in [
        ("truncated.ply", good[: len(good) - 40]),
        ("not_a_ply.ply", b"\x89PNG\r\n\x1a\n garbage"),
        ("no_end_header.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"),
        ("no_xyz.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float q\nend_header\n1\n"),
        (
            "bad_number.ply",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
            b"property float y\nproperty float z\nend_header\n1 two 3\n",
        ),
    ]:
        path = folder / name
        path.write_bytes(data)
        try:
            read_ply(path)
        except PointliftError as exc:
            broken.append({"file": f"ply/{name}", "python_error": str(exc).split(": ", 1)[1]})
        else:  # pragma: no cover
            raise AssertionError(f"read_ply accepted {name}")
    return cases, broken


def _model(out: Path) -> dict:
    import onnx
    from onnx import TensorProto, helper

    from .model_meta import read_metadata, write_metadata

    x = helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, None, None])
    y = helper.make_tensor_value_info("output", TensorProto.FLOAT, [1, 3, None, None])
    graph = helper.make_graph([helper.make_node("Identity", ["input"], ["output"])], "identity", [x], [y])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    params = SplatParams(law="inverse", lam=0.02, lighting=True, background=[0.0, 0.0, 0.0])
    write_metadata(
        model,
        {
            "arch": "fast",
            "input_name": "input",
            "output_name": "output",
            "stride": 4,
            "tile": 256,
            "splat": params.to_dict(),
            "input_points": {"fraction": 0.1},
            "eval": {"stlpips": {"1": 0.1}},
            "training": {"steps": 1},
        },
    )
    path = out / "model.onnx"
    onnx.save(model, str(path))
    return {"file": "model.onnx", "metadata": read_metadata(path)}


def write_vectors(out_dir: str | os.PathLike[str]) -> Path:
    """Write every vector into ``out_dir`` (created); returns the path of vectors.json."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ply, broken = _ply_cases(out)
    pcd, pcd_broken = pcd_cases(out)
    data = {
        "splat": {
            "defaults": SplatParams().to_dict(),
            "fields": [f.name for f in fields(SplatParams)],
            "laws": _law_cases(),
            "invalid": _invalid_params(),
            "fill": _fill_cases(),  # the hole fill's radius (web/src/splat/params.ts edgePx, fillRadius)
        },
        "cameras": {
            "fov_y_deg": FOV_Y_DEG,
            "rings": _camera_cases(),
            "look_at": _look_at_cases(),
            "perspective": {"fov": 50.0, "aspect": 1.5, "matrix": perspective(50.0, 1.5).tolist()},
        },
        "shaders": {name: shader_source(name, "es300") for name in ("splat.vert", "splat.frag")},
        "shaders_skinning": {"splat.vert": shader_source("splat.vert", "es300", {"SKINNING": 1})},
        "ply": ply,
        "ply_broken": broken,
        "model": _model(out),
        "filter_sigma": _filter_sigma_cases(),  # a filter's sigma by distance (web/src/model/metadata.ts filterSigma)
        "calibrate": fit_vectors(),  # the size-law fit (web/src/calibrate/fit.ts)
        "normals": normals_vectors(),  # estimated normals (web/src/io/normals.ts)
        "spacing": spacing_vectors(),  # point spacing and density scale (web/src/splat/spacing.ts)
        "curvature": curvature_vectors(),  # each point's curvature, which bends its splat (web/src/splat/curvature.ts)
        "footprint": footprint_vectors(),  # a sample's colour over its share of the surface (web/src/splat/footprint.ts)
        # orientation, PCD and 3DGS PLY (format_vectors.py; web/src/io/normalise.ts, pcd.ts, ply.ts)
        "normalise": normalise_cases(),
        "pcd": pcd,
        "pcd_broken": pcd_broken,
        "gsplat": gsplat_case(out),
    }
    return atomic_write(out / "vectors.json", json.dumps(data, indent=1))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0].startswith("-"):
        print("usage: python -m pointlift.vectors OUT_DIR", file=sys.stderr)
        return 2
    print(write_vectors(argv[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
