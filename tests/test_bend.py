"""Splats bent over their point's curvature (contract 1, ``splat.curvature`` and
``shaders/splat.vert``): the estimator on shapes of known curvature, and bent splats that stay
inside a limb's silhouette where flat squares of the same size reach past it."""

import numpy as np
import pytest

from pointlift.assets.types import PointCloud
from pointlift.data.cameras import Camera, look_at
from pointlift.splat.curvature import point_curvature
from pointlift.splat.params import SplatParams
from pointlift.splat.render import Renderer, patch_grid


def sphere(n, radius, seed=0):
    d = np.random.default_rng(seed).normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return (radius * d).astype(np.float32), d.astype(np.float32)


def test_curvature_of_a_sphere_is_one_over_its_radius():
    for radius in (0.01, 0.05, 0.3):
        p, n = sphere(400, radius)
        assert np.allclose(point_curvature(p, n), 1 / radius, rtol=1e-3)


def test_curvature_of_a_cylinder_is_its_rim_not_its_axis():
    rng = np.random.default_rng(1)
    t, y = rng.uniform(0, 2 * np.pi, 2000), rng.uniform(0, 0.5, 2000)
    n = np.stack([np.cos(t), 0 * t, np.sin(t)], 1)
    k = point_curvature(np.c_[0.04 * n[:, 0], y, 0.04 * n[:, 2]], n)
    assert np.median(k) == pytest.approx(25, rel=0.1)  # the largest over neighbours: 1/R, round the rim
    assert k.max() <= 25 * 1.001


def test_flat_concave_or_normal_less_clouds_are_not_bent():
    rng = np.random.default_rng(2)
    plane = np.c_[rng.uniform(-1, 1, (300, 2)), np.zeros(300)]
    assert not point_curvature(plane, np.tile([0, 0, 1.0], (300, 1))).any()
    p, n = sphere(300, 0.1)
    assert not point_curvature(p, -n).any()  # seen from inside: concave
    assert not point_curvature(p, None).any()
    assert not point_curvature(p[:8], n[:8]).any()  # fewer than 9 points


def test_non_finite_points_get_zero_and_leave_the_others_alone():
    p, n = sphere(300, 0.1)
    p[5] = np.nan
    k = point_curvature(p, n)
    assert k[5] == 0 and np.allclose(np.delete(k, 5), 10, rtol=1e-3)


@pytest.mark.parametrize("side", [2, 3, 4, 8])
def test_patch_grid_tiles_the_square_once(side):
    corners, tris = patch_grid(side)
    assert len(corners) == side * side and len(tris) == 2 * (side - 1) ** 2
    assert corners[:, :2].min() == -1 and corners[:, :2].max() == 1 and not corners[:, 2].any()
    a, b, c = (corners[tris[:, i], :2] for i in range(3))
    area = 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    assert (area > 0).all() and area.sum() == pytest.approx(4.0)  # counter-clockwise, no overlap


@pytest.fixture(scope="module")
def renderer():
    with Renderer() as r:
        yield r


def limb_view(renderer, params):
    """A sphere of 5 cm radius at 1 m drawn with squares three times its radius, and the pixels
    whose ray meets the sphere."""
    p, n = sphere(600, 0.05)
    cam = Camera(look_at((0, 0, 1.0), (0, 0, 0)), 96, 96, 20.0)
    frame = renderer.render_cloud(PointCloud(p, np.ones_like(p), n), cam, params)
    ys, xs = np.mgrid[0:96, 0:96] + 0.5
    r_px = np.hypot(xs - 48, ys - 48) / cam.focal  # tangent of the ray's angle off the axis
    inside = r_px < 0.05 / np.sqrt(1 - 0.05**2)  # the sphere's silhouette seen from 1 m
    return frame.mask, inside


def test_bent_splats_stay_inside_the_silhouette_flat_squares_spill(renderer):
    law = SplatParams(law="inverse", lam=0.15, spacing=0)  # 15 cm edge at 1 m: 1.5 x the sphere's diameter
    flat, inside = limb_view(renderer, SplatParams(**{**law.to_dict(), "bend": False}))
    bent, _ = limb_view(renderer, law)
    assert (flat & ~inside).sum() > 0.5 * inside.sum()  # flat: a square halo around the ball
    assert (bent & ~inside).sum() <= 0.02 * inside.sum()  # bent: the ball (chords of the patch may poke out)
    assert (bent & inside).sum() >= 0.97 * inside.sum()  # and no holes in it


def test_coarser_patches_never_spill_but_cover_less(renderer):
    """A bent splat's corners lie on the sphere, so any patch stays inside the ball's silhouette; a
    coarse one cuts more of the cap off with its chords (2 x 2: the square's 4 corners bent in)."""
    law = SplatParams(law="inverse", lam=0.15, spacing=0)
    cover = {}
    for patch in (2, 3, 4, 8):
        bent, inside = limb_view(renderer, SplatParams(**{**law.to_dict(), "patch": patch}))
        assert (bent & ~inside).sum() <= 0.02 * inside.sum()
        cover[patch] = (bent & inside).sum() / inside.sum()
    assert 0.6 < cover[2] < 0.9 < cover[3] <= cover[4] <= cover[8]


@pytest.mark.parametrize("patch", [2, 3, 4])
def test_a_flat_cloud_draws_the_same_bent_or_not(renderer, patch):
    rng = np.random.default_rng(3)
    p = np.c_[rng.uniform(-0.3, 0.3, (400, 2)), np.zeros(400)].astype(np.float32)
    n = np.tile(np.float32([0.3, 0.2, 0.93]), (400, 1))
    n /= np.linalg.norm(n[0])
    c = rng.uniform(0, 1, (400, 3)).astype(np.float32)
    cam = Camera(look_at((0.2, 0.1, 1.5), (0, 0, 0)), 96, 96)
    a = renderer.render_cloud(PointCloud(p, c, n), cam, SplatParams(patch=patch))
    b = renderer.render_cloud(PointCloud(p, c, n), cam, SplatParams(bend=False, patch=patch))
    assert np.array_equal(a.data, b.data)
