"""PCD point clouds (the Point Cloud Library's format, what depth sensors and ROS write): read and write.

Reading follows PCL's rules:
- header lines ``VERSION`` (0.6/0.7, or none), ``FIELDS``, ``SIZE``, ``TYPE`` (F, I, U),
  ``COUNT`` (default 1 each), ``WIDTH``, ``HEIGHT`` (default 1), ``VIEWPOINT`` (tx ty tz qw qx
  qy qz), ``POINTS`` (default WIDTH x HEIGHT, and must equal it), then ``DATA ascii | binary |
  binary_compressed``; ``#`` lines are comments.
- ``binary``: little-endian rows of the fields; ``binary_compressed``: uint32 compressed size,
  uint32 uncompressed size, then LZF of the fields stored field-major (all x, then all y, ...).
- Kept: ``x y z``; ``normal_x normal_y normal_z`` (dropped, i.e. None, when any kept point's
  normal is not finite: PCL writes NaN normals where it could not estimate one); colour from
  ``rgb`` or ``rgba``: a 32-bit value 0xAARRGGBB (alpha ignored) stored as uint32/int32 or as
  the bits of a float32. In ascii bodies a colour written as an integer >= 1 is that uint32 (as
  PCL writes it), any other number is a float32 whose bits are the colour. The fields used must
  have COUNT 1; other fields (COUNT > 1 included) are skipped.
- Points with a non-finite x, y or z (as float32) are dropped (the NaN holes of an organised cloud).
- ``frame`` is "optical" (a depth camera's frame: x right, y down, z forward) for an organised
  cloud (HEIGHT > 1) or when a comment line says "optical"; ``viewpoint`` is the VIEWPOINT
  translation when it is not 0 0 0, or of an organised cloud (where 0 0 0 is the sensor).
Every problem with the file is a PointliftError naming the file; sizes are checked against the
bytes present before anything is allocated.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import fail, read_bytes
from .normalise import SENSOR_FRAME
from ..atomic import atomic_write
from .ply import _ascii_body
from .types import PointCloud

DATA_KINDS = ("ascii", "binary", "binary_compressed")
_SIZES = {"F": (4, 8), "I": (1, 2, 4, 8), "U": (1, 2, 4, 8)}
F32_MAX = float(np.finfo(np.float32).max)
_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA")
_COLOR_FIELDS = ("rgb", "rgba")
_NORMAL_FIELDS = ("normal_x", "normal_y", "normal_z")
_MAX_HEADER = 1 << 16
# an LZF back-reference of 3 bytes expands to at most 264: no valid stream grows more than this
LZF_MAX_RATIO = 88


@dataclass
class PcdHeader:
    fields: list[str]
    sizes: list[int]
    types: list[str]
    counts: list[int]
    width: int
    height: int
    points: int
    viewpoint: tuple[float, ...]
    data: str
    comments: list[str]
    body_start: int
    path: Path | str = ""

    def dtype(self) -> np.dtype:
        """One point's row (fields renamed by position: PCL pads with repeated ``_`` fields)."""
        return np.dtype(
            [
                (f"f{i}", _np_type(t, s), (c,) if c > 1 else ())
                for i, (t, s, c) in enumerate(zip(self.types, self.sizes, self.counts))
            ]
        )


def _np_type(t: str, size: int) -> str:
    return f"<{'f' if t == 'F' else 'i' if t == 'I' else 'u'}{size}"


