"""Per-view input draws (data/variation.py) and the tracks of ``generate`` (orbit, walk, stereo,
temporal pairs, density levels), on real EGL and real people."""

import math

import numpy as np
import pytest
from test_generate import body_cloud, files_of

from pointlift.assets import load_subject, write_ply
from pointlift.cli import main
from pointlift.data.generate import GenerateConfig, generate, merge_shards
from pointlift.data.variation import Draw, axial_sigma, draw_cloud
from pointlift.errors import PointliftError

SMALL = {"views_per_depth": 3, "depths": (1.0, 2.0), "size": 64}


@pytest.fixture(scope="module")
def cloud_file(tmp_path_factory):
    return write_ply(body_cloud(20000), tmp_path_factory.mktemp("subjects") / "capsule.ply")


def test_draws_are_seeded_and_each_probability_moves_only_its_own_condition():
    a = Draw.random(7, (10_000, 300_000), 0.5, 0.5, 0.5)
    assert a == Draw.random(7, (10_000, 300_000), 0.5, 0.5, 0.5)
    draws = [Draw.random(s, (10_000, 300_000)) for s in range(400)]
    pts = np.array([d.points for d in draws])
    assert pts.min() >= 10_000 and pts.max() <= 300_000
    # log-uniform: a third of the draws below 10k * 30^(1/3), the median near sqrt(10k * 300k)
    assert abs(np.mean(pts < 10_000 * 30 ** (1 / 3)) - 1 / 3) < 0.08
    assert 40_000 < np.median(pts) < 75_000
    assert all(d.normals == "true" and d.noise == 0 and not d.lit for d in draws)
    for s in range(50):
        base = Draw.random(s, (10_000, 300_000), 0.3, 0.0, 0.0)
        noisy = Draw.random(s, (10_000, 300_000), 0.3, 1.0, 0.0)
        assert (base.points, base.normals) == (noisy.points, noisy.normals) and 0.2 <= noisy.noise <= 1
    mix = [Draw.random(s, None, 0.3, 0.5, 0.25) for s in range(400)]
    assert abs(np.mean([d.normals == "estimated" for d in mix]) - 0.3) < 0.08
    assert abs(np.mean([d.noise > 0 for d in mix]) - 0.5) < 0.08
    assert abs(np.mean([d.lit for d in mix]) - 0.25) < 0.08


def test_a_draw_takes_a_prefix_and_noise_moves_points_along_the_sensor_rays():
    samples = body_cloud(30000)
    eye = np.array([0.0, 1.0, 2.0])
    clean = draw_cloud(samples, Draw(1, points=5000), eye)
    np.testing.assert_array_equal(clean.positions, samples.positions[:5000])
    noisy = draw_cloud(samples, Draw(1, points=5000, noise=1.0), eye)
    assert len(noisy) < 5000  # dropout patches removed some points
    # every kept point moved along its own ray from the eye, by about the sensor's sigma
    src = samples.positions[:5000].astype(np.float64)
    ray = src - eye
    # match each noisy point to its source: the displacement is parallel to the source's ray
    tree_idx = np.argmin(((noisy.positions[:200, None, :] - src[None]) ** 2).sum(-1), axis=1)
    d = noisy.positions[:200] - src[tree_idx]
    cross = np.linalg.norm(np.cross(d, ray[tree_idx]), axis=1) / np.linalg.norm(ray[tree_idx], axis=1)
    along = cross < 1e-6  # (the nearest source is another point for a few)
    assert along.mean() > 0.9
    sigma = axial_sigma(np.linalg.norm(ray[tree_idx], axis=1))
    assert 0.5 < np.sqrt(np.mean((np.linalg.norm(d[along], axis=1) / sigma[along]) ** 2)) < 1.5
    assert (
        noisy.colors.min() >= 0 and noisy.colors.max() <= 1 and not np.array_equal(noisy.colors[:10], clean.colors[:10])
    )
    assert (
        axial_sigma([1.0])[0] == pytest.approx(0.0012 + 0.0019 * 0.36)
        and axial_sigma([9.0])[0] == axial_sigma([3.0])[0]
    )
    est = draw_cloud(samples, Draw(2, points=8000, normals="estimated"), eye)
    np.testing.assert_allclose(np.linalg.norm(est.normals, axis=1), 1, atol=1e-5)
    # the estimates are close to the true normals (up to sign) on this smooth capsule
    cos = np.abs((est.normals * samples.normals[:8000]).sum(1))
    assert np.median(cos) > math.cos(math.radians(15))


