"""SplatParams: the one definition of how a point becomes a splat.

Every point is drawn as a square (or disk) of world-space edge length ``size``
metres, centred on the point, facing its normal (facing the camera when the
cloud has no normals), and bent over a sphere of the point's curvature
(``bend``, ``splat.curvature``: flat on flat ground, wrapped around a finger). ``size`` follows a *size law* of ``dist``, the Euclidean
camera-to-point distance in metres (not view depth: the size must not change
when a VR user turns their head):

- ``inverse`` (paper eq. 1):        size = lam / dist
- ``poly``    (paper eqs. 2-3):     dist' = clamp(dist, a, b);
                                    size  = c + d*dist' + e*dist'**2

The same JSON is read by Python (training pairs) and by the web viewer, and
the same GLSL (``shaders/splat.vert``) evaluates it; ``splat_size`` below is
the reference the shader is tested against. Defaults close holes for a
100 k-point body (a 10 % cloud of a 1 M scan) at 1-6 m at 50 deg vertical FOV
with normal-facing squares: `pointlift fit-size` measured 12-16 mm needed on
MakeHuman people, nearly constant in distance (the gap to cover is the point
spacing on the surface), so the law is almost flat: 14.2 mm at 1 m, 15.8 mm at 6 m.

The law is relative to the point spacing it was fitted for (``spacing``, s_ref):
a cloud of spacing s (``splat.spacing.cloud_spacing``) is drawn at size x s / s_ref
(``density_scale``, the shader's ``u_density``), so one law serves 10 k and 1 M
points alike. The default s_ref is the median spacing of 100 k surface samples of
the 16 MakeHuman people in ../shared/data/humans (5.6 mm; 4.2-7.2 mm per person),
the density the default law was fitted and the default model trained on.

The splat pass's alpha is the *splat code* (``shaders/splat.frag`` defines it): 1 at
the point, falling linearly to ``CODE_EDGE`` at the splat's edge (radius r in [0, 1]:
max(|u|, |v|) of the square's corner coordinates, |(u, v)| of a disk), 0 where no splat
is drawn; ``splat_code`` is its reference. A network with four input channels reads it
(``model_meta.LAYOUTS``): where inside its square a pixel lies, and a hole from white cloth.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING

from ..atomic import atomic_write
from ..errors import fail
from ..shaders import shader_constant

if TYPE_CHECKING:
    import numpy as np

CODE_EDGE = shader_constant("splat.frag", "CODE_EDGE")
"""The splat code at a splat's edge (> 0.5: a covered pixel's alpha reads as covered)."""


def splat_code(r: float) -> float:
    """The splat code (alpha) at radius ``r`` in [0, 1] from the splat's centre."""
    return 1.0 - (1.0 - CODE_EDGE) * min(max(r, 0.0), 1.0)


LAWS = ("inverse", "poly")
SHAPES = ("square", "disk")
PATCHES = (2, 8)
"""The smallest and the largest ``patch``."""
DEFAULT_SPACING = 0.0056
"""Median ``cloud_spacing`` (m) of 100 k surface samples of the 16 MakeHuman people
(4.2-7.2 mm per person; bench/density.py re-measures it)."""


