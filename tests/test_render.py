"""The headless renderer on real EGL: splat placement and size under both laws,
culling, depth test, shapes, lighting, textured meshes, alpha cards, GLSL dialects."""

import math

import moderngl
import numpy as np
import pytest

from pointlift.assets.types import Mesh, MeshPart, PointCloud
from pointlift.data.cameras import Camera, look_at, ring_camera
from pointlift.shaders import shader_source
from pointlift.splat.params import CODE_EDGE, SplatParams, splat_code
from pointlift.splat.render import Renderer

SIZE = 128


@pytest.fixture(scope="module")
def r8():
    with Renderer() as r:
        yield r


@pytest.fixture(scope="module")
def r32():
    with Renderer(precision="f32") as r:
        yield r


def front_camera(size=SIZE, dist=2.0):
    return Camera(look_at((0, 0, dist), (0, 0, 0)), size, size)


def cloud(points, colors=None, normals=None):
    points = np.asarray(points, np.float32).reshape(-1, 3)
    colors = np.ones_like(points) if colors is None else np.asarray(colors, np.float32).reshape(-1, 3)
    return PointCloud(points, colors, None if normals is None else np.asarray(normals, np.float32).reshape(-1, 3))


def footprint(mask):
    ys, xs = np.nonzero(mask)
    assert len(xs), "nothing drawn"
    return xs.max() - xs.min() + 1, ys.max() - ys.min() + 1, xs.mean() + 0.5, ys.mean() + 0.5


@pytest.mark.parametrize(
    "params",
    [
        SplatParams(law="inverse", lam=0.6, orient="camera"),
        SplatParams(law="poly", a=0.5, b=1.5, c=0.05, d=0.1, e=0.04, orient="camera"),  # dist clamped to 1.5
        SplatParams(law="poly", a=0.5, b=8.0, c=0.02, d=0.05, e=0.01, scale=1.5, orient="camera"),
    ],
    ids=["inverse", "poly-clamped", "poly-scaled"],
)
def test_splat_lands_at_projected_pixel_with_law_size(r8, params):
    cam = front_camera()
    point = np.array([0.12, 0.2, 0.0])  # above-right of centre: row 0 must be the top
    frame = r8.render_cloud(cloud(point), cam, params)
    w, h, cx, cy = footprint(frame.mask)
    u, v, z = cam.project(point[None])[0]
    dist = np.linalg.norm(point - cam.eye)
    want = params.size(dist) * cam.focal / z  # camera-facing: in a plane at view depth z
    assert abs(w - want) <= 1 and abs(h - want) <= 1, (w, h, want)
    assert abs(cx - u) <= 0.5 and abs(cy - v) <= 0.5, ((cx, cy), (u, v))
    assert cy < SIZE / 2 and cx > SIZE / 2
    assert frame.mask.sum() == pytest.approx(want * want, rel=0.25)


def test_law_values_match_reference():
    # the shader's law and the Python reference agree on hand-computed numbers
    assert SplatParams(law="inverse", lam=0.6).size(2.0) == pytest.approx(0.3)
    p = SplatParams(law="poly", a=0.5, b=1.5, c=0.05, d=0.1, e=0.04)
    assert p.size(2.0) == pytest.approx(0.05 + 0.15 + 0.09)
    assert p.size(0.1) == pytest.approx(0.05 + 0.05 + 0.01)


def test_normal_facing_splat_culls_back_faces_and_foreshortens(r8):
    cam = front_camera()
    p = SplatParams(law="inverse", lam=0.5, orient="normal")
    front = r8.render_cloud(cloud([0, 0, 0], normals=[0, 0, 1]), cam, p).mask
    back = r8.render_cloud(cloud([0, 0, 0], normals=[0, 0, -1]), cam, p).mask
    assert front.sum() > 100 and back.sum() == 0
    # the camera-facing mode ignores normals: the back-facing point is drawn
    assert (
        r8.render_cloud(
            cloud([0, 0, 0], normals=[0, 0, -1]), cam, SplatParams(law="inverse", lam=0.5, orient="camera")
        ).mask.sum()
        == front.sum()
    )
    # a normal turned 60 deg about +Y halves the width, keeps the height
    tilt = [math.sin(math.radians(60)), 0, math.cos(math.radians(60))]
    w, h, _, _ = footprint(r8.render_cloud(cloud([0, 0, 0], normals=tilt), cam, p).mask)
    w0, h0, _, _ = footprint(front)
    assert abs(w - w0 / 2) <= 1.5 and abs(h - h0) <= 1


