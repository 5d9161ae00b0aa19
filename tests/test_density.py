"""Contracts 2 and 3: estimated normals, point spacing, the density-scaled splat size
(SplatParams.spacing, u_density in the renderer), and where they are applied on load."""

import json
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from pointlift.assets import PointCloud, load_subject, write_ply
from pointlift.assets.normals import estimate_normals, needs_normals, with_normals
from pointlift.data.cameras import Camera, look_at
from pointlift.errors import PointliftError
from pointlift.splat.fit import constant_size
from pointlift.splat.params import DEFAULT_SPACING, SplatParams
from pointlift.splat.render import Renderer
from pointlift.splat.spacing import PROBES, cloud_spacing, density_scale

REPO_MODEL = __import__("pathlib").Path(__file__).resolve().parents[1] / "models" / "default" / "model.onnx"


def sphere(n, radius=0.3, centre=(0.0, 1.0, 0.0), seed=0):
    v = np.random.default_rng(seed).normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return np.asarray(centre) + radius * v, v


def grid(nx, ny, step, z=0.0):
    x, y = np.meshgrid(np.arange(nx) * step, np.arange(ny) * step, indexing="ij")
    return np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], axis=1)


def angles(a, b):
    return np.degrees(np.arccos(np.clip((a * b).sum(1), -1, 1)))


# --- estimated normals ------------------------------------------------------------------
def test_sphere_normals_are_radial_and_point_away_from_the_vertical_axis():
    pos, radial = sphere(3000)
    n = estimate_normals(pos)
    assert n.dtype == np.float32 and n.shape == pos.shape
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1, atol=1e-5)
    err = angles(n, radial)
    assert np.median(err) < 3
    # the sign is only undecided where the normal is (nearly) vertical: at the poles
    horizontal = np.linalg.norm(radial[:, [0, 2]], axis=1) > 0.2
    assert (err[horizontal] < 20).all()


def test_viewpoint_decides_the_sign():
    pos, radial = sphere(2000, centre=(0.5, 1.0, -0.2))
    inside = estimate_normals(pos, viewpoint=(0.5, 1.0, -0.2))  # a sensor inside sees the inner side
    assert np.median(angles(inside, -radial)) < 3
    plane = grid(40, 40, 0.01) + np.random.default_rng(1).normal(scale=1e-4, size=(1600, 3))
    for eye, want in (((0.2, 0.2, 2.0), [0, 0, 1]), ((0.2, 0.2, -2.0), [0, 0, -1])):
        n = estimate_normals(plane, viewpoint=eye)
        assert (angles(n, np.array([want])) < 2).all()
    # without one, a plane behind the vertical axis faces away from it (-Z)
    behind = plane - [0.2, 0.0, 0.5]
    behind = np.concatenate([behind, [[0.0, 0.0, 0.5]]])  # one point in front puts the axis at z = 0
    n = estimate_normals(behind)
    assert np.median(n[:-1, 2]) < -0.99


def test_cylinder_normals_without_a_viewpoint_point_outwards():
    rng = np.random.default_rng(2)
    t = rng.uniform(0, 2 * math.pi, 4000)
    pos = np.stack([0.2 * np.cos(t), rng.uniform(0, 1.5, 4000), 0.2 * np.sin(t)], axis=1) + [1.0, 0.0, -2.0]
    n = estimate_normals(pos)
    out = np.stack([np.cos(t), np.zeros_like(t), np.sin(t)], axis=1)
    assert (angles(n, out) < 10).mean() > 0.99


