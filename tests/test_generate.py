"""Training-pair generation on real EGL: determinism, shards + merge, workers, resume,
the CLI, and an integration run on real people (MakeHuman, anny, animated CesiumMan)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pointlift.assets import PointCloud, load_subject, write_ply
from pointlift.cli import main
from pointlift.data.generate import GenerateConfig, generate, merge_shards
from pointlift.data.manifest import Manifest
from pointlift.errors import PointliftError
from pointlift.splat.params import CODE_EDGE, SplatParams

SMALL = {"views_per_depth": 2, "depths": (1.0, 3.0), "size": 64}


def body_cloud(n=6000, seed=0) -> PointCloud:
    """A person-sized capsule (1.7 m tall, Y up) with a colour pattern and outward normals."""
    rng = np.random.default_rng(seed)
    y = rng.uniform(0.1, 1.7, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    r = 0.18 + 0.05 * np.sin(y * 6)
    pos = np.c_[r * np.cos(phi), y, r * np.sin(phi)].astype(np.float32)
    nrm = np.c_[np.cos(phi), np.zeros(n), np.sin(phi)].astype(np.float32)
    col = np.c_[0.5 + 0.5 * np.sin(3 * phi), (y / 1.7), 0.5 + 0.5 * np.cos(8 * y)].astype(np.float32)
    return PointCloud(pos, col, nrm)


@pytest.fixture(scope="module")
def cloud_file(tmp_path_factory):
    return write_ply(body_cloud(), tmp_path_factory.mktemp("subjects") / "capsule.ply")


def files_of(folder: Path) -> dict:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*.png"))
        if not p.name.startswith(".")
    }


def test_same_command_gives_byte_identical_files(tmp_path, cloud_file):
    cfg = GenerateConfig(**SMALL, input_fraction=0.3, seed=5)
    a = generate([load_subject(cloud_file)], tmp_path / "a", cfg, progress=False)
    generate([load_subject(cloud_file)], tmp_path / "b", cfg, progress=False)
    fa, fb = files_of(tmp_path / "a"), files_of(tmp_path / "b")
    assert len(fa) == 3 * 2 * 2 and fa == fb
    assert (tmp_path / "a/manifest.json").read_bytes() == (tmp_path / "b/manifest.json").read_bytes()
    # manifest records match the files and the camera conventions
    m = Manifest.load(tmp_path / "a")
    assert [v.id for v in m.views] == ["capsule_d1_0000", "capsule_d1_0001", "capsule_d3_0000", "capsule_d3_0001"]
    assert m.input_points == {"fraction": 0.3} and m.size == [64, 64] and m.seed == 5
    assert m.subjects[0].kind == "cloud" and m.subjects[0].source == str(cloud_file)
    assert all(0 <= v.azimuth < 360 and -15 <= v.elevation <= 35 for v in m.views)
    assert len({v.azimuth for v in m.views}) == 4
    mask = np.asarray(Image.open(tmp_path / "a" / a.views[0].mask))
    assert mask.dtype == np.uint8 and set(np.unique(mask)) <= {0, 255} and (mask == 255).mean() > 0.02
    # another seed, other cameras
    c = generate(
        [load_subject(cloud_file)], tmp_path / "c", GenerateConfig(**SMALL, input_fraction=0.3, seed=6), progress=False
    )
    assert [v.azimuth for v in c.views] != [v.azimuth for v in a.views]


def test_shards_merge_to_the_unsharded_dataset(tmp_path, cloud_file):
    cfg = GenerateConfig(**SMALL, input_fraction=0.2)
    subjects = [load_subject(cloud_file), load_subject(cloud_file)]  # same file twice: names made unique
    whole = generate(subjects, tmp_path / "whole", cfg, progress=False)
    assert [s.name for s in whole.subjects] == ["capsule", "capsule-2"]
    # shards into one folder, merged in place
    for k in (1, 2):
        part = generate(subjects, tmp_path / "one", cfg, shard=(k, 2), progress=False)
        assert len(part.views) == 4
    assert not (tmp_path / "one/manifest.json").exists()
    merged = merge_shards([tmp_path / "one"])
    assert merged.to_dict() == whole.to_dict()
    assert (tmp_path / "one/manifest.json").read_bytes() == (tmp_path / "whole/manifest.json").read_bytes()
    assert files_of(tmp_path / "one") == files_of(tmp_path / "whole")
    # shards on two "machines", merged with the CLI into a third folder
    generate(subjects, tmp_path / "p1", cfg, shard=(1, 2), progress=False)
    generate(subjects, tmp_path / "p2", cfg, shard=(2, 2), progress=False)
    assert main(["merge", str(tmp_path / "p1"), str(tmp_path / "p2"), "--out", str(tmp_path / "m")]) == 0
    assert files_of(tmp_path / "m") == files_of(tmp_path / "whole")
    assert Manifest.load(tmp_path / "m").to_dict() == whole.to_dict()


def test_shards_of_pairs_and_levels_merge_in_the_jobs_order(tmp_path, cloud_file):
    """Views named with suffixes (a pair's frame b, a density level) merge back in the order of
    the unsharded job, whatever shard each landed in."""
    for name, extra in (("pairs", {"pair_step": 1.0}), ("levels", {"points_levels": (300, 900)})):
        cfg = GenerateConfig(**SMALL, **extra)
        whole = generate([load_subject(cloud_file)], tmp_path / name, cfg, progress=False)
        for k in (1, 2, 3):
            generate([load_subject(cloud_file)], tmp_path / f"{name}-sh", cfg, shard=(k, 3), progress=False)
        merged = merge_shards([tmp_path / f"{name}-sh"])
        assert [v.id for v in merged.views] == [v.id for v in whole.views] and merged.to_dict() == whole.to_dict()


def test_merge_refuses_missing_or_foreign_shards(tmp_path, cloud_file, capsys):
    cfg = GenerateConfig(**SMALL, input_fraction=0.2)
    generate([load_subject(cloud_file)], tmp_path / "x", cfg, shard=(1, 3), progress=False)
    with pytest.raises(PointliftError, match="missing shard"):
        merge_shards([tmp_path / "x"])
    generate(
        [load_subject(cloud_file)],
        tmp_path / "y",
        GenerateConfig(**SMALL, input_fraction=0.2, seed=9),
        shard=(2, 3),
        progress=False,
    )
    generate([load_subject(cloud_file)], tmp_path / "z", cfg, shard=(3, 3), progress=False)
    assert (
        main(["merge", str(tmp_path / "x"), str(tmp_path / "y"), str(tmp_path / "z"), "--out", str(tmp_path / "o")])
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "seed differs" in err[0]


def test_two_workers_write_the_same_files(tmp_path, cloud_file):
    cfg = GenerateConfig(**SMALL, input_fraction=0.25)
    generate([load_subject(cloud_file)], tmp_path / "w1", cfg, progress=False)
    generate([load_subject(cloud_file)], tmp_path / "w2", cfg, workers=2, progress=False)
    assert files_of(tmp_path / "w1") == files_of(tmp_path / "w2")
    assert (tmp_path / "w1/manifest.json").read_bytes() == (tmp_path / "w2/manifest.json").read_bytes()
    assert not [p for p in (tmp_path / "w2").rglob("*") if ".tmp" in p.name or ".scenes-" in p.name]


def test_a_dead_worker_stops_the_job_with_one_line(tmp_path, cloud_file):
    """Workers are spawned: from a script read on stdin they cannot start (they re-run ``__main__``
    from its path). The job must stop with one line, where a multiprocessing.Pool started new
    workers and waited for the lost tasks for ever."""
    script = (
        "from pointlift.assets import load_subject\n"
        "from pointlift.data.generate import GenerateConfig, generate\n"
        "from pointlift.errors import PointliftError\n"
        f"cfg = GenerateConfig(**{SMALL!r}, input_fraction=0.25)\n"
        "try:\n"
        f"    generate([load_subject({str(cloud_file)!r})], {str(tmp_path / 'd')!r}, cfg, workers=2, progress=False)\n"
        "except PointliftError as exc:\n"
        "    print('ERROR', exc)\n"
    )
    proc = subprocess.run([sys.executable, "-"], input=script, capture_output=True, text=True, timeout=300)
    assert "ERROR a render worker process died" in proc.stdout, proc.stdout + proc.stderr[-2000:]


def test_rerun_resumes_and_refuses_other_settings(tmp_path, cloud_file):
    out = tmp_path / "d"
    cfg = GenerateConfig(**SMALL, input_fraction=0.2)
    m = generate([load_subject(cloud_file)], out, cfg, progress=False)
    first, second = m.views[0], m.views[1]
    original = (out / first.input).read_bytes()
    (out / first.input).unlink()  # an interrupted view: rendered again
    (out / second.target).write_bytes(b"kept")  # a finished view: left alone
    generate([load_subject(cloud_file)], out, cfg, progress=False)
    assert (out / first.input).is_file() and (out / second.target).read_bytes() == b"kept"
    assert (out / first.input).read_bytes() == original
    with pytest.raises(PointliftError, match="other settings"):
        generate([load_subject(cloud_file)], out, GenerateConfig(**SMALL, input_fraction=0.5), progress=False)


def test_cli_generate_and_sheet(tmp_path, cloud_file, capsys):
    out = tmp_path / "pairs"
    params = tmp_path / "splat.json"
    params.write_text(json.dumps({"law": "inverse", "lam": 0.03, "shape": "disk"}))
    rc = main(
        [
            "generate",
            str(cloud_file),
            "--out",
            str(out),
            "--views-per-depth",
            "1",
            "--depths",
            "2,1",
            "--size",
            "48",
            "--input-fraction",
            "0.5",
            "--splat",
            str(params),
            "--no-progress",
        ]
    )
    assert rc == 0
    assert "generate:" not in capsys.readouterr().err  # --no-progress: no bar
    m = Manifest.load(out)
    assert [v.depth for v in m.views] == [1.0, 2.0] and m.splat["law"] == "inverse" and m.splat["shape"] == "disk"
    assert Image.open(out / m.views[0].input).size == (48, 48)
    assert main(["sheet", str(out), "--out", str(tmp_path / "sheet.png"), "--per-depth", "1", "--cell", "32"]) == 0
    sheet = Image.open(tmp_path / "sheet.png")
    assert sheet.width >= 2 * 32 and sheet.height >= 2 * 32
    # bad input: one line, exit 2
    capsys.readouterr()
    assert main(["generate", str(tmp_path / "nope.ply"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope.ply" in err[0]
    with pytest.raises(SystemExit):
        main(["generate", str(cloud_file), "--out", str(out), "--shard", "3/2"])
    assert main(["sheet", str(tmp_path), "--out", str(tmp_path / "s.png")]) == 2


# --- real people -----------------------------------------------------------------------
def coverage_agrees(folder: Path, view) -> tuple[float, float]:
    """(target coverage, share of input splat pixels that fall on or next to the target)."""
    mask = np.asarray(Image.open(folder / view.mask)) > 0
    inp = np.asarray(Image.open(folder / view.input)).astype(int)
    assert inp.shape[2] == 4  # RGB + the splat code: 0 off the splats, >= CODE_EDGE on them
    drawn = inp[..., 3] > 0
    assert (inp[..., 3][drawn] >= round(255 * CODE_EDGE) - 1).all() and (inp[..., :3][~drawn] == 255).all()
    near = mask.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near |= np.roll(np.roll(mask, dy, 0), dx, 1)
    return mask.mean(), (drawn & near).sum() / max(drawn.sum(), 1)


def test_integration_on_real_people(tmp_path, humans):
    people = [humans / "makehuman/m_young_african", humans / "anny/anny_f_young_caucasian.glb"]
    cfg = GenerateConfig(views_per_depth=1, depths=(1.0, 2.0, 6.0), size=96, input_points=30_000)
    m = generate([load_subject(p) for p in people], tmp_path / "people", cfg, progress=False)
    assert [s.kind for s in m.subjects] == ["mesh", "mesh"] and len(m.views) == 6
    for v in m.views:
        cover, agree = coverage_agrees(tmp_path / "people", v)
        assert cover > 0.002, v.id
        assert agree > 0.9, (v.id, agree)  # sparse points sit on the rendered body
        target = np.asarray(Image.open(tmp_path / "people" / v.target))
        mask = np.asarray(Image.open(tmp_path / "people" / v.mask)) > 0
        assert (target[~mask] == 255).all() and (target[mask] < 250).any()
    assert main(["sheet", str(tmp_path / "people"), "--out", str(tmp_path / "sheet.png")]) == 0
    assert Image.open(tmp_path / "sheet.png").size[0] > 200


def test_integration_animated_cesiumman_at_two_times(tmp_path, humans):
    man = humans / "animated/cesiumman/CesiumMan.glb"
    runs = {}
    for t in (0.0, 0.6):
        cfg = GenerateConfig(views_per_depth=1, depths=(2.0,), size=96, input_points=20_000, time=t)
        out = tmp_path / f"t{t}"
        runs[t] = (out, generate([load_subject(man)], out, cfg, progress=False))
    for t, (out, m) in runs.items():
        assert m.subjects[0].kind == "skinned" and m.subjects[0].time == t
        cover, agree = coverage_agrees(out, m.views[0])
        assert cover > 0.01 and agree > 0.9, (t, agree)
    (a, ma), (b, mb) = runs[0.0], runs[0.6]
    assert ma.views[0].azimuth == mb.views[0].azimuth  # same camera, another pose
    for key in ("input", "target", "mask"):
        pa = np.asarray(Image.open(a / getattr(ma.views[0], key)))
        pb = np.asarray(Image.open(b / getattr(mb.views[0], key)))
        assert (pa != pb).any(), key


def test_fraction_of_a_mesh_is_a_one_line_error(tmp_path, humans, capsys):
    man = humans / "animated/cesiumman/CesiumMan.glb"
    assert main(["generate", str(man), "--out", str(tmp_path / "x"), "--input-fraction", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "CesiumMan.glb" in err[0] and "--input-points" in err[0]
    assert not (tmp_path / "x").exists()  # nothing written


def test_sequence_of_ply_frames_renders_the_frame_at_time(tmp_path):
    frames = tmp_path / "clip"
    frames.mkdir()
    for i in range(2):
        c = body_cloud(seed=i)
        c.positions[:, 0] += 0.4 * i  # the person steps aside in frame 1
        write_ply(c, frames / f"frame{i}.ply")
    outs = {}
    for t in (0.0, 1 / 30):  # 30 fps: the second time is frame 1
        # splats sized to close the holes of this sparse capsule (~2 cm spacing)
        cfg = GenerateConfig(
            views_per_depth=1, depths=(2.0,), size=96, input_fraction=0.5, time=t, splat=SplatParams(c=0.035, d=0.0)
        )
        m = generate([load_subject(frames)], tmp_path / f"t{t:.3f}", cfg, progress=False)
        assert m.subjects[0].kind == "sequence" and m.subjects[0].time == t
        outs[t] = (tmp_path / f"t{t:.3f}", m.views[0])
    (a, va), (b, vb) = outs.values()
    assert va.extrinsics != vb.extrinsics  # the ring follows the subject's centre
    assert coverage_agrees(a, va)[1] > 0.9 and coverage_agrees(b, vb)[1] > 0.9