@dataclass
class SplatParams:
    """How points are splatted; serialised as JSON (contract 1)."""

    law: str = "poly"
    """Size law: ``inverse`` (size = lam/dist) or ``poly`` (clamped quadratic)."""
    lam: float = 0.015
    """``inverse`` law numerator (metres x metres)."""
    a: float = 0.5
    """``poly``: lower clamp of the distance (m)."""
    b: float = 8.0
    """``poly``: upper clamp of the distance (m)."""
    c: float = 0.014
    """``poly``: constant term (m)."""
    d: float = 0.0003
    """``poly``: linear term (m per m)."""
    e: float = 0.0
    """``poly``: quadratic term (m per m^2)."""
    scale: float = 1.0
    """Global multiplier on the size (the viewer's live point-size control)."""
    shape: str = "square"
    """``square`` or ``disk`` (disk discards fragments outside the circle)."""
    orient: str = "normal"
    """``normal``: face the point normal, back faces culled; ``camera``: billboard."""
    bend: bool = True
    """Bend each normal-facing splat over a sphere of its point's curvature (``splat.curvature``),
    so that it stays inside the silhouette of a limb; off: flat squares."""
    patch: int = 4
    """Vertices per side of a bent splat (``bend``), its cost on a GPU: 4 (18 triangles), 3 (8) or 2
    (the square's own 2, its corners bent in: as cheap as flat). With the default model 3 scores within
    2-4 % of 4, 2 between 4 and flat squares (bench/patch.py). The viewer draws flat splats as the
    plain square."""
    dome: float = 0.5
    """Depth slope of a splat: each fragment lies ``dome`` x its distance from the point further from
    the eye, so overlapping splats of one surface share their pixels by the nearest point (a Voronoi
    cell) rather than by which square is a hair in front; 0: flat squares' depth. 0.5 lowers the raw
    input's L1 by 1-26 % and its 1-SSIM by 2-32 % from 10 k to 300 k points on the test people, and its
    frame-to-frame change on a walking person by a third (bench/dome.py)."""
    lighting: bool = False
    """Blinn-Phong with a directional light (off: colours as stored)."""
    light_dir: list = field(default_factory=lambda: [0.3, 0.8, 0.5])
    """Direction *towards* the light, world space (normalised in the shader)."""
    ambient: float = 0.35
    """Ambient term of the Blinn-Phong model."""
    specular: float = 0.15
    """Specular strength of the Blinn-Phong model."""
    shininess: float = 32.0
    """Blinn-Phong exponent."""
    background: list = field(default_factory=lambda: [1.0, 1.0, 1.0])
    """RGB in [0, 1] behind the person, in training pairs and in the network's input."""
    spacing: float = DEFAULT_SPACING
    """Point spacing (m, ``cloud_spacing``) of the clouds the law was fitted or trained for;
    a cloud of spacing s is drawn at size x s / spacing. 0 disables the density scaling."""

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise ValueError(f"unknown size law {self.law!r} (expected one of {LAWS})")
        if self.shape not in SHAPES:
            raise ValueError(f"unknown splat shape {self.shape!r} (expected one of {SHAPES})")
        if self.orient not in ("normal", "camera"):
            raise ValueError(f"unknown orient {self.orient!r} (expected normal or camera)")
        for name in ("bend", "lighting"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if not (
            isinstance(self.patch, int) and not isinstance(self.patch, bool) and PATCHES[0] <= self.patch <= PATCHES[1]
        ):
            raise ValueError(f"patch must be a whole number from {PATCHES[0]} to {PATCHES[1]}, got {self.patch!r}")
        if self.law == "poly" and not (0 < self.a <= self.b):
            raise ValueError(f"poly law needs 0 < a <= b, got a={self.a}, b={self.b}")
        if not (isinstance(self.spacing, (int, float)) and math.isfinite(self.spacing) and self.spacing >= 0):
            raise ValueError(f"spacing must be a finite number >= 0 (metres), got {self.spacing!r}")
        if isinstance(self.dome, bool) or not (
            isinstance(self.dome, (int, float)) and math.isfinite(self.dome) and self.dome >= 0
        ):
            raise ValueError(f"dome must be a finite number >= 0, got {self.dome!r}")

    # --- the law -----------------------------------------------------------
    def size(self, dist):
        """World-space splat edge length (m) at camera distance ``dist`` (m)."""
        return splat_size(self, dist)

    # --- JSON ----------------------------------------------------------------
    def to_dict(self) -> dict:
        return asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict) -> SplatParams:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown SplatParams field(s): {', '.join(unknown)}")
        return cls(**data)

    @classmethod
    def load(cls, path: str | Path) -> SplatParams:
        """Read SplatParams from a JSON file, or from an ONNX model's metadata."""
        path = Path(path)
        if not path.exists():
            raise fail(path, "file not found")
        try:
            if path.suffix == ".onnx":
                from ..model_meta import read_metadata

                return cls.from_dict(read_metadata(path)["splat"])
            return cls.from_dict(json.loads(path.read_text()))
        except (ValueError, KeyError, TypeError) as exc:
            raise fail(path, f"not valid SplatParams ({exc})") from None

    def save(self, path: str | Path) -> None:
        atomic_write(path, json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n")


def splat_size(p: SplatParams, dist: float | np.ndarray) -> float | np.ndarray:
    """Reference implementation of the size law (numpy arrays or floats)."""
    import numpy as np

    dist = np.asarray(dist, dtype=np.float64)
    if p.law == "inverse":
        size = p.lam / np.maximum(dist, 1e-6)
    else:
        x = np.clip(dist, p.a, p.b)
        size = p.c + p.d * x + p.e * x * x
    size = size * p.scale
    return float(size) if size.ndim == 0 else size


def pixel_footprint(size_m: float, dist: float, height_px: int, fov_y_deg: float) -> float:
    """Approximate on-screen edge length (px) of a camera-facing splat."""
    focal = 0.5 * height_px / math.tan(math.radians(fov_y_deg) / 2)
    return size_m * focal / dist
