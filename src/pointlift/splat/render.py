"""Headless moderngl (EGL) renderer of splatted clouds and textured meshes.

One ``Renderer`` owns one standalone EGL context (Mesa llvmpipe on a CPU box,
the NVIDIA driver on a GPU box: the same code) and renders into an offscreen
framebuffer, depth tested, multisampling off (so the output is deterministic):

- ``render_cloud`` draws every point as one instanced patch (``patch_grid``) with
  ``shaders/splat.vert`` + ``splat.frag``, the exact GLSL the web viewer
  compiles (contract 1, ``SplatParams``), the size law scaled by the cloud's
  ``density_scale`` (contract 3: its point spacing over ``params.spacing``;
  the spacing is measured once per positions array; each point's curvature,
  which bends its splat, once per cloud upload);
- ``render_mesh`` draws the dense "target": texture x base colour x vertex
  colour, alpha-tested cards discarded below their cutoff, back faces kept
  (clothes are thin), lit by the same ``lighting.glsl``.

Both return a ``Frame`` whose row 0 is the top of the image. GPU buffers and
textures are cached per object (keyed by the identity of the cloud / part and
of its arrays), so rendering the same subject from many cameras uploads it
once; after editing arrays *in place*, call ``forget(obj)``.

``get_renderer()`` gives the process's shared renderer (one context per
process); ``Renderer()`` makes a private one. ``release()`` frees everything.
GL calls go to whichever context is current, so several renderers can live in
one process: each binds its own context around everything it does.
"""

from __future__ import annotations

import contextlib
import weakref
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike

from ..errors import PointliftError
from ..shaders import shader_source
from .curvature import point_curvature
from .params import SplatParams
from .spacing import cloud_spacing, density_scale

if TYPE_CHECKING:
    import moderngl

    from ..assets.types import Mesh, MeshPart, PointCloud
    from ..data.cameras import Camera