def parse_header(path: Path | str, data: bytes) -> PcdHeader:
    """The header of a PCD file's bytes, checked; body_start is the offset after the DATA line."""
    values: dict[str, list[str]] = {}
    comments: list[str] = []
    pos, lineno = 0, 0
    while True:
        if pos >= len(data):
            raise fail(path, "PCD header has no DATA line")
        end = data.find(b"\n", pos, pos + _MAX_HEADER)
        if end < 0:
            if len(data) - pos >= _MAX_HEADER:
                raise fail(path, "PCD header line too long")
            end = len(data)  # the last line, without a newline
        raw, pos, lineno = data[pos:end], end + 1, lineno + 1
        try:
            line = raw.decode("ascii").strip()
        except UnicodeDecodeError:
            raise fail(path, f"PCD header line {lineno} is not ASCII text") from None
        if not line:
            continue
        if line.startswith("#"):
            comments.append(line[1:].strip())
            continue
        key, *words = line.split()
        if key.upper() not in _KEYS:
            raise fail(path, f"bad PCD header line {lineno}: {line[:60]!r}")
        key = key.upper()
        if key in values:
            raise fail(path, f"PCD header repeats {key} (line {lineno})")
        values[key] = words
        if key == "DATA":
            break

    def ints(key: str, default: list[int] | None = None) -> list[int]:
        if key not in values:
            if default is None:
                raise fail(path, f"PCD header has no {key} line")
            return default
        try:
            out = [int(w) for w in values[key]]
        except ValueError:
            raise fail(path, f"PCD {key} must be whole numbers, not {' '.join(values[key])[:60]!r}") from None
        if any(v < 0 for v in out):
            raise fail(path, f"PCD {key} must not be negative")
        return out

    def one(key: str, default: int | None = None) -> int:
        got = ints(key, None if default is None else [default])
        if len(got) != 1:
            raise fail(path, f"PCD {key} takes one number, not {len(got)}")
        return got[0]

    if "VERSION" in values and values["VERSION"] and values["VERSION"][0] not in (".6", "0.6", ".7", "0.7"):
        raise fail(path, f"unsupported PCD VERSION {values['VERSION'][0]!r} (expected 0.6 or 0.7)")
    fields = values.get("FIELDS")
    if not fields:
        raise fail(path, "PCD header has no FIELDS")
    sizes = ints("SIZE")
    types = [t.upper() for t in values.get("TYPE", [])]
    counts = ints("COUNT", [1] * len(fields))
    if not (len(sizes) == len(types) == len(counts) == len(fields)):
        raise fail(
            path,
            f"PCD header lists {len(fields)} FIELDS but {len(sizes)} SIZE, {len(types)} TYPE "
            f"and {len(counts)} COUNT values",
        )
    for name, t, s, c in zip(fields, types, sizes, counts):
        if t not in _SIZES or s not in _SIZES[t]:
            raise fail(path, f"PCD field {name!r} has TYPE {t} SIZE {s} (expected F 4/8, I or U 1/2/4/8)")
        if c < 1:
            raise fail(path, f"PCD field {name!r} has COUNT {c}")
    for name in ("x", "y", "z"):
        if name not in fields:
            raise fail(path, "PCD has no x, y, z fields")
    for name in ("x", "y", "z", *_COLOR_FIELDS, *_NORMAL_FIELDS):
        if name in fields and counts[fields.index(name)] != 1:
            raise fail(path, f"PCD field {name!r} has COUNT {counts[fields.index(name)]} (must be 1)")
    if "WIDTH" not in values and "POINTS" not in values:
        raise fail(path, "PCD header has neither WIDTH nor POINTS")
    height = one("HEIGHT", 1)
    width = one("WIDTH") if "WIDTH" in values else one("POINTS")
    points = one("POINTS") if "POINTS" in values else width * height
    if points != width * height:
        raise fail(path, f"PCD POINTS {points} is not WIDTH x HEIGHT = {width} x {height}")
    viewpoint: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    if "VIEWPOINT" in values:
        try:
            viewpoint = tuple(float(w) for w in values["VIEWPOINT"])
        except ValueError:
            viewpoint = ()
        # finite as float32 too: the viewpoint is turned with the points, in their precision
        if len(viewpoint) != 7 or not all(abs(v) <= F32_MAX for v in viewpoint):
            raise fail(path, "PCD VIEWPOINT must be 7 finite float32 numbers (tx ty tz qw qx qy qz)")
    kind = values["DATA"][0].lower() if values["DATA"] else ""
    if kind not in DATA_KINDS:
        raise fail(path, f"unknown PCD DATA {kind or '(none)'!r} (expected ascii, binary or binary_compressed)")
    return PcdHeader(fields, sizes, types, counts, width, height, points, viewpoint, kind, comments, pos, path)


