"""Surface sampling: area weighting, exact texture colour, alpha test, normals, skin, seeds."""

import numpy as np
import pytest

from pointlift.assets import (
    Mesh,
    MeshPart,
    PointCloud,
    SkinBinding,
    load_subject,
    sample_surface,
    sample_texture,
    subsample,
)
from pointlift.errors import PointliftError
from test_assets_make import checker_expected, checker_texture, write_obj_quads


def test_area_weighting_two_parts_1_to_3(tmp_path):
    # quad A: 1 x 1 at x 0..1, quad B: 1 x 3 at x 2..3 (separate materials -> parts)
    mesh = load_subject(write_obj_quads(tmp_path, [(0, 0, 1, 1), (2, 0, 1, 3)])).mesh()
    assert len(mesh.parts) == 2
    n = 20_000
    c = sample_surface(mesh, n, seed=5)
    share_b = float((c.positions[:, 0] > 1.5).mean())
    # binomial sd = sqrt(.75 * .25 / n) ~ 0.003; 0.02 is > 6 sd
    assert abs(share_b - 0.75) < 0.02
    # uniform inside a quad too: quarters of B get a quarter each
    b = c.positions[c.positions[:, 0] > 1.5]
    counts = np.histogram(b[:, 1], bins=4, range=(0, 3))[0] / len(b)
    assert np.all(np.abs(counts - 0.25) < 0.03)


def test_checkerboard_colour_exact_at_known_uvs(tmp_path):
    mesh = load_subject(write_obj_quads(tmp_path, [(0, 0, 1, 1)], texture=checker_texture())).mesh()
    c = sample_surface(mesh, 5000, seed=1)
    uv = c.positions[:, :2].astype(np.float64)  # the quad's UV equals its x, y
    exact, colour = checker_expected(uv)
    assert exact.sum() > 2000  # most samples are well inside a cell
    np.testing.assert_array_equal(c.colors[exact], np.repeat(colour[exact, None], 3, 1))
    assert {0.0, 1.0} <= set(np.unique(c.colors[exact]).tolist())
    # near cell borders bilinear blends, so some grey values appear there, never outside [0, 1]
    assert ((c.colors[~exact] > 0) & (c.colors[~exact] < 1)).any()
    assert c.colors.min() >= 0 and c.colors.max() <= 1


def test_sample_texture_conventions():
    tex = np.zeros((2, 2, 4), np.uint8)
    tex[1, 0] = [255, 0, 0, 255]  # bottom-left texel (row 1 = bottom)
    tex[0, 1] = [0, 0, 255, 255]  # top-right
    rgb, _alpha = sample_texture(tex, np.array([[0.25, 0.25], [0.75, 0.75]]))
    np.testing.assert_array_equal(rgb, [[1, 0, 0], [0, 0, 1]])
    # halfway between two texels blends them equally
    rgb, _ = sample_texture(tex, np.array([[0.5, 0.25]]))
    np.testing.assert_allclose(rgb, [[0.5, 0, 0]], atol=1e-6)


def _card(cutoff):
    """A unit quad whose texture is transparent black on the left half, opaque red on the right."""
    tex = np.zeros((16, 16, 4), np.uint8)
    tex[:, 8:] = [255, 0, 0, 255]
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    uv = pos[:, :2].copy()
    return Mesh([MeshPart(pos, np.array([[0, 1, 2], [0, 2, 3]], np.int32), uvs=uv, texture=tex, alpha_cutoff=cutoff)])


def test_alpha_test_rejects_and_refills():
    c = sample_surface(_card(0.5), 3000, seed=2)
    assert len(c) == 3000
    # alpha 0.5 falls on the texel border at u = 0.5; nothing left of it survives
    assert c.positions[:, 0].min() >= 0.5 - 1 / 32
    # premultiplied filtering: surviving colours stay red, not darkened by the black texels
    np.testing.assert_allclose(c.colors, np.tile([1, 0, 0], (3000, 1)), atol=1e-6)
    # without the cutoff half the points land on the black transparent half
    plain = sample_surface(_card(None), 3000, seed=2)
    assert (plain.colors[:, 0] < 0.5).mean() > 0.4