@pytest.mark.parametrize("order", [1, -1])
def test_depth_test_near_point_wins_regardless_of_order(r8, order):
    cam = front_camera()
    # near (red) covers u in [59.6, 86.6], far (blue) u in [55.8, 72.2]: they overlap
    pts = [[0.1, 0, 0.5], [0, 0, -0.5]]
    cols = [[1, 0, 0], [0, 0, 1]]
    params = SplatParams(law="poly", c=0.3, d=0, e=0, orient="camera")  # 0.3 m splats
    c = cloud(pts[::order], cols[::order])
    rgb = r8.render_cloud(c, cam, params).rgb8()
    assert tuple(rgb[64, 66]) == (255, 0, 0)  # the overlap: the near point wins
    assert tuple(rgb[64, 57]) == (0, 0, 255)  # the far splat alone


@pytest.mark.parametrize("dome", [0.25, 1.0])
def test_dome_gives_each_pixel_its_nearest_point(r8, dome):
    """Domed splats of one flat surface share their overlaps as a Voronoi diagram does: each pixel
    shows the nearest of the points whose squares cover it (a brute-force reference). Flat (dome 0),
    whichever square the depth test keeps first covers its neighbours' nearer pixels."""
    cam = front_camera(size=256, dist=1.0)
    rng = np.random.default_rng(3)
    points = np.c_[rng.uniform(-0.15, 0.15, (20, 2)), np.zeros(20)]
    colours = rng.integers(0, 256, (20, 3)) / 255.0
    c = cloud(points, colours, np.tile([0.0, 0.0, 1.0], (20, 1)))
    splat = {"law": "poly", "c": 0.15, "d": 0.0, "e": 0.0, "bend": False}  # 0.15 m squares facing the camera
    domed = r8.render_cloud(c, cam, SplatParams(**splat, dome=dome)).rgb8().astype(int)
    flat = r8.render_cloud(c, cam, SplatParams(**splat, dome=0.0)).rgb8().astype(int)

    uv = cam.project(points)[:, :2]
    half = 0.15 * cam.focal / 1.0 / 2  # px, the plane at view depth 1 m
    ys, xs = np.mgrid[:256, :256] + 0.5
    dx, dy = xs[..., None] - uv[:, 0], ys[..., None] - uv[:, 1]  # (H, W, points)
    cheb = np.maximum(abs(dx), abs(dy))
    dist = np.where(cheb < half, np.hypot(dx, dy), 1e9)  # only the squares that cover the pixel
    first, second = np.sort(dist, axis=-1)[..., :2].transpose(2, 0, 1)
    clear = (first < 1e9) & (second - first > 1.0)  # off the Voronoi edges
    clear &= (abs(cheb - half) > 1.0).all(axis=-1)  # and off every square's rasterised edge
    want = np.rint(colours[np.argmin(dist, axis=-1)] * 255).astype(int)
    assert clear.sum() > 4000
    assert (abs(domed - want).max(axis=-1) <= 1)[clear].mean() > 0.995
    assert (abs(flat - want).max(axis=-1) <= 1)[clear].mean() < 0.5  # the reference tells the two apart


def test_disk_covers_a_quarter_pi_of_the_square(r8):
    cam = front_camera()
    square = SplatParams(law="inverse", lam=2.4, orient="camera")
    edge = square.size(2.0) * cam.focal / 2.0  # ~82 px
    sq = r8.render_cloud(cloud([0, 0, 0]), cam, square).mask.sum()
    disk = r8.render_cloud(
        cloud([0, 0, 0]), cam, SplatParams(law="inverse", lam=2.4, orient="camera", shape="disk")
    ).mask.sum()
    assert sq == pytest.approx(edge**2, rel=0.03)
    assert disk == pytest.approx(math.pi / 4 * edge**2, rel=0.03)


