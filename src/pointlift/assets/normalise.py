"""The one place where units and the up axis are normalised (once, on load).

pointlift's world is metres, right-handed, **Y up**, the person facing +Z
(see ``types.py`` and ``data/cameras.py``). Files disagree:
- glTF is Y-up metres by specification, but some writers store Z-up data
  without a fixing node (the anny GLBs in ../shared are Z-up, head at +Z,
  facing -Y); OBJ and PLY have no convention at all (MakeHuman exports Y-up
  metres; scanners often write Z-up millimetres).
- ``up="auto"`` (default) treats a subject as Z-up when its Z extent is the
  largest (within 20 %) and more than 1.5x its Y extent: a standing person is
  far taller than deep. Z-up is turned to Y-up by (x, y, z) -> (x, z, -y), which
  is what Blender's glTF exporter does, so a Z-up body facing -Y ends up facing +Z.
- ``units="auto"`` reads the height (extent along up): above 300 -> millimetres,
  above 30 -> centimetres, else metres.
The decision is taken once per subject (from its rest pose or first frame) and
the same transform is applied to every pose and frame after that.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .types import Mesh, MeshPart, PointCloud

Z_UP_TO_Y_UP = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], np.float64)
UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001}


@dataclass
class Normalisation:
    """p_world = scale * rotation @ p_file."""

    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    scale: float = 1.0
    up: str = "y"       # the file's up axis as detected / given
    units: str = "m"    # the file's units as detected / given

    @property
    def is_identity(self) -> bool:
        return self.scale == 1.0 and np.array_equal(self.rotation, np.eye(3))

    def points(self, p: np.ndarray) -> np.ndarray:
        if self.is_identity:
            return p
        return ((np.asarray(p, np.float64) @ self.rotation.T) * self.scale).astype(np.float32)

    def directions(self, n: np.ndarray | None) -> np.ndarray | None:
        if n is None or self.is_identity:
            return n
        return (np.asarray(n, np.float64) @ self.rotation.T).astype(np.float32)

    def cloud(self, c: PointCloud) -> PointCloud:
        return replace(c, positions=self.points(c.positions), normals=self.directions(c.normals))

    def part(self, p: MeshPart) -> MeshPart:
        return replace(p, positions=self.points(p.positions), normals=self.directions(p.normals))

    def mesh(self, m: Mesh) -> Mesh:
        return Mesh([self.part(p) for p in m.parts], name=m.name)


def normalise_up_axis(positions: np.ndarray, up: str = "auto", units: str = "auto") -> Normalisation:
    """Decide the transform to pointlift's Y-up metres from a subject's points."""
    if up not in ("auto", "y", "z"):
        raise ValueError(f"up must be 'auto', 'y' or 'z', not {up!r}")
    if units not in ("auto", *UNIT_SCALE):
        raise ValueError(f"units must be 'auto', 'm', 'cm' or 'mm', not {units!r}")
    p = np.asarray(positions, np.float64)
    extent = p.max(0) - p.min(0) if len(p) else np.zeros(3)
    if up == "auto":
        up = "z" if extent[2] >= 0.8 * extent.max() and extent[2] > 1.5 * extent[1] else "y"
    rotation = Z_UP_TO_Y_UP if up == "z" else np.eye(3)
    height = extent[2] if up == "z" else extent[1]
    if units == "auto":
        units = "mm" if height > 300 else "cm" if height > 30 else "m"
    return Normalisation(rotation=rotation.copy(), scale=UNIT_SCALE[units], up=up, units=units)