def test_fully_transparent_card_is_an_error():
    mesh = _card(0.5)
    mesh.parts[0].texture[..., 3] = 0
    with pytest.raises(PointliftError, match="transparent"):
        sample_surface(mesh, 100)


def test_normals_face_and_oriented_by_vertex_normals():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    faces = np.array([[0, 2, 1]], np.int32)  # winding gives -Z
    part = MeshPart(pos, faces)
    c = sample_surface(Mesh([part]), 50)
    np.testing.assert_allclose(c.normals, np.tile([0, 0, -1], (50, 1)), atol=1e-6)
    part.normals = np.tile(np.array([[0.2, 0, 1]], np.float32), (3, 1))  # vertex normals say +Z
    c = sample_surface(Mesh([part]), 50)
    np.testing.assert_allclose(c.normals, np.tile([0, 0, 1], (50, 1)), atol=1e-6)


def test_vertex_and_base_colours():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    part = MeshPart(
        pos,
        np.array([[0, 1, 2]], np.int32),
        colors=np.array([[1, 0, 0], [1, 0, 0], [1, 0, 0]], np.float32),
        base_color=np.array([0.5, 1, 1, 1], np.float32),
    )
    c = sample_surface(Mesh([part]), 20)
    np.testing.assert_allclose(c.colors, np.tile([0.5, 0, 0], (20, 1)), atol=1e-6)


def test_deterministic_and_seed_dependent(tmp_path):
    mesh = load_subject(write_obj_quads(tmp_path, [(0, 0, 1, 1), (2, 0, 1, 3)], texture=checker_texture())).mesh()
    a, b = sample_surface(mesh, 4000, seed=9), sample_surface(mesh, 4000, seed=9)
    for x, y in ((a.positions, b.positions), (a.colors, b.colors), (a.normals, b.normals)):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a.positions, sample_surface(mesh, 4000, seed=10).positions)
    # alpha-tested meshes are deterministic too (the redraw loop uses the same generator)
    np.testing.assert_array_equal(
        sample_surface(_card(0.5), 500, 3).positions, sample_surface(_card(0.5), 500, 3).positions
    )


def test_skin_weights_blend_top4_renormalised():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    joints = np.array([[0, 1, 2, 3], [0, 4, 5, 6], [0, 7, 8, 9]], np.uint16)
    weights = np.array([[0.4, 0.3, 0.2, 0.1], [0.4, 0.3, 0.2, 0.1], [0.4, 0.3, 0.2, 0.1]], np.float32)
    part = MeshPart(pos, np.array([[0, 1, 2]], np.int32), skin=SkinBinding(joints, weights, rest_positions=pos))
    c = sample_surface(Mesh([part]), 200, seed=4)
    s = c.skin
    assert s.joints.shape == (200, 4) and s.weights.shape == (200, 4)
    np.testing.assert_allclose(s.weights.sum(1), 1, atol=1e-6)
    # joint 0 is shared by all three corners: merged to 0.4 before renormalising, always kept first
    assert (s.joints[:, 0] == 0).all()
    assert (s.weights[:, 0] >= s.weights[:, 1]).all()
    np.testing.assert_allclose(s.rest_positions, c.positions, atol=1e-6)
    # the blended weights follow the barycentric position: near corner 1, joint 4 leads joint 7
    near1 = c.positions[:, 0] > 0.6
    w4 = np.where(s.joints[near1] == 4, s.weights[near1], 0).sum(1)
    w7 = np.where(s.joints[near1] == 7, s.weights[near1], 0).sum(1)
    assert near1.any() and (w4 > w7).all()