@pytest.mark.parametrize("shape", ["square", "disk"])
def test_alpha_is_the_splat_code_against_its_reference(r32, shape):
    """Alpha = splat_code(radius from the splat's centre): 1 at the point, CODE_EDGE at the edge
    (Chebyshev radius on a square, Euclidean on a disk), 0 where nothing is drawn."""
    cam = front_camera()
    params = SplatParams(law="inverse", lam=2.4, orient="camera", shape=shape)
    alpha = r32.render_cloud(cloud([0, 0, 0]), cam, params).rgba[..., 3]
    half = params.size(2.0) * cam.focal / 2.0 / 2.0  # half the edge, px
    ys, xs = np.mgrid[:SIZE, :SIZE] + 0.5 - SIZE / 2  # pixel centres relative to the splat's centre
    radius = np.maximum(abs(xs), abs(ys)) / half if shape == "square" else np.hypot(xs, ys) / half
    inside, outside = radius < 0.97, radius > 1.03  # off the rasterised edge itself
    want = np.vectorize(splat_code)(radius)
    assert np.abs(alpha[inside] - want[inside]).max() < 2e-3
    assert (alpha[outside] == 0).all()
    assert alpha.max() == pytest.approx(1.0, abs=0.01) and alpha[alpha > 0].min() >= CODE_EDGE - 1e-3
    assert 0.5 < CODE_EDGE < 1  # a covered pixel reads as covered (Frame.mask: alpha > 0.5)


def blinn_phong(albedo, n, v, p: SplatParams):
    """Reference of shaders/lighting.glsl."""
    n, v = n / np.linalg.norm(n), v / np.linalg.norm(v)
    light = np.asarray(p.light_dir, float) / np.linalg.norm(p.light_dir)
    h = (light + v) / np.linalg.norm(light + v)
    diffuse = max(n @ light, 0.0)
    spec = p.specular * max(n @ h, 0.0) ** p.shininess
    return np.asarray(albedo) * (p.ambient + (1 - p.ambient) * diffuse) + spec


def test_lighting_changes_colour_as_blinn_phong(r32):
    cam = front_camera()
    albedo = [0.6, 0.4, 0.2]
    n = np.array([0.0, 0.6, 0.8])
    c = cloud([0, 0, 0], [albedo], [n])
    unlit = SplatParams(law="inverse", lam=0.4)
    lit = SplatParams(law="inverse", lam=0.4, lighting=True, light_dir=[0.2, 0.9, 0.4], specular=0.4, shininess=8)
    got_unlit = r32.render_cloud(c, cam, unlit).rgb[64, 64]
    got_lit = r32.render_cloud(c, cam, lit).rgb[64, 64]
    np.testing.assert_allclose(got_unlit, albedo, atol=1e-6)
    want = blinn_phong(albedo, n, np.array([0, 0, 2.0]), lit)
    np.testing.assert_allclose(got_lit, want, atol=3e-3)
    assert np.abs(got_lit - got_unlit).max() > 0.05


def test_float_renderer_keeps_unquantised_colour(r32, r8):
    cam = front_camera()
    c = cloud([0, 0, 0], [[0.3012, 0.5, 0.71]])
    p = SplatParams(law="inverse", lam=0.4, orient="camera", background=[0.1, 0.2, 0.3])
    f32 = r32.render_cloud(c, cam, p)
    assert f32.rgb[64, 64, 0] == pytest.approx(0.3012, abs=1e-6)
    np.testing.assert_allclose(f32.rgb[0, 0], [0.1, 0.2, 0.3], atol=1e-6)
    assert not f32.mask[0, 0] and f32.mask[64, 64]
    f8 = r8.render_cloud(c, cam, p)
    assert tuple(f8.rgb8()[64, 64]) == (77, 128, 181)
    assert f8.rgb8().dtype == np.uint8 and f8.rgb.dtype == np.float32


# --- meshes ---------------------------------------------------------------------------
QUADRANTS = {"tl": (255, 0, 0), "tr": (0, 255, 0), "bl": (0, 0, 255), "br": (255, 255, 0)}


def quadrant_texture(alpha_tr=255):
    tex = np.zeros((64, 64, 4), np.uint8)
    tex[:32, :32, :3], tex[:32, 32:, :3] = QUADRANTS["tl"], QUADRANTS["tr"]  # row 0 = top
    tex[32:, :32, :3], tex[32:, 32:, :3] = QUADRANTS["bl"], QUADRANTS["br"]
    tex[..., 3] = 255
    tex[:32, 32:, 3] = alpha_tr
    return tex


