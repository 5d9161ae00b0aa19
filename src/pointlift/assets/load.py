"""``load_subject(path)``: any human source -> a Subject, normalised to Y-up metres.

A SUBJECT is a file or a folder:
- ``.ply``: a point cloud (kind "cloud") or, with faces, a mesh ("mesh"); a 3D
  Gaussian-splat PLY is a cloud;
- ``.pcd``: a point cloud (PCL's format; depth-sensor frames);
- ``.obj`` (+ .mtl, textures): a mesh;
- ``.glb`` / ``.gltf``: a mesh, or "skinned" when it has skins or animations;
- a folder holding exactly one OBJ/GLB/glTF (or one PLY or PCD): that file;
- a folder of several PLY/PCD files: a "sequence" (volumetric video, natural order;
  ``fps`` from a params.json / <folder>.json sidecar, default 30).
Units, up axis and a sensor capture's floor are normalised once per subject
(``normalise.py``). Clouds and sequence frames without normals get estimated ones
(``normals.py``), in the world frame.
"""

from __future__ import annotations

import json
import os
import re
from collections import OrderedDict
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import fail
from .gltf import ClipRef, GltfAsset, read_gltf, skin_points
from .sample import surface_area
from .normalise import Normalisation, normalise_up_axis
from .normals import with_normals
from .obj import read_obj
from .pcd import read_pcd
from .ply import read_ply
from .sequence import DEFAULT_FPS, FRAME_SUFFIXES, PlySequence
from .types import Mesh, PointCloud

MESH_SUFFIXES = (".obj", ".glb", ".gltf")
FRAME_CACHE = 4
"""Normalised sequence frames a Subject keeps."""
SUFFIXES = (".ply", ".pcd") + MESH_SUFFIXES
_LICENCE_WORDS = re.compile(
    r"\b(CC0(?:[- ]1\.0)?|CC-BY(?:-SA|-NC)*(?:[- ]\d\.\d)?|MIT|Apache(?:-2\.0)?"
    r"|GPL-?\d?|BSD(?:-\d-Clause)?|public domain)",
    re.I,
)


def _sidecar(path: Path) -> dict:
    """Metadata next to a subject: <stem>.json (or, in a subject's folder, params.json)."""
    folder = path if path.is_dir() else path.parent
    meta: dict = {}
    for js in (folder / "params.json", folder / f"{path.stem}.json", path / f"{path.name}.json"):
        if js.is_file() and js != path:
            try:
                data = json.loads(js.read_text())
            except (OSError, ValueError):
                continue
            if isinstance(data, dict):
                meta.update(data)
    return meta


def find_licence(path: Path) -> str:
    """Licence from a sidecar: ``licence``/``license`` in <stem>.json or params.json next to
    the file, else the line naming a licence in a LICENSE*/LICENCE* file there, else the
    licences a README names (in the folder, or one or two levels up on a line that names
    the folder, as ../shared/data/humans/README.md does), else "unknown"."""
    folder = path if path.is_dir() else path.parent
    meta = _sidecar(path)
    for key in ("licence", "license"):
        if isinstance(meta.get(key), str) and meta[key].strip():
            return meta[key].strip()
    for pattern in ("LICENSE*", "LICENCE*", "license*", "licence*"):
        for f in sorted(folder.glob(pattern)):
            try:
                lines = [ln.strip(" #*\t") for ln in f.read_text(errors="replace").splitlines()]
            except OSError:
                continue
            # prefer a line that names a licence over a preamble line
            named = [ln for ln in lines if _LICENCE_WORDS.search(ln)]
            first = (named or [ln for ln in lines if ln] or [""])[0]
            if first:
                return first[:200]
    # a README in the folder, or one up to two levels above that names this folder
    for level, d in enumerate([folder, *list(folder.parents)[:2]]):
        below = folder.relative_to(d).parts[:1] if level else ()
        for f in sorted(d.glob("README*")):
            try:
                text = f.read_text(errors="replace")
            except OSError:
                continue
            for line in text.splitlines():
                if below and f"{below[0]}/" not in line:
                    continue
                found = list(dict.fromkeys(m.group(0) for m in _LICENCE_WORDS.finditer(line)))
                if found:
                    return ", ".join(found)
    return "unknown"


_MAGIC = (
    (b"ply", ".ply"),
    (b"glTF", ".glb"),
    (b"\x89PNG", ".png"),
    (b"\xff\xd8\xff", ".jpg"),
    (b"PK\x03\x04", ".zip"),
    (b"Kaydara FBX", ".fbx"),
)
_KIND_NAMES = {
    ".ply": "a PLY file",
    ".pcd": "a PCD file",
    ".glb": "a GLB file",
    ".gltf": "glTF JSON",
    ".obj": "OBJ text",
    ".png": "a PNG image",
    ".jpg": "a JPEG image",
    ".zip": "a zip archive",
    ".fbx": "an FBX file",
}


