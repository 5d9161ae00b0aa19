"""Load the GLSL in ``shaders/``: the one source the web viewer compiles too.

Only the header differs: GLSL 330 core here, GLSL ES 3.00 (plus precision) in
the browser. ``#include "file"`` lines are expanded recursively, the same way
``web/src/render/shaders.ts`` does.
"""

from __future__ import annotations

import re
from pathlib import Path

SHADER_DIR = Path(__file__).resolve().parent / "shaders_src"
if not SHADER_DIR.exists():  # source checkout: the repository's shaders/ folder
    SHADER_DIR = Path(__file__).resolve().parents[2] / "shaders"

HEADERS = {
    "330": "#version 330 core\n",
    "es300": "#version 300 es\nprecision highp float;\nprecision highp int;\n",
}
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.M)


def shader_source(name: str, dialect: str = "330", defines: dict | None = None) -> str:
    """Full source of ``shaders/NAME`` with header, defines and includes expanded."""
    body = _expand(name, set())
    lines = "".join(f"#define {k} {v}\n" for k, v in (defines or {}).items())
    return HEADERS[dialect] + lines + body


def _expand(name: str, seen: set) -> str:
    if name in seen:
        raise ValueError(f"shaders/{name}: recursive #include")
    text = (SHADER_DIR / name).read_text()
    return _INCLUDE.sub(lambda m: _expand(m.group(1), seen | {name}), text)


def shader_constant(name: str, const: str) -> float:
    """The value of ``const float CONST = ...;`` in ``shaders/NAME`` (a contract the shader defines)."""
    m = re.search(rf"\bconst\s+float\s+{const}\s*=\s*([-+0-9.eE]+)\s*;", _expand(name, set()))
    if m is None:
        raise ValueError(f"shaders/{name}: no const float {const}")
    return float(m.group(1))