def quad_part(texture=None, **kw):
    pos = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], np.float32)
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)  # (0, 0) = bottom-left
    return MeshPart(pos, np.array([[0, 1, 2], [0, 2, 3]], np.int32), uvs=uvs, texture=texture, **kw)


def quadrant_pixels(rgb):
    a, b = 64 - 17, 64 + 17  # centres of the quadrants: world (+-0.25, +-0.25) at 2 m
    return {"tl": tuple(rgb[a, a]), "tr": tuple(rgb[a, b]), "bl": tuple(rgb[b, a]), "br": tuple(rgb[b, b])}


def test_textured_quad_shows_texture_the_right_way_up(r8):
    frame = r8.render_mesh(Mesh([quad_part(quadrant_texture())]), front_camera())
    assert quadrant_pixels(frame.rgb8()) == QUADRANTS
    # the quad spans +-0.5 m at 2 m: +-34.3 px around the centre
    w, h, _, _ = footprint(frame.mask)
    assert abs(w - 2 * 0.25 * front_camera().focal) <= 1 and abs(h - w) <= 1


def test_back_faces_are_drawn_mirrored(r8):
    behind = ring_camera((0, 0, 0), 2.0, 180, 0, SIZE, SIZE)
    got = quadrant_pixels(r8.render_mesh(Mesh([quad_part(quadrant_texture())]), behind).rgb8())
    assert got == {"tl": QUADRANTS["tr"], "tr": QUADRANTS["tl"], "bl": QUADRANTS["br"], "br": QUADRANTS["bl"]}


def test_alpha_cutoff_discards_transparent_texels(r8):
    cam = front_camera()
    tex = quadrant_texture(alpha_tr=0)
    card = r8.render_mesh(Mesh([quad_part(tex, alpha_cutoff=0.5)]), cam)
    assert tuple(card.rgb8()[47, 81]) == (255, 255, 255) and not card.mask[47, 81]
    assert tuple(card.rgb8()[47, 47]) == QUADRANTS["tl"] and card.mask[47, 47]
    opaque = r8.render_mesh(Mesh([quad_part(tex)]), cam)  # no cutoff: an opaque part
    assert tuple(opaque.rgb8()[47, 81]) == QUADRANTS["tr"] and opaque.mask[47, 81]


def test_base_colour_and_vertex_colours_multiply(r8):
    cam = front_camera()
    part = quad_part(
        quadrant_texture(),
        base_color=np.array([1, 0.5, 0.5, 1], np.float32),
        colors=np.full((4, 3), [1.0, 1.0, 0.4], np.float32),
    )
    got = quadrant_pixels(r8.render_mesh(Mesh([part]), cam).rgb8())
    assert got["br"] == (255, 128, 0) and got["tl"] == (255, 0, 0)
    assert got["bl"] == (0, 0, 51)  # 255 * 0.5 * 0.4
    plain = MeshPart(part.positions, part.faces, colors=np.full((4, 3), [0.2, 0.4, 0.6], np.float32))
    assert tuple(r8.render_mesh(Mesh([plain]), cam).rgb8()[64, 64]) == (51, 102, 153)


def test_mesh_lighting_uses_face_normals_when_none(r32):
    cam = front_camera()
    lit = SplatParams(lighting=True, light_dir=[0.8, 0.5, 0.3], specular=0.2, shininess=4)
    white = Mesh([MeshPart(quad_part().positions, quad_part().faces)])
    got = r32.render_mesh(white, cam, lit).rgb[64, 64]
    want = blinn_phong([1, 1, 1], np.array([0, 0, 1.0]), np.array([0, 0, 2.0]), lit)
    np.testing.assert_allclose(got, want, atol=3e-3)
    unlit = r32.render_mesh(white, cam).rgb[64, 64]
    np.testing.assert_allclose(unlit, [1, 1, 1], atol=1e-6)
    assert (got < unlit - 0.2).all()


def test_rendering_is_deterministic_and_follows_camera_size(r8):
    rng = np.random.default_rng(0)
    c = cloud(rng.normal(0, 0.2, (2000, 3)), rng.random((2000, 3)), rng.normal(size=(2000, 3)))
    cam = ring_camera((0, 0, 0), 1.5, 30, 10, 96, 64)
    a = r8.render_cloud(c, cam, SplatParams())
    small = r8.render_cloud(c, ring_camera((0, 0, 0), 1.5, 30, 10, 32, 32), SplatParams())
    b = r8.render_cloud(c, cam, SplatParams())
    assert a.rgb8().shape == (64, 96, 3) and small.rgb8().shape == (32, 32, 3)
    assert np.array_equal(a.data, b.data)
    assert 0 < a.mask.sum() < a.mask.size
    # a fresh context draws the same bytes
    with Renderer() as other:
        assert np.array_equal(other.render_cloud(c, cam, SplatParams()).data, a.data)