def test_signs_propagate_so_the_inner_sides_of_two_legs_come_out_right():
    rng = np.random.default_rng(6)
    legs = []
    for x in (-0.12, 0.12):  # the vertical axis runs between them: their inner sides face it
        t = rng.uniform(0, 2 * math.pi, 3000)
        legs.append(
            (
                np.stack([x + 0.08 * np.cos(t), rng.uniform(0, 0.9, 3000), 0.08 * np.sin(t)], 1),
                np.stack([np.cos(t), 0 * t, np.sin(t)], 1),
            )
        )
    pos, out = np.concatenate([p for p, _ in legs]), np.concatenate([o for _, o in legs])
    axis = estimate_normals(pos, orient="axis")
    assert ((axis * out).sum(1) > 0).mean() < 0.8  # the axis rule turns the parts facing the axis inwards
    spread = estimate_normals(pos)  # the default: propagation
    assert ((spread * out).sum(1) > 0).mean() > 0.99
    np.testing.assert_allclose(np.abs((spread * axis).sum(1)), 1, atol=1e-5)  # same axes, signs only
    with pytest.raises(ValueError):
        estimate_normals(pos, orient="sideways")


def test_a_sampled_person_without_normals_gets_them_back_on_load(humans):
    """Issue 11's acceptance: within a median 15 deg of the true normals, >= 90 % with the right sign."""
    from dataclasses import replace

    from pointlift.assets import sample_surface

    cloud = sample_surface(load_subject(humans / "makehuman" / "m_young_african").mesh(), 50_000, seed=4)
    true = cloud.normals / np.linalg.norm(cloud.normals, axis=1, keepdims=True)
    loaded = with_normals(replace(cloud, normals=None))  # what loading a normal-less cloud does
    cos = np.clip((loaded.normals * true).sum(1), -1, 1)
    assert np.degrees(np.median(np.arccos(cos))) < 15
    assert (cos > 0).mean() >= 0.9
    axis = (estimate_normals(cloud.positions, orient="axis") * true).sum(1)
    assert (axis > 0).mean() < 0.8  # the inner sides of limbs: why signs propagate


def test_neighbourhood_is_the_k_nearest_including_the_point_itself():
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(200, 3)) * [1.0, 0.6, 0.3]
    n = estimate_normals(pos, k=16)
    _, nb = cKDTree(pos).query(pos, k=16)
    for i in (0, 57, 199):
        local = pos[nb[i]] - pos[nb[i]].mean(0)
        _, v = np.linalg.eigh(local.T @ local)
        assert abs(abs(float(n[i] @ v[:, 0])) - 1) < 1e-5
    assert not np.allclose(n, estimate_normals(pos, k=8))


def test_non_finite_points_get_zero_normals_and_do_not_disturb_the_rest():
    pos, _ = sphere(500)
    holes = pos.copy()
    holes[[3, 77]] = np.nan
    n = estimate_normals(holes)
    assert (n[[3, 77]] == 0).all()
    keep = np.ones(500, bool)
    keep[[3, 77]] = False
    np.testing.assert_allclose(n[keep], estimate_normals(pos[keep]), atol=1e-6)


def test_tiny_clouds_still_get_unit_normals():
    assert estimate_normals(np.zeros((0, 3))).shape == (0, 3)
    n = estimate_normals(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]))
    np.testing.assert_allclose(np.abs(n[:, 2]), 1, atol=1e-6)  # three points span the z = 0 plane


def test_with_normals_keeps_given_normals_and_replaces_all_zero_ones():
    pos, radial = sphere(400)
    given = PointCloud(pos.astype(np.float32), np.ones((400, 3), np.float32), radial.astype(np.float32))
    assert not needs_normals(given) and with_normals(given) is given
    zero = PointCloud(given.positions, given.colors, np.zeros((400, 3), np.float32))
    assert needs_normals(zero)
    assert np.median(angles(with_normals(zero).normals, radial)) < 3


# --- point spacing --------------------------------------------------------------------------
def test_spacing_of_a_regular_grid_is_the_mean_of_its_eight_neighbours():
    h = 0.004
    # interior points: 4 neighbours at h, 4 at h * sqrt(2)
    assert cloud_spacing(grid(90, 90, h)) == pytest.approx(h * (1 + math.sqrt(2)) / 2, rel=1e-9)
    # scales with the cloud and with 1/sqrt(density) on a surface
    assert cloud_spacing(grid(90, 90, 2 * h)) == pytest.approx(2 * cloud_spacing(grid(90, 90, h)), rel=1e-9)