def patch_grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A splat's patch: (n * n, 3) float32 corners in [-1, 1]^2 (row-major, x fastest; z = 0) and
    (2 (n - 1)^2, 3) uint32 triangles, two per cell, counter-clockwise seen from the normal."""
    u = np.linspace(-1.0, 1.0, n)
    corners = np.stack([*np.meshgrid(u, u), np.zeros((n, n))], axis=-1).reshape(-1, 3).astype("f4")
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).reshape(-1)  # each cell's lower-left corner
    triangles = np.stack([a, a + 1, a + n, a + n, a + 1, a + n + 1], axis=1).reshape(-1, 3).astype("u4")
    return corners, triangles


@dataclass
class Frame:
    """One rendered image, row 0 = top; alpha is 0 where nothing was drawn, 1 on a mesh and
    the splat code (1 at the point down to ``CODE_EDGE`` at its edge, > 0.5) on a splat.

    ``data`` is the framebuffer as read back: (H, W, 4) uint8 for an 8-bit
    renderer, float32 in [0, 1] for a float one.
    """

    data: np.ndarray

    @property
    def rgba(self) -> np.ndarray:
        """(H, W, 4) float32 in [0, 1]."""
        if self.data.dtype == np.uint8:
            return self.data.astype(np.float32) / 255.0
        return self.data

    @property
    def rgb(self) -> np.ndarray:
        """(H, W, 3) float32 in [0, 1]; ``params.background`` where nothing was drawn."""
        return self.rgba[..., :3]

    @property
    def mask(self) -> np.ndarray:
        """(H, W) bool: pixels covered by a splat or a mesh fragment."""
        alpha = self.data[..., 3]
        return alpha > (127 if alpha.dtype == np.uint8 else 0.5)

    def rgb8(self) -> np.ndarray:
        """(H, W, 3) uint8 (exactly the framebuffer's bytes for an 8-bit renderer)."""
        if self.data.dtype == np.uint8:
            return np.ascontiguousarray(self.data[..., :3])
        return np.clip(np.rint(self.data[..., :3] * 255.0), 0, 255).astype(np.uint8)

    def rgba8(self) -> np.ndarray:
        """(H, W, 4) uint8: the colour and the alpha (for a splat render: the splat code)."""
        if self.data.dtype == np.uint8:
            return np.ascontiguousarray(self.data)
        return np.clip(np.rint(self.data * 255.0), 0, 255).astype(np.uint8)

    def mask8(self) -> np.ndarray:
        """(H, W) uint8: 255 where covered, 0 elsewhere (the dataset's mask PNG)."""
        return np.where(self.mask, 255, 0).astype(np.uint8)

    @property
    def width(self) -> int:
        return self.data.shape[1]

    @property
    def height(self) -> int:
        return self.data.shape[0]


def _mat(m: ArrayLike) -> bytes:
    """A numpy row-major 4x4 as the column-major float32 bytes GL expects."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float64).T, dtype="f4").tobytes()


def _set(prog: moderngl.Program, name: str, value: object) -> None:
    """Set a uniform if the compiler kept it (unused uniforms are optimised away)."""
    if name in prog:
        cast("moderngl.Uniform", prog[name]).value = value  # every name set here is a uniform


def _load_triton_first() -> None:
    """Import triton (torch's compiler, when installed) before Mesa creates a context.

    Mesa's llvmpipe and triton each bring their own LLVM; importing triton *after*
    llvmpipe has initialised crashes the process (seen with torch 2.15 + Mesa 22),
    and torch pulls triton in lazily (e.g. through anny/roma). Loaded first, both work.
    """
    import importlib.util

    if importlib.util.find_spec("triton") is not None:
        import triton  # noqa: F401


class Renderer:
    """Offscreen splat and mesh renderer on one headless EGL context.

    ``precision`` is ``"u8"`` (RGBA8 colour buffer, what the dataset PNGs hold)
    or ``"f32"`` (RGBA32F, for fitting and parity tests that want unquantised
    colours). The framebuffer follows each camera's ``width`` x ``height``.
    """

    def __init__(self, precision: str = "u8") -> None:
        import moderngl

        _load_triton_first()
        if precision not in ("u8", "f32"):
            raise ValueError(f"precision must be 'u8' or 'f32', got {precision!r}")
        self._gl = moderngl
        self.precision = precision
        try:
            # moderngl-stubs types each **settings value as a dict; backend is a string
            self.ctx = moderngl.create_standalone_context(backend="egl")  # type: ignore[arg-type]
        except Exception as exc:
            reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise PointliftError(
                f"cannot create a headless OpenGL (EGL) context ({reason}); install libegl1 "
                "libgl1-mesa-dri libegl-mesa0 libgbm1 (make setup-system) or a GPU driver"
            ) from None
        self.splat_program = self.ctx.program(
            vertex_shader=shader_source("splat.vert"), fragment_shader=shader_source("splat.frag")
        )
        self.mesh_program = self.ctx.program(
            vertex_shader=shader_source("mesh.vert"), fragment_shader=shader_source("mesh.frag")
        )
        self._patches: dict[int, tuple[moderngl.Buffer, moderngl.Buffer]] = {}  # n -> patch_grid(n) corners, triangles
        self._white = self.ctx.texture((1, 1), 4, b"\xff\xff\xff\xff")
        self._fbo: moderngl.Framebuffer | None = None
        self._fbo_size: tuple[int, int] | None = None  # set together with _fbo
        self._cache: dict[int, tuple] = {}  # id(obj) -> (arrays it was built from, GL objects)
        self._textures: dict[int, tuple] = {}  # id(texture array) -> (weak ref to it, texture)
        self._spacings: dict[int, tuple] = {}  # id(positions array) -> (weak ref to it, cloud_spacing)
        self._trash: list = []  # GL objects of dead clouds / parts, freed when bound
        self._bound_now = False
        self._released = False

    # --- info ---------------------------------------------------------------
    @property
    def gl_renderer(self) -> str:
        """The GL_RENDERER string (``llvmpipe ...`` on a CPU, the GPU's name otherwise)."""
        with self._bound():
            return self.ctx.info["GL_RENDERER"]

    # --- public API -----------------------------------------------------------
    def render_cloud(
        self, cloud: PointCloud, camera: Camera, params: SplatParams | None = None, density: float | None = None
    ) -> Frame:
        """Splat ``cloud`` (a ``PointCloud``) as seen by ``camera`` (a ``Camera``).

        ``density`` multiplies the law's size; by default it is
        ``density_scale(params, spacing of the cloud)``."""
        params = params or SplatParams()
        if density is None:
            density = self.density(cloud, params)
        with self._bound():
            self._begin(camera, params)
            if len(cloud):
                prog = self.splat_program
                self._set_camera(prog, camera)
                _set(prog, "u_law", 0 if params.law == "inverse" else 1)
                _set(prog, "u_lam", float(params.lam))
                _set(prog, "u_clamp", (float(params.a), float(params.b)))
                _set(prog, "u_poly", (float(params.c), float(params.d), float(params.e)))
                _set(prog, "u_scale", float(params.scale))
                _set(prog, "u_density", float(density))
                _set(prog, "u_orient", 0 if params.orient == "normal" else 1)
                _set(prog, "u_bend", 1.0 if params.bend else 0.0)
                _set(prog, "u_dome", float(params.dome))
                _set(prog, "u_shape", 0 if params.shape == "square" else 1)
                self._set_lighting(prog, params)
                # flat or bent, the same patch: on flat ground a bent splat draws the same bytes (the viewer
                # draws flat ones as the plain 2 x 2 square, which differs only where depths tie)
                self._cloud_vao(cloud, params.patch).render(self._gl.TRIANGLES, instances=len(cloud))
            return self._finish()

    def render_mesh(self, mesh: Mesh, camera: Camera, params: SplatParams | None = None) -> Frame:
        """Render ``mesh`` (a ``Mesh``) textured and two-sided; lighting and background
        come from ``params`` (the same light as the splats)."""
        params = params or SplatParams()
        with self._bound():
            self._begin(camera, params)
            prog = self.mesh_program
            self._set_camera(prog, camera)
            self._set_lighting(prog, params)
            for part in mesh.parts:
                if len(part.faces) == 0:
                    continue
                vao, texture = self._part_vao(part)
                (texture or self._white).use(location=0)
                _set(prog, "u_texture", 0)
                _set(prog, "u_hasTexture", 1 if texture is not None else 0)
                base = [float(x) for x in np.asarray(part.base_color, np.float64).reshape(-1)[:4]]
                _set(prog, "u_baseColor", tuple(base + [1.0] * (4 - len(base))))
                cutoff = -1.0 if part.alpha_cutoff is None else float(part.alpha_cutoff)
                _set(prog, "u_alphaCutoff", cutoff)
                vao.render(self._gl.TRIANGLES)
            return self._finish()

    def density(self, cloud: PointCloud, params: SplatParams) -> float:
        """The density scale ``render_cloud`` draws ``cloud`` at by default (1 with the scaling off)."""
        return density_scale(params, self.spacing(cloud)) if params.spacing > 0 else 1.0

    def spacing(self, cloud: PointCloud) -> float:
        """``cloud_spacing`` of the cloud's positions, measured once per positions array."""
        positions = cloud.positions
        hit = self._spacings.get(id(positions))
        if hit is not None and hit[0]() is positions:
            return hit[1]
        value = cloud_spacing(positions)
        key = id(positions)
        try:
            self._spacings[key] = (weakref.ref(positions), value)
            weakref.finalize(positions, self._spacings.pop, key, None)
        except TypeError:  # not weak-referenceable: measure every time
            pass
        return value

    def forget(self, obj: PointCloud | Mesh | MeshPart) -> None:
        """Drop the cached GPU copy of a cloud, mesh or part, textures included
        (after editing its arrays in place)."""
        with self._bound():
            for o in getattr(obj, "parts", [obj]):
                self._drop(id(o))
                self._spacings.pop(id(getattr(o, "positions", None)), None)
                if getattr(o, "texture", None) is not None:
                    self._drop_texture(id(o.texture))

    def release(self) -> None:
        """Free every GL object and the context itself."""
        if self._released:
            return
        with self._bound():
            for key in list(self._cache):
                self._drop(key)
            for key in list(self._textures):
                self._drop_texture(key)
            for buffers in self._patches.values():
                for buf in buffers:
                    buf.release()
            self._patches.clear()
            if self._fbo is not None:
                for att in (*self._fbo.color_attachments, self._fbo.depth_attachment):
                    att.release()
                self._fbo.release()
                self._fbo = None
        self.ctx.release()
        self._released = True
        global _SHARED
        if _SHARED is self:
            _SHARED = None

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    # --- frame ------------------------------------------------------------------
    @contextmanager
    def _bound(self) -> Iterator[None]:
        """Make this renderer's context current for the block: creating any context makes
        that one current, and GL names (buffers, programs) mean something else there.
        GL objects of dead clouds and parts are freed here too. Nested blocks keep the
        outer binding (moderngl's exit unbinds the context, it does not restore one)."""
        if self._released:
            raise RuntimeError("this renderer was released")
        if self._bound_now:
            yield
            return
        with self.ctx:
            self._bound_now = True
            try:
                self._empty_trash()
                yield
                self._empty_trash()
            finally:
                self._bound_now = False

    def _empty_trash(self) -> None:
        while self._trash:
            self._trash.pop().release()

    def _begin(self, camera: Camera, params: SplatParams) -> None:
        size = (int(camera.width), int(camera.height))
        if self._fbo_size != size:
            if self._fbo is not None:
                for att in (*self._fbo.color_attachments, self._fbo.depth_attachment):
                    att.release()
                self._fbo.release()
            dtype = "f1" if self.precision == "u8" else "f4"
            color = self.ctx.renderbuffer(size, components=4, dtype=dtype)
            depth = self.ctx.depth_renderbuffer(size)
            self._fbo = self.ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
            self._fbo_size = size
        assert self._fbo is not None  # made above for this size or an earlier call
        self._fbo.use()
        self.ctx.viewport = (0, 0, *size)
        self.ctx.enable(self._gl.DEPTH_TEST)
        self.ctx.disable(self._gl.CULL_FACE | self._gl.BLEND)  # splats cull themselves; meshes are two-sided
        self.ctx.depth_func = "<"
        r, g, b = (float(x) for x in params.background)
        self._fbo.clear(r, g, b, 0.0, depth=1.0)

    def _finish(self) -> Frame:
        assert self._fbo is not None and self._fbo_size is not None  # _begin made them
        w, h = self._fbo_size
        data: np.ndarray
        if self.precision == "u8":
            data = np.frombuffer(self._fbo.read(components=4, dtype="f1"), dtype=np.uint8)
        else:
            data = np.frombuffer(self._fbo.read(components=4, dtype="f4"), dtype=np.float32)
        return Frame(np.ascontiguousarray(data.reshape(h, w, 4)[::-1]))  # GL reads bottom-up

    def _set_camera(self, prog: moderngl.Program, camera: Camera) -> None:
        for name, m in (("modelMatrix", np.eye(4)), ("viewMatrix", camera.view), ("projectionMatrix", camera.proj)):
            if name in prog:
                cast("moderngl.Uniform", prog[name]).write(_mat(m))  # matrix uniforms
        _set(prog, "cameraPosition", tuple(float(x) for x in camera.eye))

    @staticmethod
    def _set_lighting(prog: moderngl.Program, params: SplatParams) -> None:
        _set(prog, "u_lighting", 1 if params.lighting else 0)
        _set(prog, "u_lightDir", tuple(float(x) for x in params.light_dir))
        _set(prog, "u_phong", (float(params.ambient), float(params.specular), float(params.shininess)))

    # --- cached GPU objects -----------------------------------------------------
    def _lookup(self, obj, arrays):
        hit = self._cache.get(id(obj))
        if hit is not None and len(hit[0]) == len(arrays) and all(a is b for a, b in zip(hit[0], arrays)):
            return hit[1]
        self._drop(id(obj))
        return None

    def _store(self, obj, arrays, gl_objects):
        key = id(obj)
        self._cache[key] = (arrays, gl_objects)
        with contextlib.suppress(TypeError):  # forget the GPU copy when the object dies (its id may be reused)
            weakref.finalize(obj, self._drop, key)
        return gl_objects

    def _drop(self, key: int) -> None:
        # no GL call here: finalizers run at any time, in any thread, under any context
        hit = self._cache.pop(key, None)
        if hit is not None and not self._released:
            self._trash.extend(hit[1])

    def _patch(self, side: int) -> tuple[moderngl.Buffer, moderngl.Buffer]:
        if side not in self._patches:
            corners, triangles = patch_grid(side)
            self._patches[side] = (self.ctx.buffer(corners.tobytes()), self.ctx.buffer(triangles.tobytes()))
        return self._patches[side]

    def _cloud_vao(self, cloud: PointCloud, side: int) -> moderngl.VertexArray:
        """The cloud's instance buffer (uploaded once) drawn on patches of ``side`` x ``side``
        vertices: one vertex array per side asked for, each tagged with it (``extra``)."""
        arrays = (cloud.positions, cloud.colors, cloud.normals)
        objects = self._lookup(cloud, arrays)
        if objects is None:
            n = len(cloud)
            normals = np.zeros((n, 3), np.float32) if cloud.normals is None else cloud.normals
            columns = (cloud.positions, cloud.colors, normals, point_curvature(cloud.positions, cloud.normals))
            inst = np.concatenate([np.asarray(a, np.float32).reshape(n, -1) for a in columns], axis=1)
            objects = self._store(cloud, arrays, [self.ctx.buffer(np.ascontiguousarray(inst, dtype="f4").tobytes())])
        for vao in objects[1:]:
            if vao.extra == side:
                return vao
        corners, triangles = self._patch(side)
        prog, names = self.splat_program, ("center", "color", "normal", "curvature")
        vao = self.ctx.vertex_array(
            prog,
            [
                (corners, "3f", "position"),
                (objects[0], _layout(prog, names, (3, 3, 3, 1)) + "/i", *_active(prog, names)),
            ],
            index_buffer=triangles,
            index_element_size=4,
        )
        vao.extra = side
        objects.append(vao)
        return vao

    def _part_vao(self, part):
        arrays = (part.positions, part.faces, part.uvs, part.normals, part.colors, part.texture)
        has_texture = part.texture is not None and part.uvs is not None
        hit = self._lookup(part, arrays)
        if hit is not None:  # textures are looked up each time: parts may share one
            return hit[0], self._texture(part.texture) if has_texture else None
        v = len(part.positions)

        def col(a, fill, width):
            return np.full((v, width), fill, np.float32) if a is None else np.asarray(a, np.float32).reshape(v, width)

        data = np.concatenate(
            [col(part.positions, 0, 3), col(part.normals, 0, 3), col(part.uvs, 0, 2), col(part.colors, 1, 3)], axis=1
        )
        vbo = self.ctx.buffer(np.ascontiguousarray(data, dtype="f4").tobytes())
        ibo = self.ctx.buffer(np.ascontiguousarray(part.faces, dtype="u4").tobytes())
        names = ("position", "normal", "uv", "color")
        prog = self.mesh_program
        vao = self.ctx.vertex_array(
            prog,
            [(vbo, _layout(prog, names, (3, 3, 2, 3)), *_active(prog, names))],
            index_buffer=ibo,
            index_element_size=4,
        )
        self._store(part, arrays, (vao, vbo, ibo))
        return vao, self._texture(part.texture) if has_texture else None

    def _texture(self, image: np.ndarray) -> moderngl.Texture:
        """A mipmapped, repeating GL texture of an (H, W, 4) uint8 image, shared by parts."""
        hit = self._textures.get(id(image))
        if hit is not None and hit[0]() is image:
            return hit[1]
        img = np.asarray(image)
        if img.ndim == 2:
            img = img[..., None]
        if img.shape[2] == 3:
            img = np.concatenate([img, np.full(img.shape[:2] + (1,), 255, img.dtype)], axis=2)
        if img.dtype != np.uint8:
            img = np.clip(np.rint(img * 255.0), 0, 255).astype(np.uint8)
        # GL's first row is v = 0, the bottom of the image; our arrays start at the top
        tex = self.ctx.texture((img.shape[1], img.shape[0]), 4, np.ascontiguousarray(img[::-1]).tobytes())
        tex.build_mipmaps()
        tex.filter = (self._gl.LINEAR_MIPMAP_LINEAR, self._gl.LINEAR)
        tex.repeat_x = tex.repeat_y = True
        key = id(image)
        self._drop_texture(key)
        try:
            self._textures[key] = (weakref.ref(image), tex)
            weakref.finalize(image, self._drop_texture, key)
        except TypeError:  # not weak-referenceable: keep it alive with the texture
            self._textures[key] = ((lambda: image), tex)
        return tex

    def _drop_texture(self, key: int) -> None:
        hit = self._textures.pop(key, None)
        if hit is not None and not self._released:
            self._trash.append(hit[1])


def _active(prog: moderngl.Program, names: Iterable[str]) -> list[str]:
    return [n for n in names if n in prog]


def _layout(prog: moderngl.Program, names: Sequence[str], widths: Sequence[int] | None = None) -> str:
    """Buffer format for ``names`` (3 floats each unless ``widths``), skipping attributes
    the compiler removed ("3x4" pads over them)."""
    widths = widths or (3,) * len(names)
    return " ".join(f"{w}f" if n in prog else f"{w * 4}x" for n, w in zip(names, widths))


_SHARED: Renderer | None = None


def get_renderer() -> Renderer:
    """The process's shared renderer (created on first use, 8-bit colour)."""
    global _SHARED
    if _SHARED is None:
        _SHARED = Renderer()
    return _SHARED