def test_varied_views_record_their_draw_and_render_at_their_density(tmp_path, cloud_file):
    cfg = GenerateConfig(**SMALL, points_range=(500, 20000), estimated_normals=0.5, noise=0.5, lit=0.5, seed=3)
    m = generate([load_subject(cloud_file)], tmp_path / "a", cfg, progress=False)
    assert m.input_points == {"range": [500, 20000]}
    assert all(500 <= v.points <= 20000 for v in m.views) and len({v.points for v in m.views}) == 6
    assert {v.normals for v in m.views} == {"true", "estimated"} and any(v.noise > 0 for v in m.views)
    assert {v.lit for v in m.views} == {True, False}
    again = generate([load_subject(cloud_file)], tmp_path / "b", cfg, progress=False)
    assert files_of(tmp_path / "a") == files_of(tmp_path / "b") and again.views == m.views
    # shards draw the very same inputs
    for k in (1, 2):
        generate([load_subject(cloud_file)], tmp_path / "s", cfg, shard=(k, 2), progress=False)
    merge_shards([tmp_path / "s"])
    assert files_of(tmp_path / "s") == files_of(tmp_path / "a")


def test_levels_orbit_stereo_and_pairs_make_tracks(tmp_path, cloud_file):
    subject = [load_subject(cloud_file)]
    lv = generate(subject, tmp_path / "lv", GenerateConfig(**SMALL, points_levels=(1000, 10000)), progress=False)
    assert [v.id for v in lv.views[:2]] == ["capsule_d1_0000_p1000", "capsule_d1_0000_p10000"]
    assert [v.points for v in lv.views[:4]] == [1000, 10000, 1000, 10000]
    files = files_of(tmp_path / "lv")
    assert files["input/capsule_d1_0000_p1000.png"] != files["input/capsule_d1_0000_p10000.png"]
    assert files["target/capsule_d1_0000_p1000.png"] == files["target/capsule_d1_0000_p10000.png"]

    orbit = generate(
        subject, tmp_path / "o", GenerateConfig(**SMALL, orbit=0.5, points_range=(5000, 5000)), progress=False
    )
    ring = [v for v in orbit.views if v.depth == 1.0]
    assert {v.track for v in ring} == {"capsule_d1"} and [v.frame for v in ring] == [0, 1, 2]
    assert np.diff([v.azimuth for v in ring]) == pytest.approx([0.5, 0.5])
    assert len({v.elevation for v in ring}) == 1 and len({(v.points, v.noise) for v in ring}) == 1

    st = generate(subject, tmp_path / "st", GenerateConfig(**SMALL, stereo=0.063), progress=False)
    left, right = st.views[0], st.views[1]
    assert (left.id, right.id) == ("capsule_d1_0000_L", "capsule_d1_0000_R") and left.track == right.track
    eye = [-np.array(v.extrinsics)[:3, :3].T @ np.array(v.extrinsics)[:3, 3] for v in (left, right)]
    assert np.linalg.norm(eye[1] - eye[0]) == pytest.approx(0.063, abs=1e-9)
    assert np.array_equal(np.array(left.extrinsics)[:3, :3], np.array(right.extrinsics)[:3, :3])

    pairs = generate(subject, tmp_path / "pp", GenerateConfig(**SMALL, pair_step=2.0, noise=1.0), progress=False)
    a, b = pairs.views[0], pairs.views[1]
    assert a.track == b.track == "capsule_d1_0000" and (a.frame, b.frame) == (0, 1)
    assert 0.25 <= abs(b.azimuth - a.azimuth) <= 2.0 and a.noise == b.noise > 0
    assert len(pairs.views) == 2 * 2 * 3


def test_walk_frames_pose_the_person_at_their_own_time(tmp_path, humans):
    man = humans / "animated/cesiumman/CesiumMan.glb"
    cfg = GenerateConfig(views_per_depth=3, depths=(2.0,), size=64, orbit=0.0, frame_dt=0.25, points_range=(3000, 3000))
    m = generate([load_subject(man)], tmp_path / "w", cfg, progress=False)
    assert [v.time for v in m.views] == [0.0, 0.25, 0.5] and len({v.azimuth for v in m.views}) == 1
    files = files_of(tmp_path / "w")
    targets = [files[f"target/{v.id}.png"] for v in m.views]
    assert len(set(targets)) == 3  # the body moved between frames, the camera did not