def test_spacing_probes_follow_file_order_and_drop_non_finite_points():
    rng = np.random.default_rng(4)
    pos = rng.uniform(0, 1, (5000, 3)) * [0.4, 1.7, 0.2]
    tree = cKDTree(pos)
    probes = pos[(np.arange(PROBES) * 5000) // PROBES]
    d, _ = tree.query(probes, k=9)
    assert cloud_spacing(pos) == float(np.median(d[:, 1:].mean(1)))
    with_nan = np.insert(pos, [10, 2000], np.nan, axis=0)
    assert cloud_spacing(with_nan) == cloud_spacing(pos)
    assert cloud_spacing(pos[:8]) == 0.0 and cloud_spacing(pos[:9]) > 0


def test_density_scale_rule():
    p = SplatParams(spacing=0.005)
    assert density_scale(p, 0.01) == pytest.approx(2.0)
    assert density_scale(p, 0.0) == 1.0
    assert density_scale(SplatParams(spacing=0.0), 0.01) == 1.0


# --- SplatParams.spacing --------------------------------------------------------------------
def test_spacing_field_default_json_and_validation(tmp_path):
    assert SplatParams().spacing == DEFAULT_SPACING > 0
    old = SplatParams().to_dict()
    del old["spacing"]
    (tmp_path / "old.json").write_text(json.dumps(old))
    assert SplatParams.load(tmp_path / "old.json").spacing == DEFAULT_SPACING  # old JSON: the default
    SplatParams(spacing=0.012).save(tmp_path / "p.json")
    assert SplatParams.load(tmp_path / "p.json").spacing == 0.012
    for bad in (-0.001, math.nan, math.inf, "5mm"):
        with pytest.raises(ValueError):
            SplatParams(spacing=bad)
    (tmp_path / "bad.json").write_text(json.dumps({"spacing": -1}))
    with pytest.raises(PointliftError, match=r"bad\.json.*spacing"):
        SplatParams.load(tmp_path / "bad.json")


def test_a_model_without_the_key_reads_the_default_spacing(tmp_path):
    """Models exported before the key existed were trained at the default spacing; the shipped
    model carries it."""
    import onnx

    from pointlift.model_meta import read_metadata, write_metadata

    assert read_metadata(REPO_MODEL)["splat"]["spacing"] == DEFAULT_SPACING
    model = onnx.load(str(REPO_MODEL))
    meta = read_metadata(REPO_MODEL)
    meta["splat"] = {k: v for k, v in meta["splat"].items() if k != "spacing"}
    del model.metadata_props[:]
    write_metadata(model, meta)
    onnx.save(model, str(tmp_path / "old.onnx"))
    assert "spacing" not in read_metadata(tmp_path / "old.onnx")["splat"]
    assert SplatParams.load(tmp_path / "old.onnx").spacing == DEFAULT_SPACING


def test_model_metadata_round_trips_the_spacing(tmp_path):
    import onnx
    from onnx import TensorProto, helper

    from pointlift.model_meta import read_metadata, write_metadata

    x = helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, None, None])
    y = helper.make_tensor_value_info("output", TensorProto.FLOAT, [1, 3, None, None])
    model = helper.make_model(helper.make_graph([helper.make_node("Identity", ["input"], ["output"])], "g", [x], [y]))
    write_metadata(model, {"arch": "fast", "splat": SplatParams(spacing=0.0123).to_dict()})
    onnx.save(model, str(tmp_path / "m.onnx"))
    assert read_metadata(tmp_path / "m.onnx")["splat"]["spacing"] == 0.0123
    assert SplatParams.load(tmp_path / "m.onnx").spacing == 0.0123


# --- the renderer's u_density ----------------------------------------------------------------
@pytest.fixture(scope="module")
def r8():
    with Renderer() as r:
        yield r


def _plane_cloud(step, n=7):
    pos = grid(n, n, step) - [(n - 1) * step / 2, (n - 1) * step / 2, 0]
    return PointCloud(pos.astype(np.float32), np.ones((n * n, 3), np.float32), None)


def _width(mask):
    xs = np.nonzero(mask.any(0))[0]
    return xs.max() - xs.min() + 1


