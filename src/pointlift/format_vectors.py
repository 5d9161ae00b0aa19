"""Test vectors of orientation, PCD and 3DGS PLY, so the viewer's readers follow the same rules.

``pointlift.vectors`` puts these under the keys of the web's ``vectors.json``:

- ``normalise``: [{positions, up, units, frame, rotation (3x3), scale, offset, up_chosen,
  units_chosen, world}]: what ``normalise_up_axis`` decides for the points (and ``world``,
  the points after ``Normalisation.points``);
- ``pcd``: [{file, count, positions, colors, normals|null, frame, viewpoint|null}] for
  the files under ``pcd/``, and ``pcd_broken``: [{file, python_error}] (files read_pcd refuses);
- ``gsplat``: {file, count, positions, colors, normals|null} of a tiny 3DGS PLY under ``ply/``.
Flat lists (positions, colors, normals) are row-major, 3 values a point.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .assets.normalise import normalise_up_axis
from .assets.pcd import lzf_compress, read_pcd, write_pcd
from .assets.ply import read_ply
from .assets.types import PointCloud
from .errors import PointliftError


def _flat(a: ArrayLike | None) -> list | None:
    return None if a is None else np.asarray(a, np.float64).ravel().tolist()


def _person(rng: np.random.Generator, n: int, height: float, up_axis: int, sign: float = 1.0) -> np.ndarray:
    """A person-shaped box of points: ``height`` along ``up_axis`` (negative with sign -1)."""
    p = rng.uniform([-0.25, 0.0, -0.12], [0.25, 1.0, 0.12], size=(n, 3)) * [1, height, 1]
    p[:, [1, up_axis]] = p[:, [up_axis, 1]]
    p[:, up_axis] *= sign
    return p.astype(np.float32)


def normalise_cases() -> list[dict]:
    rng = np.random.default_rng(11)
    cases = []
    specs = [  # (points, up, units, frame)
        (_person(rng, 40, 1.75, 1), "auto", "auto", ""),
        (_person(rng, 40, 1750.0, 2), "auto", "auto", ""),  # Z-up millimetres
        (_person(rng, 40, 170.0, 1), "auto", "auto", ""),  # centimetres
        (_person(rng, 40, 1.7, 1, -1.0) + [0.1, 0.4, 2.0], "auto", "auto", "optical"),  # Kinect-like
        (_person(rng, 40, 1.7, 1, -1.0) + [0.0, 0.5, 1.5], "+y", "m", "optical"),  # forced, still stands
        (_person(rng, 40, 1700.0, 1, -1.0), "auto", "auto", "optical"),
        (_person(rng, 40, 1.7, 2), "y", "auto", ""),  # old spelling, forced
        (_person(rng, 40, 1.7, 2), "z", "auto", ""),
    ]
    for up in ("+y", "-y", "+z", "-z", "+x", "-x"):
        for units in ("m", "cm", "mm"):
            specs.append((rng.normal(size=(6, 3)).astype(np.float32), up, units, ""))
    specs.append((_person(rng, 40, 1.8, 0, -1.0), "-x", "auto", ""))
    specs.append((_person(rng, 40, 180.0, 2, -1.0), "-z", "auto", ""))
    for pts, up, units, frame in specs:
        norm = normalise_up_axis(pts, up, units, frame)
        cases.append(
            {
                "positions": np.asarray(pts, np.float64).tolist(),
                "up": up,
                "units": units,
                "frame": frame,
                "rotation": norm.rotation.tolist(),
                "scale": norm.scale,
                "offset": norm.offset.tolist(),
                "up_chosen": norm.up,
                "units_chosen": norm.units,
                "world": np.asarray(norm.points(pts), np.float64).tolist(),
            }
        )
    return cases


def _pcd_case(path: Path, rel: str) -> dict:
    c = read_pcd(path)
    return {
        "file": rel,
        "count": len(c),
        "positions": _flat(c.positions),
        "colors": _flat(c.colors),
        "normals": _flat(c.normals),
        "frame": c.frame,
        "viewpoint": _flat(c.viewpoint),
    }


def _header(
    fields: list[str],
    sizes: list[int],
    types: list[str],
    counts: list[int],
    width: int,
    height: int,
    data: str,
    points: int | None = None,
    extra: str = "",
) -> bytes:
    return (
        f"# .PCD v0.7 - Point Cloud Data file format\n{extra}VERSION 0.7\nFIELDS {' '.join(fields)}\n"
        f"SIZE {' '.join(map(str, sizes))}\nTYPE {' '.join(types)}\nCOUNT {' '.join(map(str, counts))}\n"
        f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\n"
        f"POINTS {width * height if points is None else points}\nDATA {data}\n"
    ).encode("ascii")


def pcd_cases(out: Path) -> tuple[list[dict], list[dict]]:
    folder = out / "pcd"
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(5)
    n = 29
    pos = rng.normal(size=(n, 3)).astype(np.float32)
    nrm = rng.normal(size=(n, 3)).astype(np.float32)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    col = rng.uniform(size=(n, 3)).astype(np.float32)
    col[0] = 0.0  # black: packed 0
    col[1] = 1.0  # white
    plain, normals = PointCloud(pos, col), PointCloud(pos, col, nrm)
    written: list[tuple[str, PointCloud, dict[str, Any]]] = [  # (name, cloud, write_pcd keywords)
        ("ascii_rgb.pcd", plain, {"data": "ascii"}),
        ("binary_rgb.pcd", plain, {"data": "binary"}),
        ("binary_rgb_uint.pcd", plain, {"data": "binary", "color_type": "U"}),
        ("binary_rgba.pcd", plain, {"data": "binary", "color": "rgba", "color_type": "U"}),
        ("compressed_rgba.pcd", plain, {"data": "binary_compressed", "color": "rgba", "color_type": "U"}),
        ("compressed_literal.pcd", plain, {"data": "binary_compressed", "compress": "literal"}),
        ("ascii_normals.pcd", normals, {"data": "ascii", "color": "rgba", "color_type": "U"}),
        ("binary_normals.pcd", normals, {"data": "binary"}),
        ("compressed_normals.pcd", normals, {"data": "binary_compressed"}),
        (
            "optical_comment.pcd",
            plain,
            {"data": "binary", "comment": "frame_id: camera_rgb_optical_frame", "viewpoint": (0.25, -0.5, 1.0)},
        ),
    ]
    # organised 8 x 6 with NaN holes (a depth image's invalid pixels), repeated values for LZF back-references
    w, h = 8, 6
    grid = np.stack(np.meshgrid(np.arange(w) * 0.01, np.arange(h) * 0.01), -1).reshape(-1, 2)
    org = np.concatenate([grid, np.full((w * h, 1), 1.5)], 1).astype(np.float32)
    org[[0, 1, 2, 9, 17, 40, 47]] = np.nan
    org_col = np.repeat(np.array([[0.8, 0.4, 0.1]], np.float32), w * h, 0)
    org_col[::5] = [0.1, 0.6, 0.9]
    organised = PointCloud(org, org_col)
    written += [
        (
            "organised_nan.pcd",
            organised,
            {"data": "binary_compressed", "width": w, "height": h, "color": "rgba", "color_type": "U"},
        ),
        ("organised_ascii.pcd", organised, {"data": "ascii", "width": w, "height": h}),
    ]
    cases = []
    for name, cloud, kw in written:
        write_pcd(cloud, folder / name, **kw)
        cases.append(_pcd_case(folder / name, f"pcd/{name}"))

    # hand-written: no VERSION, doubles and ints, COUNT > 1 and padding fields, colour as float bits in ascii
    bits = np.array([0x00FF8000, 0x000080FF, 0x00123456], np.uint32)
    floats = [np.format_float_scientific(v, unique=True) for v in bits.view(np.float32)]
    odd = (
        b"# hand written\nFIELDS x y z _ rgb hist intensity\nSIZE 8 8 8 1 4 2 1\nTYPE F F F U F I U\n"
        b"COUNT 1 1 1 4 1 3 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n"
        + "".join(f"{i}.5 {-i} {2 * i}.25 0 0 0 0 {f} 1 -2 3 {i}\n" for i, f in enumerate(floats)).encode()
    )
    (folder / "no_version_extra.pcd").write_bytes(odd)
    cases.append(_pcd_case(folder / "no_version_extra.pcd", "pcd/no_version_extra.pcd"))
    # binary with COUNT > 1 and int16 fields in between, rgb as uint32, version 0.6 spelling
    dt = np.dtype([("x", "<f4"), ("pad", "<i2", (3,)), ("y", "<f4"), ("z", "<f4"), ("rgb", "<u4"), ("label", "<u1")])
    rows = np.zeros(4, dt)
    rows["x"], rows["y"], rows["z"] = pos[:4].T
    rows["rgb"] = [0x00010203, 0x00FFFFFF, 0x00000000, 0x00A0B0C0]
    rows["pad"] = 7
    head = _header(
        ["x", "pad", "y", "z", "rgb", "label"], [4, 2, 4, 4, 4, 1], list("FIFFUU"), [1, 3, 1, 1, 1, 1], 4, 1, "binary"
    ).replace(b"VERSION 0.7", b"VERSION .6")
    (folder / "binary_counts.pcd").write_bytes(head + rows.tobytes())
    cases.append(_pcd_case(folder / "binary_counts.pcd", "pcd/binary_counts.pcd"))
    # binary_compressed with a COUNT > 1 field: field-major, each point's 3 values together
    raw = b"".join(
        [
            pos[:4, 0].tobytes(),
            np.arange(12, dtype="<i2").tobytes(),
            pos[:4, 1].tobytes(),
            pos[:4, 2].tobytes(),
            rows["rgb"].tobytes(),
            np.zeros(4, np.uint8).tobytes(),
        ]
    )
    z = lzf_compress(raw)
    head = _header(
        ["x", "pad", "y", "z", "rgb", "label"],
        [4, 2, 4, 4, 4, 1],
        list("FIFFUU"),
        [1, 3, 1, 1, 1, 1],
        4,
        1,
        "binary_compressed",
    )
    (folder / "compressed_counts.pcd").write_bytes(head + np.array([len(z), len(raw)], "<u4").tobytes() + z)
    cases.append(_pcd_case(folder / "compressed_counts.pcd", "pcd/compressed_counts.pcd"))
    # a normal that is NaN on a finite point: the cloud keeps no normals
    bad_n = nrm.copy()
    bad_n[3] = np.nan
    write_pcd(PointCloud(pos, col, bad_n), folder / "normals_nan.pcd", data="binary")
    cases.append(_pcd_case(folder / "normals_nan.pcd", "pcd/normals_nan.pcd"))
    # no colour field: grey
    (folder / "xyz_only.pcd").write_bytes(
        _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 2, 1, "ascii") + b"1 2 3\n4 5 6\n"
    )
    cases.append(_pcd_case(folder / "xyz_only.pcd", "pcd/xyz_only.pcd"))

    good = (folder / "binary_rgb.pcd").read_bytes()
    comp = (folder / "compressed_rgba.pcd").read_bytes()
    cut = comp.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")
    chead, cbody = comp[:cut], comp[cut:]
    packed, unpacked = (int(v) for v in np.frombuffer(cbody, "<u4", 2))
    stream = cbody[8 : 8 + packed]
    xyz3 = _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 3, 1, "binary_compressed")

    def sized(z: bytes, size: int) -> bytes:
        return np.array([len(z), size], "<u4").tobytes() + z

    broken = [
        ("truncated.pcd", good[: len(good) - 30]),
        ("truncated_compressed.pcd", chead + cbody[: len(cbody) - 40]),
        ("no_size_words.pcd", chead + cbody[:5]),
        ("unpacked_size_lies.pcd", chead + sized(stream, unpacked + 4)),
        ("lzf_overrun.pcd", xyz3 + sized(bytes([31]) + bytes(32) + bytes([0xC0, 0]), 36)),
        ("lzf_short.pcd", xyz3 + sized(bytes([7]) + bytes(8), 36)),
        ("lzf_back_before_start.pcd", xyz3 + sized(bytes([0, 1, 0xE0, 10, 5]), 36)),
        ("lzf_literal_past_end.pcd", xyz3 + sized(bytes([20, 1, 2, 3]), 36)),
        (
            "lzf_ratio.pcd",
            _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 10_000_000, 1, "binary_compressed")
            + sized(bytes([0, 0, 0xE0, 255, 0]), 120_000_000),
        ),
        (
            "huge_points.pcd",
            _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 4_000_000_000, 1, "binary") + bytes(24),
        ),
        (
            "points_not_width_height.pcd",
            _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 2, 2, "ascii", points=5) + b"1 2 3\n" * 5,
        ),
        (
            "unknown_data.pcd",
            _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 1, 1, "binary_lz4") + bytes(12),
        ),
        ("no_xyz.pcd", _header(["a", "b", "c"], [4, 4, 4], list("FFF"), [1, 1, 1], 1, 1, "ascii") + b"1 2 3\n"),
        (
            "bad_header_line.pcd",
            b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWHATEVER 3\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
        ),
        ("no_data_line.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\n"),
        (
            "sizes_mismatch.pcd",
            b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
        ),
        ("bad_type.pcd", _header(["x", "y", "z"], [4, 4, 3], list("FFF"), [1, 1, 1], 1, 1, "ascii") + b"1 2 3\n"),
        ("xyz_count.pcd", _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [2, 1, 1], 1, 1, "ascii") + b"1 1 2 3\n"),
        (
            "ascii_short.pcd",
            _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 2, 1, "ascii") + b"1 2 3\n4 5\n",
        ),
        (
            "ascii_few_lines.pcd",
            _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 3, 1, "ascii") + b"1 2 3\n",
        ),
        (
            "ascii_not_number.pcd",
            _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 1, 1, "ascii") + b"1 two 3\n",
        ),
        (
            "all_nan.pcd",
            _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 2, 1, "ascii") + b"nan nan nan\nnan 1 2\n",
        ),
        ("no_points.pcd", _header(["x", "y", "z"], [4, 4, 4], list("FFF"), [1, 1, 1], 0, 1, "ascii")),
        (
            "bad_version.pcd",
            b"VERSION 2.0\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
        ),
        ("not_a_pcd.pcd", b"\x89PNG\r\n\x1a\n garbage\n"),
        (  # finite as a double, infinite as the float32 the points are turned in
            "viewpoint_float32_overflow.pcd",
            b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nVIEWPOINT 1e39 0 0 1 0 0 0\n"
            b"POINTS 1\nDATA ascii\n1 2 3\n",
        ),
    ]
    refused = []
    for name, data in broken:
        path = folder / name
        path.write_bytes(data)
        try:
            read_pcd(path)
        except PointliftError as exc:
            refused.append({"file": f"pcd/{name}", "python_error": str(exc).split(": ", 1)[1]})
        else:  # pragma: no cover - the vectors would lie
            raise AssertionError(f"read_pcd accepted {name}")
    return cases, refused


def gsplat_case(out: Path) -> dict:
    """A tiny 3DGS PLY as trainers write it: zero normals, f_dc, f_rest, opacity logits, scales, rotations."""
    folder = out / "ply"
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(9)
    n = 12
    props = [
        "x",
        "y",
        "z",
        "nx",
        "ny",
        "nz",
        "f_dc_0",
        "f_dc_1",
        "f_dc_2",
        *[f"f_rest_{i}" for i in range(9)],
        "opacity",
        "scale_0",
        "scale_1",
        "scale_2",
        "rot_0",
        "rot_1",
        "rot_2",
        "rot_3",
    ]
    rows = np.zeros(n, np.dtype([(p, "<f4") for p in props]))
    rows["x"], rows["y"], rows["z"] = rng.normal(size=(3, n))
    dc = rng.normal(0, 1.2, size=(n, 3))
    dc[0] = [3.0, -3.0, 0.0]  # clamped to 1 and 0
    for i, k in enumerate(("f_dc_0", "f_dc_1", "f_dc_2")):
        rows[k] = dc[:, i]
    rows["opacity"] = [4.0, -2.0, -2.5, 0.0, -9.0, 1.5, -2.1, -2.3, 12.0, -40.0, 100.0, -1.0]  # 4 under 0.1
    for i in range(9):
        rows[f"f_rest_{i}"] = rng.normal(size=n)
    rows["scale_0"] = rows["scale_1"] = rows["scale_2"] = -4.0
    rows["rot_0"] = 1.0
    head = (
        "ply\nformat binary_little_endian 1.0\ncomment 3D Gaussian splats\nelement vertex "
        f"{n}\n" + "".join(f"property float {p}\n" for p in props) + "end_header\n"
    ).encode("ascii")
    path = folder / "gsplat.ply"
    path.write_bytes(head + rows.tobytes())
    c = read_ply(path)
    assert isinstance(c, PointCloud)  # a PLY with no faces reads as a cloud
    return {
        "file": "ply/gsplat.ply",
        "count": len(c),
        "positions": _flat(c.positions),
        "colors": _flat(c.colors),
        "normals": _flat(c.normals),
    }
