"""Model metadata (contract 4): the one definition of what a model.onnx says about itself.

Stored as ONNX ``metadata_props`` (string key -> string value). Scalars are
plain strings; structured values are JSON. The web viewer reads the same keys
(see ``web/src/model/metadata.ts``) and configures itself from them, so a
model always sees the splats it was trained on.
"""

from __future__ import annotations

import itertools
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import onnx

FORMAT = "pointlift-model/1"

# key -> description; every exported model carries all of these
KEYS = {
    "pointlift.format": "metadata format version (FORMAT)",
    "pointlift.arch": "architecture name: 'fast' or 'paper'",
    "pointlift.input_name": "name of the graph input",
    "pointlift.output_name": "name of the graph output",
    "pointlift.layout": "LAYOUTS[input_channels]: 'NCHW float32 RGB [0,1]' or 'NCHW float32 RGBA [0,1] ...'",
    "pointlift.input_channels": "3: the splat image's RGB; 4: RGB and its alpha, the splat code (int)",
    "pointlift.stride": "H and W must be multiples of this (int)",
    "pointlift.tile": "tile size the model was trained and evaluated at (int, px)",
    "pointlift.splat": "JSON SplatParams the training inputs were rendered with",
    "pointlift.input_points": "JSON {'fraction': f}, {'points': n} or {'range': [lo, hi]}: input density of the training data",
    "pointlift.eval": "JSON evaluation figures (Table 3, per depth) on held-out people",
    "pointlift.filter": "JSON {'sigma': px or [[metres, px], ...], 'coverage': 'splat code'}, only where the graph leaves its "
    "output unfiltered and "
    "unclipped: the consumer applies the reconstruction filter over the pixels where the splat code of the input's splat "
    "image is above 0, then clips to [0, 1] (nn.arch.apply_filter); a list of knots gives sigma by the person's distance "
    "(filter_sigma)",
    "pointlift.fill": "JSON {'close': c}, only for a model trained on filled splat images: before the graph, the consumer "
    "fills the gaps a closing of the coverage (splat code > 0) by c x the splat's edge in pixels finds with pull-push "
    "colours (splat.fill.fill_holes; in the viewer web/src/nn/fill.ts)",
    "pointlift.training": "JSON: dataset, steps, loss and the weights of the terms beside it, the share of recoloured crops, wall time, hardware, arch_kwargs (the design)",
}
LAYOUTS = {3: "NCHW float32 RGB [0,1]", 4: "NCHW float32 RGBA [0,1], A = splat code"}
"""Input layout by channel count. The splat code is the splat pass's alpha (shaders/splat.frag:
1 at the point, falling to SplatParams' CODE_EDGE at the splat's edge, 0 where no splat is);
the output's first three channels are the image (RGB [0,1]), any others are ignored. A model
without ``input_channels`` (older files) takes RGB."""
FILTER_COVERAGE = "splat code"
"""What a ``filter``'s coverage is read from: the splat code (LAYOUTS[4]'s A) above 0, the one kind there is."""
JSON_KEYS = {
    "pointlift.splat",
    "pointlift.input_points",
    "pointlift.eval",
    "pointlift.training",
    "pointlift.filter",
    "pointlift.fill",
}


def write_metadata(model: onnx.ModelProto, meta: dict) -> None:
    """Set ``meta`` (short keys: 'arch', 'splat', ...) on an onnx.ModelProto in place."""
    del model.metadata_props[:]
    channels = int(meta.get("input_channels", 3))
    full = {"format": FORMAT, "layout": LAYOUTS[channels], "input_channels": channels, **meta}
    for short, value in full.items():
        key = f"pointlift.{short}"
        if key not in KEYS:
            raise KeyError(f"unknown model metadata key {key}")
        entry = model.metadata_props.add()
        entry.key = key
        entry.value = json.dumps(value, sort_keys=True) if key in JSON_KEYS else str(value)


def read_metadata(path_or_model: str | os.PathLike | onnx.ModelProto) -> dict:
    """Metadata of an ONNX file or ModelProto, as a dict of short keys with JSON decoded."""
    import onnx

    model = path_or_model
    if not hasattr(model, "metadata_props"):
        model = onnx.load(str(path_or_model), load_external_data=False)
    out = {}
    for entry in model.metadata_props:
        if not entry.key.startswith("pointlift."):
            continue
        short = entry.key[len("pointlift.") :]
        out[short] = json.loads(entry.value) if entry.key in JSON_KEYS else entry.value
    for intkey in ("stride", "tile", "input_channels"):
        if intkey in out:
            out[intkey] = int(out[intkey])
    out.setdefault("input_channels", 3)
    return out


# keys a model must carry for the viewer and `pointlift eval` to use it (the rest are informative)
REQUIRED_KEYS = (
    "pointlift.format",
    "pointlift.arch",
    "pointlift.input_name",
    "pointlift.output_name",
    "pointlift.stride",
)
# operator domains the web engines run: the standard ONNX operators (onnxruntime-web runs them all;
# the gl engine runs a subset and hands the rest to onnxruntime-web); custom domains run nowhere
SUPPORTED_DOMAINS = ("", "ai.onnx")
MAX_MODEL_BYTES = 2 << 30  # protobuf's own limit: a larger "model" is not one file


