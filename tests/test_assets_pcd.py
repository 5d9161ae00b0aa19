"""PCD: read/write round trips in every DATA kind, LZF, organised clouds, colours, sensor frame and
viewpoint, loading (sniffing, sequences, normalisation), and every corrupt case as one line and exit 2."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pointlift import format_vectors
from pointlift.assets import PointCloud, load_subject, read_ply
from pointlift.assets.load import sniff
from pointlift.assets.pcd import lzf_compress, lzf_decompress, read_pcd, write_pcd
from pointlift.errors import PointliftError

REPO = Path(__file__).resolve().parents[1]
POINTLIFT = REPO / ".venv" / "bin" / "pointlift"


def _cloud(n=200, seed=0, normals=False) -> PointCloud:
    rng = np.random.default_rng(seed)
    nrm = None
    if normals:
        nrm = rng.normal(size=(n, 3)).astype(np.float32)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return PointCloud(rng.normal(size=(n, 3)).astype(np.float32), rng.uniform(size=(n, 3)).astype(np.float32), nrm)


@pytest.mark.parametrize("data", ["ascii", "binary", "binary_compressed"])
@pytest.mark.parametrize("color,color_type", [("rgb", "F"), ("rgb", "U"), ("rgba", "U"), ("rgba", "F")])
def test_round_trip_every_data_kind_and_colour_packing(tmp_path, data, color, color_type):
    c = _cloud(normals=color == "rgb")
    path = write_pcd(c, tmp_path / "c.pcd", data=data, color=color, color_type=color_type)
    r = read_pcd(path)
    np.testing.assert_array_equal(r.positions, c.positions)  # float32 exact, ascii included
    np.testing.assert_allclose(r.colors, np.rint(c.colors * 255) / 255, atol=1e-7)
    if c.normals is None:
        assert r.normals is None
    else:
        np.testing.assert_array_equal(r.normals, c.normals)
    assert r.frame == "" and r.viewpoint is None  # unorganised, VIEWPOINT 0 0 0
    assert sniff(path) == ".pcd"


def test_lzf_round_trips_and_uses_back_references():
    rng = np.random.default_rng(2)
    for data in [
        b"",
        b"x",
        bytes(5000),
        b"abc" * 700,
        rng.integers(0, 3, 9000).astype(np.uint8).tobytes(),
        rng.integers(0, 256, 3000).astype(np.uint8).tobytes(),
    ]:
        z = lzf_compress(data)
        assert lzf_decompress("t", z, len(data)) == data
    assert len(lzf_compress(bytes(5000))) < 100  # runs become back-references
    # an overlapping back-reference repeats the last bytes: "ab" then copy 7 from 2 back
    assert lzf_decompress("t", bytes([1]) + b"ab" + bytes([(5 << 5) | 0, 1]), 9) == b"ababababa"
    # a long back-reference (length byte): 2 literals + 7 + 2 + 20
    assert lzf_decompress("t", bytes([1]) + b"xy" + bytes([7 << 5, 20, 1]), 31) == (b"xy" * 16)[:31]


def test_organised_cloud_drops_nan_holes_and_is_a_sensor_capture(tmp_path):
    w, h = 16, 12
    uv = np.stack(np.meshgrid(np.linspace(-0.3, 0.3, w), np.linspace(-0.2, 0.2, h)), -1).reshape(-1, 2)
    pos = np.concatenate([uv, np.full((w * h, 1), 2.0)], 1).astype(np.float32)  # a wall 2 m ahead
    holes = np.zeros(w * h, bool)
    holes[[0, 5, 17, 100, 191]] = True
    pos[holes] = np.nan
    pos[50, 2] = np.inf
    holes[50] = True
    col = np.tile(np.float32([1.0, 0.5, 0.0]), (w * h, 1))
    for data in ("ascii", "binary", "binary_compressed"):
        path = write_pcd(PointCloud(pos, col), tmp_path / f"o_{data}.pcd", data=data, width=w, height=h)
        r = read_pcd(path)
        assert len(r) == w * h - holes.sum()
        np.testing.assert_array_equal(r.positions, pos[~holes])  # file order kept
        assert r.frame == "optical"
        np.testing.assert_array_equal(r.viewpoint, [0, 0, 0])  # an organised cloud's 0 0 0 counts
    s = load_subject(tmp_path / "o_binary.pcd")
    assert (s.kind, s.normalisation.up, s.normalisation.units) == ("cloud", "-y", "m")
    p = s.cloud().positions
    assert p[:, 1].min() == pytest.approx(0.0, abs=1e-6)  # stands on its lowest point
    np.testing.assert_allclose(p[:, 2], -2.0, atol=1e-6)  # forward (+z) is now -Z
    # image row 0 (top, camera y = -0.2) is the highest
    assert p[0, 1] == pytest.approx(0.4, abs=1e-6) and s.cloud().viewpoint[1] == pytest.approx(0.2, abs=1e-6)
    forced = load_subject(tmp_path / "o_binary.pcd", up="+y", units="cm")
    assert forced.normalisation.up == "+y" and forced.cloud().positions[:, 1].min() == pytest.approx(0.0, abs=1e-6)


def test_comment_viewpoint_and_sequences(tmp_path):
    c = _cloud(50)
    write_pcd(c, tmp_path / "a.pcd", comment="frame_id: head_camera_Optical_frame", viewpoint=(0.0, -1.0, 0.5))
    r = read_pcd(tmp_path / "a.pcd")
    assert r.frame == "optical"
    np.testing.assert_array_equal(r.viewpoint, [0.0, -1.0, 0.5])
    s = load_subject(tmp_path / "a.pcd")
    # the viewpoint moves with the points: -y turns (0, -1, 0.5) into (0, 1, -0.5), then the floor offset
    np.testing.assert_allclose(s.cloud().viewpoint, [0.0, 1.0 + s.normalisation.offset[1], -0.5], atol=1e-6)
    frames = tmp_path / "walk"
    frames.mkdir()
    for i in (10, 2, 1):
        write_pcd(_cloud(40 + i, seed=i), frames / f"f{i}.pcd", data="binary_compressed")
    seq = load_subject(frames)
    assert seq.kind == "sequence" and seq.frames == 3
    assert [len(seq.frame(i)) for i in range(3)] == [41, 42, 50]  # natural order
    one = tmp_path / "one"
    one.mkdir()
    write_pcd(c, one / "only.pcd")
    assert load_subject(one).kind == "cloud"


def test_extra_fields_counts_and_ascii_float_colours(tmp_path):
    out = tmp_path / "v"
    cases, refused = format_vectors.pcd_cases(out)
    by = {c["file"]: c for c in cases}
    odd = by["pcd/no_version_extra.pcd"]
    assert odd["count"] == 3
    np.testing.assert_allclose(np.reshape(odd["positions"], (3, 3)), [[0.5, 0, 0.25], [1.5, -1, 2.25], [2.5, -2, 4.25]])
    np.testing.assert_allclose(
        np.reshape(odd["colors"], (3, 3)) * 255, [[255, 128, 0], [0, 128, 255], [0x12, 0x34, 0x56]], atol=1e-4
    )
    counts = by["pcd/binary_counts.pcd"]
    assert counts["colors"][:3] == pytest.approx([1 / 255, 2 / 255, 3 / 255])
    assert by["pcd/compressed_counts.pcd"]["positions"] == counts["positions"]
    assert by["pcd/normals_nan.pcd"]["normals"] is None
    assert by["pcd/xyz_only.pcd"]["colors"] == [0.5] * 6
    assert by["pcd/organised_nan.pcd"]["count"] == 41 and by["pcd/organised_nan.pcd"]["frame"] == "optical"
    # every refused file fails with a one-line message that names it
    assert len(refused) == 26
    for case in refused:
        with pytest.raises(PointliftError) as err:
            read_pcd(out / case["file"])
        assert str(err.value).startswith(str(out / case["file"]) + ": ") and "\n" not in str(err.value)


def test_corrupt_files_are_refused_before_allocating(tmp_path):
    head = (
        b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100000000000\nHEIGHT 1\n"
        b"POINTS 100000000000\nDATA binary_compressed\n"
    )
    (tmp_path / "big.pcd").write_bytes(head + np.array([10, 1200000000000 % 2**32], "<u4").tobytes() + bytes(10))
    with pytest.raises(PointliftError, match="uncompressed"):
        read_pcd(tmp_path / "big.pcd")
    (tmp_path / "big2.pcd").write_bytes(head.replace(b"binary_compressed", b"ascii") + b"1 2 3\n")
    with pytest.raises(PointliftError, match="only 1 lines"):
        read_pcd(tmp_path / "big2.pcd")


def _sample(*args):
    exe = [str(POINTLIFT)] if POINTLIFT.exists() else [sys.executable, "-m", "pointlift.cli"]
    return subprocess.run(exe + ["sample", *map(str, args)], capture_output=True, text=True, timeout=120)


def test_cli_reads_pcd_and_refuses_corrupt_ones_with_exit_2(tmp_path):
    write_pcd(_cloud(300), tmp_path / "c.pcd", data="binary_compressed")
    r = _sample(tmp_path / "c.pcd", "--points", 120, "--out", tmp_path / "s.ply")
    assert r.returncode == 0, r.stderr
    assert len(read_ply(tmp_path / "s.ply")) == 120
    _, refused = format_vectors.pcd_cases(tmp_path / "v")
    for case in refused[:6] + [c for c in refused if c["file"].endswith(("not_a_pcd.pcd", "no_xyz.pcd"))]:
        bad = tmp_path / "v" / case["file"]
        r = _sample(bad, "--out", tmp_path / "x.ply")
        assert r.returncode == 2, (case, r.stderr)
        line = r.stderr.strip()
        assert "\n" not in line and str(bad) in line and "Traceback" not in r.stderr
    # a PLY file named .pcd is caught by its first bytes
    (tmp_path / "ply.pcd").write_bytes((tmp_path / "s.ply").read_bytes())
    r = _sample(tmp_path / "ply.pcd", "--out", tmp_path / "x.ply")
    assert r.returncode == 2 and "contents are a PLY file" in r.stderr
    assert not (tmp_path / "x.ply").exists()


def test_vectors_json_carries_the_format_cases(tmp_path):
    from pointlift import vectors

    assert vectors.main([str(tmp_path)]) == 0
    data = json.loads((tmp_path / "vectors.json").read_text())
    for case in data["pcd"]:
        c = read_pcd(tmp_path / case["file"])
        assert len(c) == case["count"] == len(case["positions"]) // 3
        assert c.frame == case["frame"]
    assert {c["file"] for c in data["pcd_broken"]} >= {"pcd/lzf_overrun.pcd", "pcd/truncated.pcd"}
    g = data["gsplat"]
    assert g["count"] == len(read_ply(tmp_path / g["file"])) == 8 and g["normals"] is None
    assert {c["up_chosen"] for c in data["normalise"]} == {"+y", "-y", "+z", "-z", "+x", "-x"}


def test_mangled_files_give_a_cloud_or_one_line(tmp_path):
    """Truncations, flipped bytes, edited headers and inserted junk: never anything but a PointliftError."""
    cases, _ = format_vectors.pcd_cases(tmp_path / "v")
    files = [(tmp_path / "v" / c["file"]).read_bytes() for c in cases]
    rng = np.random.default_rng(4)
    path = tmp_path / "m.pcd"
    errors = 0
    for _ in range(400):
        d = bytearray(files[rng.integers(len(files))])
        kind = rng.integers(4)
        if kind == 0:
            d = d[: rng.integers(len(d))]
        elif kind == 1:
            for _ in range(rng.integers(1, 5)):
                d[rng.integers(len(d))] = rng.integers(256)
        elif kind == 2:
            i = rng.integers(d.find(b"DATA"))
            d[i : i + 1] = bytes([rng.choice(list(b"0123456789 -\n.xe"))])
        else:
            i = rng.integers(len(d) + 1)
            d[i:i] = rng.integers(0, 256, rng.integers(1, 20)).astype(np.uint8).tobytes()
        path.write_bytes(bytes(d))
        try:
            c = read_pcd(path)
        except PointliftError as exc:
            errors += 1
            assert "\n" not in str(exc) and str(exc).startswith(str(path))
        else:
            assert np.isfinite(c.positions).all() and c.colors.min() >= 0 and c.colors.max() <= 1
    assert errors > 100


def test_every_refused_file_is_exit_2_and_one_line_in_the_cli(tmp_path, capsys):
    from pointlift.cli import main

    _, refused = format_vectors.pcd_cases(tmp_path / "v")
    for case in refused:
        bad = tmp_path / "v" / case["file"]
        assert main(["sample", str(bad), "--out", str(tmp_path / "x.ply")]) == 2, case
        err = capsys.readouterr().err.strip()
        problem = "contents are a PNG image" if "not_a_pcd" in case["file"] else case["python_error"]
        assert err.startswith(f"pointlift sample: error: {bad}: {problem}") and "\n" not in err
    assert not (tmp_path / "x.ply").exists()