def test_splats_grow_with_the_clouds_spacing_over_the_params_spacing(r8):
    cam = Camera(look_at((0, 0, 2), (0, 0, 0)), 128, 128)
    cloud = _plane_cloud(0.05)
    s = r8.spacing(cloud)
    assert s == pytest.approx(cloud_spacing(cloud.positions))
    law = SplatParams(law="poly", a=1, b=1, c=0.02, d=0, e=0, orient="camera", spacing=s)
    same = r8.render_cloud(cloud, cam, law).mask
    off = r8.render_cloud(cloud, cam, constant_size(law, 0.02)).mask  # scaling off: the law's size
    assert np.array_equal(same, off)  # its own spacing: scale exactly 1
    double = r8.render_cloud(cloud, cam, SplatParams(**{**law.to_dict(), "spacing": s / 2})).mask
    explicit = r8.render_cloud(cloud, cam, law, density=2.0).mask
    assert np.array_equal(double, explicit)
    # 7 splats across: the outer edges move out by half the extra size on each side
    focal = 64 / math.tan(math.radians(25))
    extra_px = _width(double) - _width(same)
    assert extra_px == pytest.approx(0.02 * focal / 2, abs=2)


def test_spacing_is_measured_once_per_positions_array(r8):
    cloud = _plane_cloud(0.01)
    first = r8.spacing(cloud)
    cloud.positions *= 3  # edited in place: still the cached value ...
    assert r8.spacing(cloud) == first
    r8.forget(cloud)  # ... until forgotten
    assert r8.spacing(cloud) == pytest.approx(3 * first)
    moved = PointCloud(cloud.positions * 2, cloud.colors)
    assert r8.spacing(moved) == pytest.approx(6 * first)


# --- applied on load ---------------------------------------------------------------------------
def test_clouds_and_sequence_frames_without_normals_load_with_estimated_ones(tmp_path):
    pos, _ = sphere(3000, radius=0.4, centre=(0.0, 0.9, 0.0))
    write_ply(PointCloud(pos.astype(np.float32), np.ones((3000, 3), np.float32)), tmp_path / "c.ply")
    cloud = load_subject(tmp_path / "c.ply").cloud()
    assert cloud.normals is not None
    world = cloud.positions - cloud.positions.mean(0)
    world /= np.linalg.norm(world, axis=1, keepdims=True)
    assert np.median(angles(cloud.normals, world)) < 3
    seq = tmp_path / "seq"
    seq.mkdir()
    for i in range(2):
        write_ply(
            PointCloud((pos + [0.1 * i, 0, 0]).astype(np.float32), np.ones((3000, 3), np.float32)), seq / f"f{i}.ply"
        )
    s = load_subject(seq)
    frame = s.cloud(1 / s.fps)
    assert frame.normals is not None and np.median(angles(frame.normals, world)) < 3
    assert s.cloud(1 / s.fps) is frame  # estimated once per frame
    given = PointCloud(pos.astype(np.float32), np.ones((3000, 3), np.float32), np.tile([0, 1, 0], (3000, 1)))
    write_ply(given, tmp_path / "n.ply")
    np.testing.assert_allclose(load_subject(tmp_path / "n.ply").cloud().normals, given.normals, atol=1e-6)


def test_generate_draws_each_input_cloud_at_its_own_density(tmp_path):
    """Inputs of 1 500 and 12 000 points of one capsule cover about the same pixels with the rule;
    with density scaling off the sparse one is full of holes."""
    from PIL import Image

    from pointlift.data.generate import GenerateConfig, generate

    rng = np.random.default_rng(5)
    n = 24000
    y, phi = rng.uniform(0.1, 1.7, n), rng.uniform(0, 2 * np.pi, n)
    pos = np.c_[0.2 * np.cos(phi), y, 0.2 * np.sin(phi)].astype(np.float32)
    write_ply(
        PointCloud(pos, np.zeros((n, 3), np.float32), np.c_[np.cos(phi), 0 * y, np.sin(phi)].astype(np.float32)),
        tmp_path / "capsule.ply",
    )

    def covered(points, spacing):
        out = tmp_path / f"d{points}_{spacing}"
        cfg = GenerateConfig(
            views_per_depth=1, depths=(2.0,), size=96, input_points=points, seed=1, splat=SplatParams(spacing=spacing)
        )
        m = generate([load_subject(tmp_path / "capsule.ply")], out, cfg, progress=False)
        return (np.asarray(Image.open(out / m.views[0].input))[..., 0] < 128).sum()

    sparse, dense = covered(1500, DEFAULT_SPACING), covered(12000, DEFAULT_SPACING)
    assert abs(sparse - dense) < 0.1 * dense
    assert covered(1500, 0.0) < 0.8 * covered(12000, 0.0)


