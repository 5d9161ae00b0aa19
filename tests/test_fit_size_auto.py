"""Automatic size-law fit on a synthetic sphere, rendered for real (moderngl EGL)."""

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from pointlift.assets.ply import write_ply
from pointlift.assets.types import Mesh, MeshPart, PointCloud
from pointlift.data.cameras import ring_camera
from pointlift.splat.fit import auto_fit, constant_size, coverage_spill
from pointlift.splat.fit_io import read_samples
from pointlift.splat.params import SplatParams
from pointlift.splat.render import get_renderer

RADIUS = 0.3
PX = 64
DEPTHS = (1.0, 2.0, 4.0)
COVERAGE = 0.995


def sphere_cloud(n, seed=0) -> PointCloud:
    """Uniform points on a sphere, outward normals, random colours."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return PointCloud(
        positions=(RADIUS * v).astype(np.float32),
        normals=v.astype(np.float32),
        colors=rng.random((n, 3)).astype(np.float32),
    )


def sphere_mesh() -> Mesh:
    """A UV sphere slightly smaller than the points' sphere (its outline is the target)."""
    lat, lon = np.linspace(0, np.pi, 41), np.linspace(0, 2 * np.pi, 81)
    t, p = np.meshgrid(lat, lon, indexing="ij")
    v = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    idx = np.arange(len(v)).reshape(len(lat), len(lon))
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return Mesh(
        [
            MeshPart(
                positions=(0.995 * RADIUS * v).astype(np.float32),
                faces=faces.astype(np.int32),
                normals=v.astype(np.float32),
            )
        ],
        name="sphere",
    )


def cameras_and_targets(renderer, mesh, views=2):
    cams = {
        d: [ring_camera((0, 0, 0), d, az, 10.0, PX, PX) for az in np.arange(views) * 360 / views + 20] for d in DEPTHS
    }
    targets = {d: [renderer.render_mesh(mesh, c).mask for c in cs] for d, cs in cams.items()}
    return cams, targets


@pytest.fixture(scope="module")
def renderer():
    return get_renderer()


def _mask(renderer):
    return lambda cloud, cam, p: renderer.render_cloud(cloud, cam, p).mask


@pytest.mark.parametrize("orient", ["normal", "camera"])
def test_sphere_sizes_meet_coverage_at_every_depth_and_are_minimal(renderer, orient):
    cloud = sphere_cloud(1500)
    cams, targets = cameras_and_targets(renderer, sphere_mesh())
    params = SplatParams(orient=orient)
    results, law = auto_fit(cloud, targets, cams, _mask(renderer), params=params, coverage=COVERAGE)
    assert [r.depth for r in results] == list(DEPTHS)
    for r in results:
        assert r.reached
        # check independently: render the found size again at every view, as flat squares (the search's)
        flat_params = constant_size(replace(params, bend=False), r.size)
        flat = [
            coverage_spill(renderer.render_cloud(cloud, c, flat_params).mask, t)
            for c, t in zip(cams[r.depth], targets[r.depth])
        ]
        assert min(s[0] for s in flat) >= COVERAGE
        assert r.coverage == pytest.approx(min(s[0] for s in flat))
        assert 0 <= r.spill < 1.0
        # bent round the ball (SplatParams.bend), normal-facing splats spill no more than flat ones
        bent = [
            coverage_spill(renderer.render_cloud(cloud, c, constant_size(params, r.size)).mask, t)
            for c, t in zip(cams[r.depth], targets[r.depth])
        ]
        assert sum(s[1] for s in bent) <= sum(s[1] for s in flat)
        # 1 % smaller no longer covers some view: the bisection found the smallest size
        smaller = constant_size(replace(params, bend=False), r.size / 1.0101)
        assert (
            min(
                coverage_spill(renderer.render_cloud(cloud, c, smaller).mask, t)[0]
                for c, t in zip(cams[r.depth], targets[r.depth])
            )
            < COVERAGE
        )
    # the law is the least-squares curve through the found sizes, clamped to their range
    assert (law.law, law.a, law.b, law.orient) == ("poly", DEPTHS[0], DEPTHS[-1], orient)
    assert np.allclose([r.law_size for r in results], law.size(np.array(DEPTHS)))
    assert max(abs(r.law_size - r.size) / r.size for r in results) < 0.2


def test_denser_cloud_needs_smaller_splats(renderer):
    cams, targets = cameras_and_targets(renderer, sphere_mesh(), views=1)
    sparse, _ = auto_fit(sphere_cloud(1000, seed=1), targets, cams, _mask(renderer), coverage=COVERAGE)
    dense, _ = auto_fit(sphere_cloud(4000, seed=2), targets, cams, _mask(renderer), coverage=COVERAGE)
    ratios = [d.size / s.size for d, s in zip(dense, sparse)]
    # spacing ~ 1/sqrt(N): four times the points, about half the size
    assert all(0.3 < r < 0.8 for r in ratios), ratios


