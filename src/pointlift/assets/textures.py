"""Texture images -> uint8 RGBA arrays (row 0 at the top), shared by OBJ and glTF."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from ..errors import fail


def _to_rgba(im: Image.Image) -> np.ndarray:
    # convert() honours palette transparency (tRNS) and greyscale+alpha
    return np.ascontiguousarray(np.asarray(im.convert("RGBA"), np.uint8))


def load_texture(path, referenced_by) -> np.ndarray:
    """Read an image file; a missing or unreadable one is an error naming both files."""
    path = Path(path)
    if not path.is_file():
        raise fail(referenced_by, f"texture not found: {path}")
    try:
        with Image.open(path) as im:
            return _to_rgba(im)
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise fail(referenced_by, f"cannot read texture {path}: {exc}") from None


def decode_texture(data: bytes, referenced_by, what: str) -> np.ndarray:
    """Decode an embedded image (glTF bufferView / data URI)."""
    try:
        with Image.open(io.BytesIO(data)) as im:
            return _to_rgba(im)
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise fail(referenced_by, f"cannot decode {what}: {exc}") from None


def has_transparency(rgba: np.ndarray | None) -> bool:
    return rgba is not None and bool((rgba[..., 3] < 255).any())