def test_vectors_reproduce_from_their_own_json(tmp_path):
    """What the web tests read: positions as written give back the recorded answers."""
    from pointlift.vectors import write_vectors

    data = json.loads(write_vectors(tmp_path).read_text())
    names = [c["name"] for c in data["normals"]]
    assert {"sphere", "person_patch", "sensor_patch", "two_legs"} <= set(names)
    for case in data["normals"]:
        pos = np.array(case["positions"])
        assert np.array_equal(pos, pos.astype(np.float32))  # float32 values, as a reader hands over
        want = np.array(case["normals"])
        got = estimate_normals(pos, case["viewpoint"], k=case["k"])
        assert (angles(got, want) < 0.05).all(), case["name"]  # float32 normals: arccos resolves ~0.02 deg
        if case["viewpoint"] is not None:
            assert ((np.array(case["viewpoint"]) - pos) * want).sum(1).min() >= 0
    legs = data["normals"][names.index("two_legs")]  # the web must follow the propagated signs, not the axis rule
    pos, want = np.array(legs["positions"]), np.array(legs["normals"])
    radial = pos - [[-0.08 if x < 0 else 0.08, 0.0, 0.0] for x in pos[:, 0]]
    radial[:, 1] = 0
    assert ((want * radial).sum(1) > 0).mean() > 0.99
    assert ((estimate_normals(pos, orient="axis") * radial).sum(1) > 0).mean() < 0.8
    sphere = data["normals"][names.index("sphere")]
    centre = np.array(sphere["positions"]).mean(0)
    radial = np.array(sphere["positions"]) - centre
    assert np.median(angles(np.array(sphere["normals"]), radial / np.linalg.norm(radial, axis=1, keepdims=True))) < 5
    scales = {}
    for case in data["spacing"]:
        assert cloud_spacing(case["positions"]) == case["spacing"]
        scales[case["name"]] = case["density_scale"]
        assert case["density_scale"] == density_scale(SplatParams(spacing=case["params_spacing"]), case["spacing"])
    assert scales["eight_points"] == scales["scaling_off"] == 1.0 and scales["sphere_500"] > 1
    assert len(data["spacing"][[c["name"] for c in data["spacing"]].index("probes_5000")]["positions"]) > PROBES
    assert {"spacing": -0.001} in data["splat"]["invalid"] and data["splat"]["defaults"]["spacing"] == DEFAULT_SPACING


def test_a_real_kinect_frame_loads_with_normals_towards_the_sensor(real):
    from test_assets_real_pcd import FRAMES, _dominant_plane_normal

    cloud = load_subject(real / "pcl_grabber_sequence" / sorted(FRAMES)[0]).cloud()
    n, p = cloud.normals.astype(np.float64), cloud.positions.astype(np.float64)
    assert np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-5)
    assert ((cloud.viewpoint - p) * n).sum(1).min() >= 0  # world frame viewpoint, as loaded
    plane, _ = _dominant_plane_normal(p)
    on_plane = np.abs((p - p[np.argmin(p[:, 1])]) @ plane) < 0.5  # the carpet's half of the scene
    share_up = (angles(n[on_plane], plane[None]) < 20).mean()
    assert share_up > 0.6, share_up  # the carpet's normals face up
    assert 0.001 < cloud_spacing(p) < 0.01  # 640x480 pixels at 0.5-2 m: mm apart