def test_cache_follows_replaced_arrays(r8):
    cam = front_camera()
    c = cloud([0, 0, 0], [[1, 0, 0]])
    p = SplatParams(law="inverse", lam=0.4, orient="camera")
    assert tuple(r8.render_cloud(c, cam, p).rgb8()[64, 64]) == (255, 0, 0)
    c.colors = np.array([[0, 1, 0]], np.float32)  # a new array: re-uploaded
    assert tuple(r8.render_cloud(c, cam, p).rgb8()[64, 64]) == (0, 255, 0)
    c.colors[:] = [0, 0, 1]  # edited in place: needs forget()
    r8.forget(c)
    assert tuple(r8.render_cloud(c, cam, p).rgb8()[64, 64]) == (0, 0, 255)


def test_empty_cloud_gives_background(r8):
    empty = PointCloud(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32))
    f = r8.render_cloud(empty, front_camera(32), SplatParams(background=[0, 0, 0]))
    assert not f.mask.any() and f.rgb8().max() == 0


@pytest.mark.parametrize("vert,frag", [("splat.vert", "splat.frag"), ("mesh.vert", "mesh.frag")])
def test_shaders_compile_as_glsl_es_300(r8, vert, frag):
    """The web compiles the same bodies with the ES header; desktop GL >= 4.3 accepts ES 3.00."""
    with r8.ctx:  # the renderer binds its context only while it draws
        prog = r8.ctx.program(vertex_shader=shader_source(vert, "es300"), fragment_shader=shader_source(frag, "es300"))
        assert "projectionMatrix" in prog
        prog.release()


def test_es_300_check_is_strict(r8):
    # the check above would catch an implicit int -> float conversion
    bad = "#version 300 es\nprecision highp float;\nout vec4 c;\nvoid main() { float x = 1; c = vec4(x); }\n"
    with r8.ctx, pytest.raises(moderngl.Error):
        r8.ctx.program(vertex_shader=shader_source("splat.vert", "es300"), fragment_shader=bad)


def test_parts_sharing_a_texture_survive_forgetting_one(r8):
    cam = front_camera()
    tex = quadrant_texture()
    left, right = quad_part(tex), quad_part(tex)
    right.positions = right.positions + np.float32([0, 0, -0.01])  # just behind: hidden
    mesh = Mesh([left, right])
    before = r8.render_mesh(mesh, cam).rgb8()
    r8.forget(left)  # drops the shared texture's GPU copy too
    after = r8.render_mesh(Mesh([right]), cam).rgb8()
    assert quadrant_pixels(after) == QUADRANTS and np.array_equal(before, r8.render_mesh(mesh, cam).rgb8())


def test_renderers_in_one_process_do_not_draw_into_each_other():
    """Every new context is made current: a renderer must bind its own before drawing,
    or it draws with its buffer names into the newest (or a released) context."""
    rng = np.random.default_rng(1)
    c = cloud(rng.normal(0, 0.2, (500, 3)), rng.random((500, 3)), rng.normal(size=(500, 3)))
    cam = ring_camera((0, 0, 0), 1.5, 30, 10, 64, 64)
    with Renderer() as first:
        alone = first.render_cloud(c, cam).data
        with Renderer() as second:  # made current on creation
            dead = cloud(rng.normal(0, 0.2, (300, 3)))
            second.render_cloud(dead, ring_camera((0, 0, 0), 1.5, 90, 10, 32, 32))
            other = cloud(rng.normal(0, 0.2, (300, 3)), np.zeros((300, 3)))
            before = second.render_cloud(other, cam).data
            assert np.array_equal(first.render_cloud(c, cam).data, alone)
            del dead  # its GPU copy is freed in second's context only
            assert np.array_equal(first.render_cloud(c, cam).data, alone)
            assert np.array_equal(second.render_cloud(other, cam).data, before)
        assert np.array_equal(first.render_cloud(c, cam).data, alone)  # second released
