"""Dataset manifest (contract 3): the one definition of ``manifest.json``.

A dataset is a folder::

    manifest.json
    input/<id>.png    sparse splat render (RGB and the splat code as alpha, 8-bit); its tEXt
                      chunk DENSITY_KEY is the density scale its splats were drawn at
    target/<id>.png   dense render of the full mesh / cloud, same camera
    mask/<id>.png     8-bit coverage of the target (255 = person)

Paths in the manifest are relative to the folder. ``extrinsics`` is the 4x4
world->camera matrix and ``intrinsics`` the 3x3 pixel K of
``pointlift.data.cameras`` (row-major nested lists).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..atomic import atomic_write
from ..errors import fail

FORMAT_VERSION = 1
DENSITY_KEY = "pointlift.density"
"""An input PNG's text chunk: the splat pass's density scale (``splat.spacing.density_scale``) for its
cloud, what the hole fill's radius needs (``splat.fill.edge_px``); absent in datasets made before it."""


@dataclass
class SubjectRecord:
    name: str  # unique within the dataset
    source: str  # the file or folder it was loaded from (as given)
    kind: str  # mesh | cloud | skinned | sequence
    licence: str  # licence text or SPDX id, "unknown" when not stated
    time: float | None = None  # animation time (s) or frame index of a sequence, when posed
    up: str = ""  # the file's up axis normalisation chose (assets/normalise.py); "" in older manifests
    units: str = ""  # the file's units it chose


@dataclass
class ViewRecord:
    id: str  # file stem of input/target/mask
    subject: str  # SubjectRecord.name
    depth: float  # m
    azimuth: float  # deg
    elevation: float  # deg
    intrinsics: list  # 3x3
    extrinsics: list  # 4x4 world->camera
    input: str  # relative path
    target: str
    mask: str
    # how the input was drawn (data/variation.py); the defaults are those of a plain dataset
    points: int | None = None  # input points of this view; None: the dataset's input_points rule
    normals: str = "true"  # "true" (the asset's) | "estimated" (from the input cloud, as the viewer does)
    noise: float = 0.0  # sensor-noise amplitude; 0 = clean
    lit: bool = False  # lighting on (SplatParams.lighting) in input and target
    # sequences: views of one track are frames of one sequence (an orbit, a walk, a stereo or temporal
    # pair) and share one input draw; "" = a lone view
    track: str = ""
    frame: int = 0  # order within the track
    time: float | None = None  # animation time of this frame when a track steps it (--frame-dt)
    eye: float = 0.0  # offset (m) of the camera along its own x axis: a stereo eye is -b/2 or +b/2


@dataclass
class Manifest:
    splat: dict  # SplatParams.to_dict()
    size: list  # [width, height]
    fov_y_deg: float
    input_points: dict  # {"fraction": f} or {"points": n}
    seed: int
    subjects: list[SubjectRecord] = field(default_factory=list)
    views: list[ViewRecord] = field(default_factory=list)
    format_version: int = FORMAT_VERSION
    generator: str = "pointlift"

    def to_dict(self) -> dict:
        return asdict(self)

    def save(self, folder: str | Path) -> None:
        """Write ``folder/manifest.json`` atomically (write to a temp file, then rename)."""
        atomic_write(Path(folder) / "manifest.json", json.dumps(self.to_dict(), indent=1, sort_keys=True) + "\n")

    @classmethod
    def load(cls, folder: str | Path) -> Manifest:
        path = Path(folder)
        if path.is_dir():
            path = path / "manifest.json"
        if not path.exists():
            raise fail(path, "no manifest.json (not a pointlift dataset)")
        try:
            data = json.loads(path.read_text())
            if data.get("format_version") != FORMAT_VERSION:
                raise ValueError(f"format_version {data.get('format_version')!r}, expected {FORMAT_VERSION}")
            data["subjects"] = [SubjectRecord(**s) for s in data.get("subjects", [])]
            data["views"] = [ViewRecord(**v) for v in data.get("views", [])]
            return cls(**data)
        except (ValueError, TypeError, KeyError) as exc:
            raise fail(path, f"not a valid manifest ({exc})") from None