def test_walk_pairs_at_every_phase(tmp_path, humans):
    """--pair-step with --frame-dt and --time-range: each camera poses the person at its own
    time, its second frame dt later (and turned), both from one draw of the same points."""
    man = humans / "animated/cesiumman/CesiumMan.glb"
    cfg = GenerateConfig(
        views_per_depth=3, depths=(2.0,), size=64, pair_step=1.0, frame_dt=0.05, time_range=(0.0, 1.0), noise=1.0
    )
    m = generate([load_subject(man)], tmp_path / "w", cfg, progress=False)
    firsts, seconds = m.views[0::2], m.views[1::2]
    assert all(a.track == b.track and (a.frame, b.frame) == (0, 1) for a, b in zip(firsts, seconds, strict=True))
    assert all(
        0 <= a.time <= 1 and b.time == pytest.approx(a.time + 0.05) for a, b in zip(firsts, seconds, strict=True)
    )
    assert len({a.time for a in firsts}) == 3  # every camera its own phase
    assert all(a.noise == b.noise > 0 for a, b in zip(firsts, seconds, strict=True))  # one draw per pair
    files = files_of(tmp_path / "w")
    assert files[f"target/{firsts[0].id}.png"] != files[f"target/{seconds[0].id}.png"]
    again = generate([load_subject(man)], tmp_path / "w2", cfg, progress=False)
    assert [v.time for v in again.views] == [v.time for v in m.views] and files_of(tmp_path / "w2") == files
    # two workers pose the person themselves, one time each: the very same files
    shared = generate([load_subject(man)], tmp_path / "w3", cfg, workers=2, progress=False)
    assert shared.to_dict() == m.to_dict() and files_of(tmp_path / "w3") == files
    assert not [p for p in (tmp_path / "w3").rglob("*") if ".scenes-" in p.name]


def test_bad_combinations_are_one_line(tmp_path, cloud_file, capsys):
    with pytest.raises(PointliftError, match="--frame-dt"):
        GenerateConfig(frame_dt=0.1)
    with pytest.raises(PointliftError, match="--time or --time-range"):
        GenerateConfig(time=0.5, time_range=(0.0, 1.0))
    with pytest.raises(PointliftError, match="one of --orbit"):
        GenerateConfig(orbit=1.0, stereo=0.063)
    with pytest.raises(PointliftError, match="instead of --input-points"):
        GenerateConfig(points_range=(10, 20), input_points=5)
    for flags, problem in (
        (["--points-range", "20,10"], "LO <= HI"),
        (["--noise", "2"], "fraction in [0, 1]"),
        (["--time-range", "1,0"], "LO <= HI"),
        (["--time-range", "0"], "LO,HI"),
    ):
        with pytest.raises(SystemExit) as exc:  # argparse: usage and one error line, exit 2
            main(["generate", str(cloud_file), "--out", str(tmp_path / "x"), *flags])
        assert exc.value.code == 2 and problem in capsys.readouterr().err.splitlines()[-1]
    assert not (tmp_path / "x").exists()


def test_a_prefix_is_coloured_over_its_own_footprint(tmp_path):
    """Varied views draw prefixes of one set of mesh samples; each prefix carries the colours of a
    cloud of its size (the texture over larger squares), not the full set's: striped cloth at few
    points is its grey, not random black and white blocks."""
    from test_assets_make import write_obj_quads

    from pointlift.assets.sample import footprint_of, sample_surface
    from pointlift.data.generate import prepare_scene

    stripes = np.zeros((64, 64, 3), np.uint8)
    stripes[:, (np.arange(64) // 2) % 2 == 1] = 255  # columns two texels wide
    subject = load_subject(write_obj_quads(tmp_path, [(0, 0, 1, 1)], texture=stripes))
    for colors, spread in (("footprint", lambda s: s < 0.05), ("point", lambda s: s > 0.35)):
        cfg = GenerateConfig(**SMALL, points_levels=(100, 4000), colors=colors)
        scene = prepare_scene(subject, 0, cfg)
        assert len(scene.sparse) == 4000
        drawn = draw_cloud(scene.sparse, Draw(seed=0, points=100), (0, 0, 2), scene.colors_for)
        np.testing.assert_array_equal(drawn.positions, scene.sparse.positions[:100])
        assert spread(float(drawn.colors.std())), (colors, drawn.colors.std())
    mesh = subject.mesh()
    want = sample_surface(mesh, 4000, seed=scene_seed(cfg), footprint=footprint_of(mesh, 100)).colors[:100]
    scene = prepare_scene(subject, 0, GenerateConfig(**SMALL, points_levels=(100, 4000)))
    np.testing.assert_array_equal(scene.colors_for(100), want)
    np.testing.assert_array_equal(scene.colors_for(4000), scene.sparse.colors)


def scene_seed(cfg: GenerateConfig, index: int = 0) -> int:
    from pointlift.data.generate import _seed

    return _seed(cfg.seed, index)