def validate_model(path: str | os.PathLike) -> dict:
    """Check an ONNX file before it is served or run: it parses, passes onnx.checker, carries
    parseable pointlift metadata (REQUIRED_KEYS) and uses only operators of SUPPORTED_DOMAINS.
    Returns the metadata; any problem is a one-line PointliftError naming the file."""
    import onnx

    from .errors import fail, read_bytes

    path = Path(path)
    if path.is_file() and path.stat().st_size > MAX_MODEL_BYTES:
        raise fail(path, f"too large for an ONNX model ({path.stat().st_size} bytes)")
    data = read_bytes(path)
    try:
        model = onnx.load_from_string(data)
    except Exception as exc:
        raise fail(
            path, f"not an ONNX model ({type(exc).__name__}: {str(exc).splitlines()[0][:120] if str(exc) else ''})"
        ) from None
    try:
        onnx.checker.check_model(model)
    except Exception as exc:
        raise fail(path, f"invalid ONNX model ({(str(exc).splitlines() or [type(exc).__name__])[0][:160]})") from None
    keys = {e.key for e in model.metadata_props}
    missing = [k for k in REQUIRED_KEYS if k not in keys]
    if missing:
        raise fail(path, f"not a pointlift model: no {', '.join(missing)} metadata (export it with pointlift export)")
    try:
        meta = read_metadata(model)
    except (ValueError, TypeError) as exc:  # JSONDecodeError is a ValueError, as is int("x")
        raise fail(path, f"bad pointlift metadata ({exc})") from None
    if meta.get("format") != FORMAT:
        raise fail(path, f"model metadata format {meta.get('format')!r} is not {FORMAT!r}")
    if meta["stride"] < 1:
        raise fail(path, f"bad pointlift metadata (stride {meta['stride']})")
    if meta["input_channels"] not in LAYOUTS:
        raise fail(path, f"bad pointlift metadata (input_channels {meta['input_channels']}: not 3 or 4)")
    if "filter" in meta and not _good_filter(meta["filter"]):
        raise fail(
            path,
            f"bad pointlift metadata (filter {json.dumps(meta['filter'])}: expected a positive sigma, or [metres, sigma] "
            "knots at increasing distances, and coverage 'splat code')",
        )
    if "fill" in meta and not _good_fill(meta["fill"]):
        raise fail(path, f"bad pointlift metadata (fill {json.dumps(meta['fill'])}: expected a positive close)")
    foreign = sorted({f"{n.domain}.{n.op_type}" for n in model.graph.node if n.domain not in SUPPORTED_DOMAINS})
    if foreign:
        raise fail(path, f"uses operators the viewer cannot run: {', '.join(foreign[:5])}")
    names = {i.name for i in model.graph.input} - {t.name for t in model.graph.initializer}
    if meta["input_name"] not in names or meta["output_name"] not in {o.name for o in model.graph.output}:
        raise fail(path, "metadata names an input or output the graph does not have")
    return meta


def _good_filter(spec: object) -> bool:
    """A ``filter`` the viewer and nn.arch.apply_filter can apply: a positive, finite sigma (or knots of
    them, ``good_sigma``), coverage from the splat code."""
    if not isinstance(spec, dict) or set(spec) != {"sigma", "coverage"} or spec["coverage"] != FILTER_COVERAGE:
        return False
    return good_sigma(spec["sigma"])


def _positive(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v < 1e6


def good_sigma(sigma: object) -> bool:
    """A filter's sigma: a positive number of pixels, or a non-empty list of ``[metres, px]`` knots at
    strictly increasing positive distances (``filter_sigma``)."""
    if _positive(sigma):
        return True
    if not isinstance(sigma, (list, tuple)) or not sigma:
        return False
    if not all(isinstance(k, (list, tuple)) and len(k) == 2 and _positive(k[0]) and _positive(k[1]) for k in sigma):
        return False
    return all(a[0] < b[0] for a, b in itertools.pairwise(sigma))


def filter_sigma(sigma: float | list, dist: float | None) -> float:
    """The reconstruction filter's sigma in pixels for a person ``dist`` metres from the eye (the
    distance the hole fill's radius reads: splat.fill.edge_px). ``sigma`` is a filter's: a number, the
    same at every distance, or ``[metres, px]`` knots, linear between them and held beyond the first and
    the last (a near person's splat edges jump further from frame to frame than a far one's, and a far
    person's texture is finer in pixels: bench/smooth.py). The viewer's twin: web/src/model/metadata.ts filterSigma."""
    if not isinstance(sigma, (list, tuple)):
        return float(sigma)
    if dist is None:
        raise ValueError("a filter whose sigma follows the distance needs each view's distance")
    knots = [(float(d), float(s)) for d, s in sigma]
    if dist <= knots[0][0]:
        return knots[0][1]
    for (d0, s0), (d1, s1) in itertools.pairwise(knots):
        if dist <= d1:
            return s0 + (s1 - s0) * (dist - d0) / (d1 - d0)
    return knots[-1][1]


def _good_fill(spec: object) -> bool:
    """A ``fill`` the viewer and splat.fill can apply: {'close': c} with c a positive, finite fraction of the splat edge."""
    if not isinstance(spec, dict) or set(spec) != {"close"}:
        return False
    close = spec["close"]
    return isinstance(close, (int, float)) and not isinstance(close, bool) and 0 < close < 1e3


def data_channels(meta: dict) -> int:
    """Channels of the splat image a model is run on (read_metadata's dict): its graph's
    ``input_channels``, and 4 where its ``filter`` or its ``fill`` reads the splat code (channel 3, LAYOUTS[4])."""
    return 4 if meta.get("filter") or meta.get("fill") else int(meta.get("input_channels", 3))