def test_fitted_law_records_the_clouds_spacing_and_carries_to_other_densities(renderer):
    from pointlift.splat.spacing import cloud_spacing

    cams, targets = cameras_and_targets(renderer, sphere_mesh(), views=1)
    sparse = sphere_cloud(1000, seed=5)
    _, law = auto_fit(sparse, targets, cams, _mask(renderer), coverage=COVERAGE)
    assert law.spacing == cloud_spacing(sparse.positions) > 0
    # the same law on four times the points draws about half the size and still covers
    dense = sphere_cloud(4000, seed=6)
    for d in DEPTHS:
        cov = [coverage_spill(renderer.render_cloud(dense, c, law).mask, t)[0] for c, t in zip(cams[d], targets[d])]
        assert min(cov) >= 0.97, (d, cov)  # the acceptance bar; 64² px leaves few pixels at 4 m
    without = replace(law, spacing=0.0)  # density scaling off: the sparse cloud's sizes, far too large
    spill = [  # flat squares: bent ones wrap the ball at any size
        coverage_spill(renderer.render_cloud(dense, c, replace(m, bend=False)).mask, t)[1]
        for m in (law, without)
        for c, t in zip(cams[2.0], targets[2.0])
    ]
    assert spill[1] > 1.5 * spill[0]
    # density scaling off from the start: absolute sizes, no spacing recorded
    _, absolute = auto_fit(sparse, targets, cams, _mask(renderer), params=SplatParams(spacing=0.0), coverage=COVERAGE)
    assert absolute.spacing == 0.0 and absolute.c == pytest.approx(law.c)


def test_envelope_lifts_the_law_above_every_found_size(renderer):
    cams, targets = cameras_and_targets(renderer, sphere_mesh(), views=1)
    cloud = sphere_cloud(1000, seed=4)
    plain, law = auto_fit(cloud, targets, cams, _mask(renderer), coverage=COVERAGE)
    lifted, high = auto_fit(cloud, targets, cams, _mask(renderer), coverage=COVERAGE, envelope=True)
    assert [r.size for r in lifted] == [r.size for r in plain]
    assert (high.d, high.e) == (law.d, law.e) and high.c >= law.c
    assert all(r.law_size >= r.size - 1e-12 for r in lifted)
    assert any(abs(r.law_size - r.size) < 1e-12 for r in lifted)  # touches the highest one


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "pointlift.cli", "fit-size", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_cli_automatic_fit_on_a_sphere_cloud(tmp_path):
    dense = sphere_cloud(12000, seed=3)
    write_ply(dense, tmp_path / "sphere.ply")
    target = tmp_path / "target.json"
    SplatParams(c=0.035, d=0.0, e=0.0, orient="camera").save(target)  # hole-free for the full cloud
    res = _cli(
        tmp_path / "sphere.ply",
        "--fraction",
        "0.1",
        "--depths",
        "1,2,4",
        "--size",
        PX,
        "--views",
        2,
        "--target-splat",
        target,
        "--out",
        tmp_path / "p.json",
        "--plot",
        tmp_path / "p.png",
        "--write-samples",
        tmp_path / "s.csv",
    )
    assert res.returncode == 0, res.stderr
    assert "1200 of the cloud's 12000 points" in res.stdout
    table = [line for line in res.stdout.splitlines() if line.strip()[:4] in ("1.00", "2.00", "4.00")]
    assert len(table) == 3
    assert all(float(line.split()[3]) >= 100 * COVERAGE for line in table)  # coverage column
    p = SplatParams.load(tmp_path / "p.json")
    assert (p.law, p.a, p.b) == ("poly", 1.0, 4.0)
    samples = read_samples(tmp_path / "s.csv")
    assert np.allclose(samples[:, 0], DEPTHS) and np.all(samples[:, 1] > 0)
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_automatic_fit_rejects_fraction_for_a_mesh(tmp_path):
    mesh = sphere_mesh().parts[0]
    lines = [f"v {x} {y} {z}" for x, y, z in mesh.positions] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    (tmp_path / "sphere.obj").write_text("\n".join(lines) + "\n")
    res = _cli(tmp_path / "sphere.obj", "--fraction", "0.1", "--out", tmp_path / "p.json")
    assert res.returncode == 2 and "--fraction needs a cloud" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (tmp_path / "p.json").exists()


def test_facing_mesh_leaves_out_back_faces(renderer):
    from pointlift.splat.fit import FacingMesh

    # a 0.5 m square facing +Z, and a card with a transparent half (alpha-tested)
    quad = np.array([[-0.25, -0.25, 0], [0.25, -0.25, 0], [0.25, 0.25, 0], [-0.25, 0.25, 0]], np.float32)
    faces = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    tex = np.full((4, 4, 4), 255, np.uint8)
    tex[:, :2, 3] = 0  # left half transparent
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    card = MeshPart(
        positions=quad + [0.6, 0, 0],
        faces=faces,
        uvs=uvs,
        texture=tex,
        alpha_cutoff=0.5,
        normals=np.tile([0, 0, 1], (4, 1)).astype(np.float32),
    )
    mesh = Mesh([MeshPart(positions=quad, faces=faces), card])
    facing = FacingMesh(mesh)
    front_cam = ring_camera((0.3, 0, 0), 2.0, 0.0, 0.0, PX, PX)
    back_cam = ring_camera((0.3, 0, 0), 2.0, 180.0, 0.0, PX, PX)
    outline, front = facing.masks(renderer, front_cam)
    assert outline.sum() > 100 and np.array_equal(outline, front)
    assert np.array_equal(outline, renderer.render_mesh(mesh, front_cam).mask)  # same cut-outs as the target
    outline_b, front_b = facing.masks(renderer, back_cam)
    assert outline_b.sum() == outline.sum() and front_b.sum() == 0