# --- LZF (liblzf's format, as PCL writes it) -----------------------------------------
def lzf_decompress(path: Path | str, src: bytes, size: int) -> bytes:
    """Decode an LZF stream that must give exactly ``size`` bytes.

    Tokens: a control byte c < 32 is a literal run of c + 1 bytes; otherwise length c >> 5
    (7: plus the next byte) + 2 bytes copied from ``back`` = ((c & 31) << 8 | next byte) + 1
    bytes behind the output's end (overlapping copies repeat the pattern)."""
    out = bytearray()
    ip, n = 0, len(src)
    try:
        while ip < n:
            ctrl = src[ip]
            ip += 1
            if ctrl < 32:
                end = ip + ctrl + 1
                if end > n:
                    raise fail(path, "LZF data is truncated (a literal run passes its end)")
                out += src[ip:end]
                ip = end
                continue
            length = ctrl >> 5
            if length == 7:
                length += src[ip]
                ip += 1
            back = ((ctrl & 31) << 8) + src[ip] + 1
            ip += 1
            length += 2
            start = len(out) - back
            if start < 0:
                raise fail(path, "LZF data refers back before its start")
            if back >= length:
                out += out[start : start + length]
            else:  # overlapping: the last ``back`` bytes repeat
                out += (out[start:] * (length // back + 1))[:length]
            if len(out) > size:
                raise fail(path, f"LZF data overruns: more than the {size} bytes the header gives")
    except IndexError:
        raise fail(path, "LZF data is truncated (a back-reference passes its end)") from None
    if len(out) != size:
        raise fail(path, f"LZF data decompresses to {len(out)} bytes, the header says {size}")
    return bytes(out)


def lzf_compress(data: bytes) -> bytes:
    """A valid LZF stream of ``data``: greedy back-references to the last place each 3 bytes
    were seen (8 KiB window), literal runs of up to 32 bytes otherwise."""
    out = bytearray()
    last: dict[bytes, int] = {}
    lit_start, i, n = 0, 0, len(data)

    def literals(a: int, b: int) -> None:
        while a < b:
            k = min(32, b - a)
            out.append(k - 1)
            out.extend(data[a : a + k])
            a += k

    while i + 2 < n:
        key = data[i : i + 3]
        ref = last.get(key)
        last[key] = i
        back = i - ref - 1 if ref is not None else -1
        if ref is not None and 0 <= back < 8192:
            length = 3
            limit = min(264, n - i)
            while length < limit and data[ref + length] == data[i + length]:
                length += 1
            literals(lit_start, i)
            code = length - 2
            if code < 7:
                out.append((code << 5) | (back >> 8))
            else:
                out.append((7 << 5) | (back >> 8))
                out.append(code - 7)
            out.append(back & 255)
            i += length
            lit_start = i
        else:
            i += 1
    literals(lit_start, n)
    return bytes(out)


def _lzf_literal_runs(data: bytes) -> bytes:
    """LZF of literal runs only (for bodies too big for the Python compressor)."""
    a = np.frombuffer(data, np.uint8)
    full = len(a) // 32
    head = np.concatenate([np.full((full, 1), 31, np.uint8), a[: full * 32].reshape(full, 32)], 1).tobytes()
    rest = a[full * 32 :]
    return head + (bytes([len(rest) - 1]) + rest.tobytes() if len(rest) else b"")


# --- reading ---------------------------------------------------------------------------
def _body_columns(path: Path | str, h: PcdHeader, data: bytes) -> list[np.ndarray]:
    """Each field's values, (points,) or (points, count), in the file's types (ascii: float64)."""
    body = memoryview(data)[h.body_start :]
    dt = h.dtype()
    if h.data == "ascii":
        per_point = sum(h.counts)
        text = bytes(body)
        lines = [ln for ln in text.splitlines() if ln.strip()]
        if len(lines) < h.points:
            raise fail(path, f"header says {h.points} points, the ascii body has only {len(lines)} lines")
        try:
            values = np.array(b" ".join(lines[: h.points]).split(), dtype=np.float64)
        except ValueError:
            raise fail(path, "non-numeric value in the PCD ascii body") from None
        if values.size != per_point * h.points:
            raise fail(
                path,
                f"PCD ascii lines are short or long: expected {per_point} values on each of "
                f"{h.points} lines, got {values.size} values in all",
            )
        table = values.reshape(h.points, per_point)
        cols, at = [], 0
        for c in h.counts:
            cols.append(table[:, at] if c == 1 else table[:, at : at + c])
            at += c
        return cols
    need = h.points * dt.itemsize
    if h.data == "binary":
        if need > len(body):
            raise fail(path, f"truncated PCD binary body: {h.points} points need {need} bytes, {len(body)} present")
        rows = np.frombuffer(body, dt, h.points)
        assert dt.names is not None  # h.dtype() is a structured (row) dtype
        return [rows[name] for name in dt.names]
    if len(body) < 8:
        raise fail(path, "truncated PCD binary_compressed body (no size words)")
    packed, unpacked = (int(v) for v in np.frombuffer(body, "<u4", 2))
    if unpacked != need:
        raise fail(path, f"PCD compressed body says {unpacked} bytes uncompressed, {h.points} points need {need}")
    if packed > len(body) - 8:
        raise fail(path, f"truncated PCD compressed body: {packed} bytes announced, {len(body) - 8} present")
    if need > LZF_MAX_RATIO * packed + 8:
        raise fail(path, f"PCD compressed body of {packed} bytes cannot hold {need} bytes")
    raw = lzf_decompress(path, bytes(body[8 : 8 + packed]), need) if need else b""
    cols, at = [], 0
    for i in range(len(h.fields)):
        fdt = np.dtype((dt[i].base, dt[i].shape)) if dt[i].shape else dt[i]
        cols.append(np.frombuffer(raw, fdt, h.points, at))
        at += h.points * fdt.itemsize
    return cols


def _colour_bits(col: np.ndarray, pcd_type: str, size: int, ascii: bool) -> np.ndarray:
    """A packed colour column -> uint32 0xAARRGGBB."""
    if ascii:
        v = col.astype(np.float64)
        if pcd_type == "F":  # PCL writes float colours as their uint32 value; else the float's bits
            integer = (v >= 1) & (v == np.floor(v)) & (v < 2**32)
            bits = np.where(np.isfinite(v), v, 0).astype(np.float32).view(np.uint32)
            return np.where(integer, np.where(integer, v, 0).astype(np.uint64), bits).astype(np.uint32)
        return np.where(np.isfinite(v), v, 0).astype(np.int64).astype(np.uint32)
    if pcd_type == "F" and size == 4:
        return np.ascontiguousarray(col).view(np.uint32)
    if pcd_type == "F":
        return np.ascontiguousarray(col).astype(np.float32).view(np.uint32)
    return np.asarray(col).astype(np.int64).astype(np.uint32)


def read_pcd_fields(path: str | os.PathLike) -> tuple[PcdHeader, dict[str, np.ndarray]]:
    """A PCD file's header and every field's values, all points in file order (NaN holes too)."""
    path = Path(path)
    data = read_bytes(path)
    h = parse_header(path, data)
    if h.points == 0:
        raise fail(path, "PCD has no points")
    cols = _body_columns(path, h, data)
    return h, {name: cols[i] for i, name in reversed(list(enumerate(h.fields)))}  # first of a repeated name wins


def read_pcd(path: str | os.PathLike) -> PointCloud:
    """Read a PCD file into a PointCloud (see the module docstring for the rules)."""
    path = Path(path)
    h, col = read_pcd_fields(path)
    with np.errstate(invalid="ignore", over="ignore"):  # sNaN bits and huge doubles warn when cast; both are dropped
        return _cloud_of(h, col)


def _cloud_of(h: PcdHeader, col: dict[str, np.ndarray]) -> PointCloud:
    # finite as float32 (what is kept): a double beyond float32's range counts as Inf
    positions = np.stack([np.asarray(col[k], np.float32) for k in "xyz"], 1)
    keep = np.isfinite(positions).all(1)
    if not keep.any():
        raise fail(h.path, f"PCD has no finite points (all {h.points} have NaN or Inf coordinates)")
    positions = positions[keep]
    colors = np.full((len(positions), 3), 0.5, np.float32)  # grey when uncoloured
    name = next((c for c in _COLOR_FIELDS if c in col), None)
    if name is not None:
        i = h.fields.index(name)
        bits = _colour_bits(col[name][keep], h.types[i], h.sizes[i], h.data == "ascii")
        rgb = np.stack([(bits >> 16) & 255, (bits >> 8) & 255, bits & 255], 1)
        colors = (rgb / np.float32(255.0)).astype(np.float32)
    normals = None
    if all(k in col for k in _NORMAL_FIELDS):
        nrm = np.stack([np.asarray(col[k], np.float32)[keep] for k in _NORMAL_FIELDS], 1)
        if np.isfinite(nrm).all():
            normals = nrm
    optical = h.height > 1 or any(SENSOR_FRAME in c.lower() for c in h.comments)
    t = np.array(h.viewpoint[:3], np.float32)
    viewpoint = t if (np.any(t) or h.height > 1) else None
    return PointCloud(
        positions=positions, colors=colors, normals=normals, frame=SENSOR_FRAME if optical else "", viewpoint=viewpoint
    )


# --- writing ---------------------------------------------------------------------------
def write_pcd(
    cloud: PointCloud,
    path: str | os.PathLike,
    data: str = "binary",
    width: int | None = None,
    height: int | None = None,
    comment: str | None = None,
    color: str = "rgb",
    color_type: str = "F",
    viewpoint: ArrayLike | None = None,
    compress: str = "auto",
) -> Path:
    """Write a PointCloud as PCD v0.7, atomically.

    Fields x y z, normal_x/y/z when the cloud has normals, and the colour as ``color`` ("rgb"
    or "rgba", alpha 255) packed in a ``color_type`` "F" (float32 bits, as PCL's PointXYZRGB) or
    "U" (uint32) field. ``width`` x ``height`` (default N x 1) makes an organised cloud;
    positions may hold NaN for its holes. ``comment`` is written as a ``#`` line; ``viewpoint``
    (default the cloud's, else 0 0 0) as the VIEWPOINT translation. binary_compressed uses
    back-references (``compress="lzf"``, slow in Python: about 1 MB/s) or only literal runs
    (``"literal"``); "auto" picks lzf up to 256 kB of fields."""
    if data not in DATA_KINDS:
        raise ValueError(f"data must be one of {DATA_KINDS}, not {data!r}")
    if color not in _COLOR_FIELDS or color_type not in ("F", "U"):
        raise ValueError(f"color must be rgb or rgba and color_type F or U, not {color!r}, {color_type!r}")
    path = Path(path)
    pos = np.asarray(cloud.positions, np.float32).reshape(-1, 3)
    n = len(pos)
    width = n if width is None else int(width)
    height = (n // width if width else 1) if height is None else int(height)
    if width * height != n:
        raise ValueError(f"width x height = {width} x {height} is not the {n} points")
    rgb = np.clip(np.rint(np.asarray(cloud.colors, np.float64).reshape(-1, 3) * 255), 0, 255).astype(np.uint32)
    packed = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
    if color == "rgba":
        packed |= np.uint32(0xFF000000)
    columns: list[tuple[str, np.ndarray, str]] = [(k, pos[:, i], "F") for i, k in enumerate("xyz")]
    if cloud.normals is not None:
        nrm = np.asarray(cloud.normals, np.float32).reshape(-1, 3)
        columns += [(k, nrm[:, i], "F") for i, k in enumerate(_NORMAL_FIELDS)]
    columns.append((color, packed.view(np.float32) if color_type == "F" else packed, color_type))
    vp = cloud.viewpoint if viewpoint is None else viewpoint
    vp = np.zeros(3) if vp is None else np.asarray(vp, np.float64)
    lines = ["# .PCD v0.7 - Point Cloud Data file format"]
    if comment:
        lines += [f"# {c}" for c in comment.splitlines()]
    lines += [
        "VERSION 0.7",
        "FIELDS " + " ".join(c[0] for c in columns),
        "SIZE " + " ".join("4" for _ in columns),
        "TYPE " + " ".join(c[2] for c in columns),
        "COUNT " + " ".join("1" for _ in columns),
        f"WIDTH {width}",
        f"HEIGHT {height}",
        "VIEWPOINT " + " ".join(f"{v:.9g}" for v in vp) + " 1 0 0 0",
        f"POINTS {n}",
        f"DATA {data}",
        "",
    ]
    head = "\n".join(lines).encode("ascii")
    if data == "ascii":
        # colours as their uint32 value (as PCL writes them); floats with 9 digits round-trip float32
        body = _ascii_body(
            [(packed if name in _COLOR_FIELDS else a, "i" if name in _COLOR_FIELDS else "f") for name, a, _ in columns]
        )
    elif data == "binary":
        rows = np.empty(n, np.dtype([(f"f{i}", "<f4" if t == "F" else "<u4") for i, (_, _, t) in enumerate(columns)]))
        for i, (_, a, _) in enumerate(columns):
            rows[f"f{i}"] = a
        body = rows.tobytes()
    else:
        raw = b"".join(np.ascontiguousarray(a, "<f4" if t == "F" else "<u4").tobytes() for _, a, t in columns)
        mode = ("lzf" if len(raw) <= 1 << 18 else "literal") if compress == "auto" else compress
        z = lzf_compress(raw) if mode == "lzf" else _lzf_literal_runs(raw)
        body = np.array([len(z), len(raw)], "<u4").tobytes() + z
    atomic_write(path, head + body)
    return path