def sniff(path: Path) -> str | None:
    """What a file's first bytes say it is (a suffix), or None when they do not say."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(64)
    except OSError:
        return None
    for magic, kind in _MAGIC:
        if head.startswith(magic):
            return kind
    text = head.lstrip()
    if text.startswith(b"{") and b'"' in text:
        return ".gltf"
    # PCD: "# .PCD v0.7 ..." or a first header line (after comments) of VERSION or FIELDS
    first = next((ln.strip() for ln in head.split(b"\n") if ln.strip() and not ln.lstrip().startswith(b"#")), b"")
    if head.startswith(b"# .PCD") or first.startswith((b"VERSION", b"FIELDS")):
        return ".pcd"
    return None


class Subject:
    """A loaded human source. ``kind`` is "mesh", "cloud", "skinned" or "sequence".

    mesh(time, clip)  -> Mesh (posed at ``time`` seconds for skinned; frame at ``time``
                         for sequences of mesh frames) or None for clouds
    cloud(time)       -> PointCloud for clouds and sequences, else None
    frame(i)          -> frame i of a sequence (PointCloud or Mesh)
    pose_points(cloud, time, clip) -> the sampled cloud re-posed (skinned only)
    """

    def __init__(self, path: str | os.PathLike, *, up: str = "auto", units: str = "auto") -> None:
        self.source = str(path)
        path = Path(path)
        self.path = path
        self.name = path.stem if path.is_file() else path.name
        self.kind = ""
        self.duration = 0.0  # seconds (skinned: default clip; sequence: frames/fps)
        self.clips: list[str] = []  # animation clip names (skinned)
        self.frames = 1  # number of frames (sequence)
        self.fps = 0.0
        self._mesh: Mesh | None = None
        self._cloud: PointCloud | None = None
        self._asset: GltfAsset | None = None
        self._sequence: PlySequence | None = None
        self._frames: OrderedDict[int, PointCloud | Mesh] = OrderedDict()  # normalised sequence frames
        self.normalisation = Normalisation()
        self._open(path, up, units)
        self.licence = find_licence(path)

    # -- loading ---------------------------------------------------------------------
    def _open(self, path: Path, up: str, units: str) -> None:
        if not path.exists():
            raise fail(path, "file not found")
        if path.is_dir():
            files = [p for p in path.iterdir() if p.is_file()]
            meshes = sorted(p for p in files if p.suffix.lower() in MESH_SUFFIXES)
            plys = [p for p in files if p.suffix.lower() in FRAME_SUFFIXES]
            if len(meshes) > 1:
                raise fail(path, f"folder holds several meshes ({', '.join(p.name for p in meshes)}): name one")
            if len(meshes) == 1:
                return self._open_file(meshes[0], up, units)
            if len(plys) == 1:
                return self._open_file(plys[0], up, units)
            if len(plys) > 1:
                return self._open_sequence(path, up, units)
            raise fail(path, "folder holds no .ply, .pcd, .obj, .glb or .gltf file")
        return self._open_file(path, up, units)

    def _open_file(self, path: Path, up: str, units: str) -> None:
        suffix = path.suffix.lower()
        if suffix not in SUFFIXES:
            raise fail(
                path,
                f"unknown format {suffix or '(no extension)'!r}: expected .ply, .pcd, .obj, "
                ".glb, .gltf or a folder of PLY/PCD frames",
            )
        actual = sniff(path)
        if actual is not None and actual != suffix and {actual, suffix} != {".glb", ".gltf"}:
            raise fail(path, f"contents are {_KIND_NAMES[actual]}, not what the {suffix} extension claims")
        if suffix in (".ply", ".pcd"):
            item = read_pcd(path) if suffix == ".pcd" else read_ply(path)
            if isinstance(item, Mesh):
                _check_mesh(path, item)
                self.kind = "mesh"
                self.normalisation = normalise_up_axis(item.parts[0].positions, up, units)
                self._mesh = self.normalisation.mesh(item)
            else:
                self.kind = "cloud"
                self.normalisation = normalise_up_axis(item.positions, up, units, item.frame)
                self._cloud = with_normals(self.normalisation.cloud(item))
        elif suffix == ".obj":
            mesh = read_obj(path)
            _check_mesh(path, mesh)
            self.kind = "mesh"
            self.normalisation = normalise_up_axis(_all_positions(mesh), up, units)
            self._mesh = self.normalisation.mesh(mesh)
        else:
            asset = read_gltf(path)
            rest = asset.pose(None)
            _check_mesh(path, rest)
            self.normalisation = normalise_up_axis(_all_positions(rest), up, units)
            if asset.skinned:
                self.kind = "skinned"
                self._asset = asset
                self.clips = [c.name for c in asset.clips]
                self.duration = asset.clips[0].duration if asset.clips else 0.0
            else:
                self.kind = "mesh"
                self._mesh = self.normalisation.mesh(rest)

    def _open_sequence(self, folder: Path, up: str, units: str) -> None:
        seq = PlySequence(folder, fps=_sidecar(folder).get("fps", DEFAULT_FPS))
        first = seq.frame(0)
        pts = first.positions if isinstance(first, PointCloud) else _all_positions(first)
        frame = first.frame if isinstance(first, PointCloud) else ""
        self.normalisation = normalise_up_axis(pts, up, units, frame)
        self.kind = "sequence"
        self._sequence = seq
        self.frames = len(seq)
        self.fps = seq.fps
        self.duration = seq.duration

    # -- access ----------------------------------------------------------------------
    def clip_duration(self, clip: ClipRef = None) -> float:
        if self._asset is None or not self._asset.clips:
            return self.duration
        i = self._asset.clip_index(clip)
        assert i is not None  # None only when there are no clips
        return self._asset.clips[i].duration

    def frame_index(self, time: float | None = None) -> int:
        return self._sequence.index_at(time) if self._sequence else 0

    def frame(self, i: int) -> PointCloud | Mesh:
        """Frame ``i`` (looped) of a sequence, normalised; the one mesh or cloud otherwise."""
        if self._sequence is None:
            one = self._mesh if self._mesh is not None else self._cloud if self._cloud is not None else self.mesh()
            assert one is not None  # not a sequence: a mesh, a cloud or a skinned asset (whose mesh() is posed)
            return one
        i = self._sequence.index_at(frame=i)
        if i in self._frames:  # estimating normals is the costly part: keep the last few frames
            self._frames.move_to_end(i)
            return self._frames[i]
        item = self._sequence.frame(i)
        item = (
            with_normals(self.normalisation.cloud(item))
            if isinstance(item, PointCloud)
            else self.normalisation.mesh(item)
        )
        self._frames[i] = item
        if len(self._frames) > FRAME_CACHE:
            self._frames.popitem(last=False)
        return item

    def mesh(self, time: float | None = None, clip: ClipRef = None) -> Mesh | None:
        """The (posed) mesh; ``time=None`` = the rest pose / first frame. None for clouds."""
        if self._asset is not None:
            return self.normalisation.mesh(self._asset.pose(time, clip))
        if self._sequence is not None:
            item = self.frame(self._sequence.index_at(time))
            return item if isinstance(item, Mesh) else None
        return self._mesh

    def cloud(self, time: float | None = None) -> PointCloud | None:
        """The point cloud (frame at ``time`` for sequences); None for meshes."""
        if self._sequence is not None:
            item = self.frame(self._sequence.index_at(time))
            return item if isinstance(item, PointCloud) else None
        return self._cloud

    def dense_points(self) -> int:
        """Points of the dense source: cloud size (first frame), or the mesh's vertex count."""
        c = self.cloud()
        if c is not None:
            return len(c)
        m = self.mesh()
        return m.vertex_count if m is not None else 0

    def pose_points(self, cloud: PointCloud, time: float | None = None, clip: ClipRef = None) -> PointCloud:
        """Re-pose points sampled from this skinned subject (any time) at ``time``."""
        if self._asset is None:
            return cloud
        if cloud.skin is None or cloud.skin.rest_positions is None:
            raise fail(self.source, "points carry no skin binding (sample them from this subject's mesh)")
        if len(cloud.skin.joints) and int(cloud.skin.joints.max()) >= len(self._asset.bones):
            raise fail(self.source, "points were sampled from another subject (joint index out of range)")
        mats = self._asset.joint_matrices(time, clip)
        pos, nrm = skin_points(mats, cloud.skin, cloud.skin.rest_positions, cloud.skin.rest_normals)
        return replace(
            cloud,
            positions=self.normalisation.points(pos),
            normals=self.normalisation.directions(nrm) if nrm is not None else cloud.normals,
        )

    def __repr__(self) -> str:
        return f"Subject({self.name!r}, kind={self.kind!r}, source={self.source!r})"


def _all_positions(mesh: Mesh) -> np.ndarray:
    return np.concatenate([p.positions for p in mesh.parts]) if mesh.parts else np.zeros((0, 3))


def _check_mesh(path: Path, mesh: Mesh) -> None:
    if mesh.vertex_count == 0:
        raise fail(path, "mesh has no vertices")
    if mesh.face_count == 0:
        raise fail(path, "mesh has no faces")
    if not surface_area(mesh) > 0:
        raise fail(path, "mesh has no surface area (every face is degenerate)")


def load_subject(path: str | os.PathLike, *, up: str = "auto", units: str = "auto") -> Subject:
    """Load any human source (see the module docstring); errors are PointliftErrors."""
    return Subject(path, up=up, units=units)


def pose_points(cloud: PointCloud, subject: Subject, time: float | None = None, clip: ClipRef = None) -> PointCloud:
    """Points sampled from a skinned subject, posed at ``time`` (seconds) of ``clip``."""
    return subject.pose_points(cloud, time, clip)
