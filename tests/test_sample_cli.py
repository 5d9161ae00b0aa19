"""`pointlift sample` end to end (subprocess): good runs and every bad input -> rc 2, one line."""

import subprocess
import sys
from pathlib import Path

import numpy as np

from pointlift.assets import PointCloud, read_ply, write_ply
from test_assets_make import checker_texture, write_obj_quads, write_quad_glb, write_skinned_glb

REPO = Path(__file__).resolve().parents[1]
POINTLIFT = REPO / ".venv" / "bin" / "pointlift"


def run(*args, cwd=None):
    exe = [str(POINTLIFT)] if POINTLIFT.exists() else [sys.executable, "-m", "pointlift.cli"]
    return subprocess.run(exe + ["sample", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=120)


def test_help_explains():
    r = run("--help")
    assert r.returncode == 0
    for flag in ("--points", "--fraction", "--colors", "--out", "--time", "--clip", "--seed", "--ascii"):
        assert flag in r.stdout


def test_mesh_to_coloured_ply_deterministic(tmp_path):
    obj = write_obj_quads(tmp_path / "m", [(0, 0, 1, 1)], texture=checker_texture())
    a, b = tmp_path / "a.ply", tmp_path / "b.ply"
    assert run(obj, "--points", 3000, "--out", a, "--seed", 4).returncode == 0
    assert run(obj, "--points", 3000, "--out", b, "--seed", 4).returncode == 0
    assert a.read_bytes() == b.read_bytes()
    c = read_ply(a)
    assert len(c) == 3000 and c.normals is not None
    assert set(np.unique(c.colors).tolist()) >= {0.0, 1.0}
    r = run(obj, "--fraction", 0.5, "--out", tmp_path / "f.ply", "--ascii")
    assert r.returncode == 0, r.stderr
    assert read_ply(tmp_path / "f.ply").positions.shape == (2, 3)  # half of 4 vertices
    assert (tmp_path / "f.ply").read_bytes().startswith(b"ply\nformat ascii")


def test_colour_rule(tmp_path):
    """Footprint colours (the default) average a texture finer than the sample spacing; --colors point
    reads the texel at each sample: cloth of stripes two texels wide is grey, or black and white."""
    stripes = np.zeros((64, 64, 3), np.uint8)
    stripes[:, (np.arange(64) // 2) % 2 == 1] = 255
    obj = write_obj_quads(tmp_path / "m", [(0, 0, 1, 1)], texture=stripes)
    for rule, spread in (("footprint", lambda s: s < 0.1), ("point", lambda s: s > 0.35)):
        out = tmp_path / f"{rule}.ply"
        r = run(obj, "--points", 400, "--colors", rule, "--out", out)
        assert r.returncode == 0, r.stderr
        assert spread(float(read_ply(out).colors.std())), rule
    assert run(obj, "--points", 400, "--out", tmp_path / "d.ply").returncode == 0
    assert (tmp_path / "d.ply").read_bytes() == (tmp_path / "footprint.ply").read_bytes()


def test_skinned_at_two_times_and_clip(tmp_path):
    rig = write_skinned_glb(tmp_path / "rig.glb")
    t0, t1 = tmp_path / "t0.ply", tmp_path / "t1.ply"
    assert run(rig, "--points", 500, "--out", t0, "--time", 0).returncode == 0
    assert run(rig, "--points", 500, "--out", t1, "--time", 0.5, "--clip", "bend").returncode == 0
    assert not np.array_equal(read_ply(t0).positions, read_ply(t1).positions)
    r = run(rig, "--points", 500, "--out", t1, "--clip", "nope", "--time", 0.5)
    assert r.returncode == 2 and "no clip named" in r.stderr


def test_cloud_subsampled(tmp_path):
    rng = np.random.default_rng(0)
    cloud = PointCloud(rng.random((1000, 3)).astype(np.float32), rng.random((1000, 3)).astype(np.float32))
    write_ply(cloud, tmp_path / "dense.ply")
    assert run(tmp_path / "dense.ply", "--out", tmp_path / "s.ply").returncode == 0
    assert len(read_ply(tmp_path / "s.ply")) == 100  # default 10 %
    assert run(tmp_path / "dense.ply", "--points", 250, "--out", tmp_path / "s.ply").returncode == 0
    assert len(read_ply(tmp_path / "s.ply")) == 250


def _good_ply(tmp_path, name="g.ply", **kw):
    rng = np.random.default_rng(1)
    c = PointCloud(
        rng.random((100, 3)).astype(np.float32),
        rng.random((100, 3)).astype(np.float32),
        rng.random((100, 3)).astype(np.float32),
    )
    return write_ply(c, tmp_path / name, **kw)


def _bad_cases(tmp_path):
    """(subject path, words the message must contain) for every kind of bad input."""
    cases = []
    cases.append((tmp_path / "missing.obj", "file not found"))
    good = _good_ply(tmp_path).read_bytes()
    (tmp_path / "truncated.ply").write_bytes(good[:-100])
    cases.append((tmp_path / "truncated.ply", "truncated"))
    (tmp_path / "lies.ply").write_bytes(good.replace(b"element vertex 100", b"element vertex 120"))
    cases.append((tmp_path / "lies.ply", "truncated"))
    asc = _good_ply(tmp_path, "asc.ply", encoding="ascii").read_bytes()
    (tmp_path / "asciilies.ply").write_bytes(asc.replace(b"element vertex 100", b"element vertex 101"))
    cases.append((tmp_path / "asciilies.ply", "101"))
    lines = asc.split(b"\n")
    k = lines.index(b"end_header") + 5
    lines[k] = b" ".join(lines[k].split()[:-2])
    (tmp_path / "short.ply").write_bytes(b"\n".join(lines))
    cases.append((tmp_path / "short.ply", "short"))
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n")
    cases.append((tmp_path / "nan.obj", "NaN or Inf"))
    (tmp_path / "nanply.ply").write_bytes(asc.replace(asc.split(b"end_header\n")[1].split()[0], b"nan", 1))
    cases.append((tmp_path / "nanply.ply", "NaN or Inf"))
    (tmp_path / "body.fbx").write_bytes(b"Kaydara FBX Binary")
    cases.append((tmp_path / "body.fbx", "unknown format"))
    (tmp_path / "empty.obj").write_text("# exported with no geometry\n")
    cases.append((tmp_path / "empty.obj", "no vertices"))
    (tmp_path / "nofaces.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    cases.append((tmp_path / "nofaces.obj", "no faces"))
    obj = write_obj_quads(tmp_path / "notex", [(0, 0, 1, 1)], mtl_lines=["map_Kd textures/skin.png"])
    cases.append((obj, "skin.png"))
    glb = write_quad_glb(tmp_path / "ext.glb", texture="gone.png")
    cases.append((glb, "gone.png"))
    (tmp_path / "image.ply").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(200))
    cases.append((tmp_path / "image.ply", "contents are a PNG image"))
    (tmp_path / "junk.ply").write_bytes(b"\x00\x01\x02 not a point cloud")
    cases.append((tmp_path / "junk.ply", "not a PLY"))
    (tmp_path / "text.glb").write_text("hello, I am not binary glTF")
    cases.append((tmp_path / "text.glb", "not a GLB"))
    (tmp_path / "jpeg.obj").write_bytes(b"\xff\xd8\xff\xe0\x00\x10JFIF\x00" + bytes(100))
    cases.append((tmp_path / "jpeg.obj", "contents are a JPEG image"))
    (tmp_path / "blob.obj").write_bytes(b"\x07\x00\x01 some binary blob")
    cases.append((tmp_path / "blob.obj", "not an OBJ"))
    glb = write_quad_glb(tmp_path / "cut.glb", texture="embedded")
    glb.write_bytes(glb.read_bytes()[:600])
    cases.append((glb, "truncated GLB"))
    (tmp_path / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    cases.append((tmp_path / "flat.obj", "no surface area"))
    return cases


def test_every_bad_input_one_line_rc2_nothing_written(tmp_path):
    cases = _bad_cases(tmp_path)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    exe = [str(POINTLIFT)] if POINTLIFT.exists() else [sys.executable, "-m", "pointlift.cli"]
    # all cases at once: each is its own process with its own output path
    procs = [
        subprocess.Popen(
            exe + ["sample", str(subject), "--points", "100", "--out", str(out_dir / f"cloud{i}.ply")],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i, (subject, _) in enumerate(cases)
    ]
    for (subject, words), proc in zip(cases, procs):
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 2, (subject, stdout, stderr)
        lines = stderr.strip().splitlines()
        assert len(lines) == 1, stderr
        assert "Traceback" not in stderr
        # the file named is the subject, or for a texture the MTL that refers to it
        assert subject.stem in lines[0] and words in lines[0], lines[0]
    assert list(out_dir.iterdir()) == []  # nothing half written


def test_bad_arguments(tmp_path):
    obj = write_obj_quads(tmp_path / "m", [(0, 0, 1, 1)])
    r = run(obj, "--points", 0, "--out", tmp_path / "x.ply")
    assert r.returncode == 2 and "--points" in r.stderr
    r = run(obj, "--points", 10, "--out", tmp_path / "no" / "x.ply")
    assert r.returncode == 2 and "does not exist" in r.stderr and "Traceback" not in r.stderr
    r = run(obj, "--points", 10, "--fraction", 0.1, "--out", tmp_path / "x.ply")
    assert r.returncode == 2  # argparse: mutually exclusive