def test_subsample_fraction_n_seed():
    rng = np.random.default_rng(0)
    cloud = PointCloud(
        rng.random((1000, 3)).astype(np.float32),
        rng.random((1000, 3)).astype(np.float32),
        rng.random((1000, 3)).astype(np.float32),
    )
    a = subsample(cloud, fraction=0.1, seed=1)
    assert len(a) == 100
    np.testing.assert_array_equal(a.positions, subsample(cloud, fraction=0.1, seed=1).positions)
    assert not np.array_equal(a.positions, subsample(cloud, fraction=0.1, seed=2).positions)
    b = subsample(cloud, n=250, seed=1)
    assert len(b) == 250 and len({tuple(p) for p in b.positions.tolist()}) == 250
    # points keep their own colour and normal
    idx = [np.nonzero((cloud.positions == p).all(1))[0][0] for p in b.positions[:20]]
    np.testing.assert_array_equal(cloud.colors[idx], b.colors[:20])
    np.testing.assert_array_equal(cloud.normals[idx], b.normals[:20])
    with pytest.raises(PointliftError):
        subsample(cloud, fraction=1.5)


def _stripes(period: int = 2, size: int = 64) -> Mesh:
    """A unit quad (UV = x, y) whose texture is black and white columns ``period`` texels wide each."""
    tex = np.zeros((size, size, 4), np.uint8)
    tex[..., 3] = 255
    tex[:, (np.arange(size) // period) % 2 == 1, :3] = 255
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    return Mesh([MeshPart(pos, np.array([[0, 1, 2], [0, 2, 3]], np.int32), uvs=pos[:, :2].copy(), texture=tex)])


def test_footprint_colours_average_what_point_samples_alias():
    from pointlift.assets.sample import footprint_of, sparse_input

    mesh = _stripes()
    points = sample_surface(mesh, 400, seed=3)
    filtered = sparse_input(mesh, 400, seed=3)  # the rule: each sample over a 5 cm square, 3.2 texels
    assert footprint_of(mesh, 400) == pytest.approx(0.05)
    np.testing.assert_array_equal(filtered.positions, points.positions)  # colours change, never points
    np.testing.assert_array_equal(filtered.normals, points.normals)
    assert points.colors.std() > 0.4  # black or white: the stripes alias into random blocks
    assert filtered.colors.std() < 0.1 and abs(filtered.colors.mean() - 0.5) < 0.05  # the stripes' grey
    same = sparse_input(mesh, 400, seed=3, colors="point")
    np.testing.assert_array_equal(same.colors, points.colors)
    # a prefix's colours as a cloud of 40 points carries them: over larger squares still
    prefix = sparse_input(mesh, 400, seed=3, colors_for=40).colors[:40]
    np.testing.assert_array_equal(
        prefix, sample_surface(mesh, 400, seed=3, footprint=footprint_of(mesh, 40)).colors[:40]
    )


def test_footprint_below_a_texel_is_the_point_sample():
    from pointlift.assets.sample import mip_chain

    mesh = _stripes(period=8)
    fine = sample_surface(mesh, 300, seed=1, footprint=1e-4)  # 0.0064 texels: level 0
    np.testing.assert_array_equal(fine.colors, sample_surface(mesh, 300, seed=1).colors)
    chain = mip_chain(mesh.parts[0].texture)
    assert [c.shape[:2] for c in chain] == [(64 >> k, 64 >> k) for k in range(7)]
    np.testing.assert_allclose(chain[-1][0, 0], [0.5, 0.5, 0.5, 1.0], atol=1e-6)
    assert mip_chain(mesh.parts[0].texture) is chain  # built once per texture


def test_trilinear_levels_blend_between_mips():
    tex = np.random.default_rng(0).integers(0, 256, (6, 10, 4), dtype=np.uint8)
    uv = np.random.default_rng(1).uniform(-1, 2, (50, 2))
    lo, _ = sample_texture(tex, uv, lod=np.full(50, 1.0))
    hi, _ = sample_texture(tex, uv, lod=np.full(50, 2.0))
    mid, _ = sample_texture(tex, uv, lod=np.full(50, 1.25))
    np.testing.assert_allclose(mid, lo + (hi - lo) * 0.25, atol=1e-6)
    zero, _ = sample_texture(tex, uv, lod=np.zeros(50))
    np.testing.assert_array_equal(zero, sample_texture(tex, uv)[0])
    top, _ = sample_texture(tex, uv, lod=np.full(50, 99.0))  # past the chain: its 1 x 1 level
    assert np.ptp(top, axis=0).max() < 1e-6
