"""Export a trained network to ONNX, with its metadata, and prove it matches torch.

``export_run(RUN, out)`` loads ``RUN/best.pt`` (else ``RUN/last.pt``), exports the
network with a dynamic H x W input named ``input`` (NCHW float32 RGB [0, 1]),
writes the contract-4 metadata of ``pointlift.model_meta`` (architecture, stride,
tile, the SplatParams and input density of the training data, evaluation figures
from ``RUN/eval.json`` when it exists, training info), and checks the result:
onnxruntime vs torch max abs difference < ``PARITY_TOL`` on random input at two
sizes, or no file is written. ``export_model`` does the same for any module
(e.g. an untrained one, for testing an inference engine).
"""

from __future__ import annotations

import io
import json
import math
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import torch

from .atomic import atomic_path
from .errors import PointliftError, fail
from .model_meta import read_metadata, write_metadata
from .nn.arch import apply_filter, build, data_channels, fill_spec, filter_spec, in_channels
from .nn.checkpoint import load_checkpoint_dict
from .nn.losses import EXTRA_TERMS
from .splat.params import SplatParams

if TYPE_CHECKING:
    import onnx

PARITY_TOL = 1e-4
INPUT_NAME, OUTPUT_NAME = "input", "output"
OPSETS = (9, 11, 13, 17)


def load_checkpoint(run: str | os.PathLike[str], which: str = "best") -> tuple[torch.nn.Module, dict[str, Any]]:
    """The network of a run directory (or a .pt file) and its checkpoint dict."""
    path = Path(run)
    if path.is_dir():
        cands = [path / f"{which}.pt", path / "last.pt"]
        path = next((p for p in cands if p.exists()), cands[0])
    if not path.exists():
        raise fail(path, "no checkpoint (train a run first: pointlift train DATASET --out RUN)")
    ckpt = load_checkpoint_dict(path)  # cannot run code; a corrupt file is one line
    try:
        model = build(ckpt["arch"], **ckpt.get("arch_kwargs", {}))
        model.load_state_dict(ckpt["model"])
    except Exception as exc:
        raise fail(path, f"not a pointlift checkpoint ({exc})") from None
    return model.eval(), ckpt


def _to_onnx_bytes(model: torch.nn.Module, opset: int, size: int) -> bytes:
    x = torch.rand(1, in_channels(model), size, size)
    buf = io.BytesIO()
    with warnings.catch_warnings():
        # the TorchScript exporter is the one that reaches opset 9; its notices are expected
        warnings.simplefilter("ignore")
        torch.onnx.export(
            model,
            (x,),
            buf,  # type: ignore[arg-type]  # torch annotates f as a path, but its TorchScript exporter writes any binary file object
            dynamo=False,
            opset_version=opset,
            input_names=[INPUT_NAME],
            output_names=[OUTPUT_NAME],
            dynamic_axes={INPUT_NAME: {2: "height", 3: "width"}, OUTPUT_NAME: {2: "height", 3: "width"}},
        )
    return buf.getvalue()


def strip_identities(proto: onnx.ModelProto) -> None:
    """Turn Constant nodes into initializers and remove Identity nodes (the exporter emits them for de-duplicated weights) by
    wiring their consumers to their input: engines then see only real layers."""
    graph = proto.graph
    outputs = {o.name for o in graph.output}
    alias: dict[str, str] = {}
    keep = []
    for node in graph.node:
        if node.op_type == "Constant" and len(node.attribute) == 1 and node.attribute[0].name == "value":
            # a constant (e.g. Clip's bounds at opset >= 11) becomes a plain initializer
            tensor = node.attribute[0].t
            tensor.name = node.output[0]
            graph.initializer.append(tensor)
        elif node.op_type == "Identity" and node.output[0] not in outputs:
            alias[node.output[0]] = alias.get(node.input[0], node.input[0])
        else:
            keep.append(node)
    for node in keep:
        for i, name in enumerate(node.input):
            if name in alias:
                node.input[i] = alias[name]
    del graph.node[:]
    graph.node.extend(keep)


def fold_constants(proto: onnx.ModelProto) -> None:
    """Replace every node whose inputs are all initializers by its outputs as initializers. The
    TorchScript exporter computes an edge Pad's pads with Shape-free arithmetic on constants
    (ConstantOfShape, Slice, Transpose, ...); folded, the graph holds a plain Pad."""
    import onnx
    from onnx import numpy_helper
    from onnx.reference import ReferenceEvaluator

    graph = proto.graph
    known = {i.name for i in graph.initializer}
    keep = []
    for node in graph.node:
        if node.input and all(not i or i in known for i in node.input):
            sub = onnx.helper.make_model(
                onnx.helper.make_graph(
                    [node],
                    "fold",
                    [],
                    [onnx.helper.make_empty_tensor_value_info(o) for o in node.output],
                    [i for i in graph.initializer if i.name in node.input],
                ),
                opset_imports=proto.opset_import,
            )
            for name, value in zip(node.output, ReferenceEvaluator(sub).run(None, {}), strict=True):
                graph.initializer.append(numpy_helper.from_array(np.asarray(value), name))
                known.add(name)
        else:
            keep.append(node)
    del graph.node[:]
    graph.node.extend(keep)
    used = {i for node in keep for i in node.input} | {o.name for o in graph.output}
    kept = [i for i in graph.initializer if i.name in used]
    del graph.initializer[:]
    graph.initializer.extend(kept)


def run_onnx(sess: Any, x: torch.Tensor, meta: dict[str, Any], dist: Any = None) -> torch.Tensor:
    """What a model file makes of the splat image ``x`` (N, C, H, W; model_meta.data_channels of
    them), as the viewer shows it: its graph in the onnxruntime session ``sess`` on the graph's
    input channels, then the reconstruction filter and clip its metadata (``meta``: read_metadata)
    asks for (nn.arch.apply_filter, reading the splat code, channel 3; ``dist``: the person's distance,
    where the filter's sigma follows it)."""
    names = (meta.get("input_name") or sess.get_inputs()[0].name, meta.get("output_name") or sess.get_outputs()[0].name)
    graph_in = np.ascontiguousarray(x[:, : int(meta.get("input_channels", 3))].numpy())
    y = torch.from_numpy(np.asarray(sess.run([names[1]], {names[0]: graph_in})[0]))
    return apply_filter(meta.get("filter"), x, y, dist)


def parity(model: torch.nn.Module, onnx_path: str | os.PathLike[str], sizes: Sequence[tuple[int, int]]) -> float:
    """Max abs difference between onnxruntime (with the filter of the metadata applied) and torch over random inputs at ``sizes``."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    gen = torch.Generator().manual_seed(0)
    worst = 0.0
    model = model.eval()
    for h, w in sizes:
        x = torch.rand(1, data_channels(model), h, w, generator=gen)
        if x.shape[1] > 3:  # a splat code: 0 (no splat) on about a third of the pixels, as on a splat image
            x[:, 3] *= x[:, 3] > 0.3
        with torch.no_grad():  # a person 1.5 m away, for a filter whose sigma follows the distance
            ref = model(x, 1.5).numpy()
            meta = {"filter": filter_spec(model), "input_channels": in_channels(model)}
            out = run_onnx(sess, x, meta, 1.5).numpy()
        if out.shape != ref.shape:
            raise PointliftError(f"{onnx_path}: output shape {out.shape} != torch {ref.shape}")
        worst = max(worst, float(np.abs(out - ref).max()))
    return worst


def export_model(
    model: torch.nn.Module,
    out: str | os.PathLike[str],
    meta: dict[str, Any],
    opset: int = 17,
    sizes: Sequence[tuple[int, int]] | None = None,
) -> dict[str, Any]:
    """Export ``model`` to ``out`` with metadata ``meta`` (short keys of model_meta),
    after checking parity at two sizes. Returns the metadata written plus ``parity``."""
    if opset not in OPSETS:
        raise PointliftError(f"opset {opset} not supported (choose one of {OPSETS})")
    s = cast(int, model.stride)  # a class attribute of the nn.arch networks; nn.Module types attributes as tensors
    sizes = sizes or [(s * 8, s * 12), (s * 14, s * 10)]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    import onnx

    proto = onnx.load_from_string(_to_onnx_bytes(model.eval(), opset, s * 8))
    strip_identities(proto)
    fold_constants(proto)
    onnx.checker.check_model(proto)
    full = {
        "arch": model.arch,
        "input_name": INPUT_NAME,
        "output_name": OUTPUT_NAME,
        "stride": s,
        "input_channels": in_channels(model),
        **meta,
    }
    # the graph's contract: the model's own filter and fill or none, whatever ``meta`` carried
    for key, spec in (("filter", filter_spec(model)), ("fill", fill_spec(model))):
        full.pop(key, None)
        if spec:
            full[key] = spec
    write_metadata(proto, full)
    with atomic_path(out) as tmp:
        onnx.save(proto, str(tmp))
        diff = parity(model, tmp, sizes)
        if not diff < PARITY_TOL:
            raise PointliftError(f"{out}: onnxruntime differs from torch by {diff:.3g} (> {PARITY_TOL})")
    return {**read_metadata(out), "parity": diff}


def run_meta(run: str | os.PathLike[str]) -> dict[str, Any]:
    """Metadata of a run directory: tile, splat, input density, eval, training info."""
    run = Path(run)
    info: dict[str, Any] = {}
    if (run / "run.json").exists():
        info = json.loads((run / "run.json").read_text())
    meta: dict[str, Any] = {
        "tile": int(info.get("tile", 256)),
        "splat": info.get("splat") or SplatParams().to_dict(),
        "input_points": info.get("input_points") or {},
        "training": {
            k: info[k]
            for k in (
                "dataset",
                "arch",
                "loss",
                "steps",
                "epochs",
                "batch",
                "crop",
                "lr",
                "seed",
                "train_subjects",
                "val_subjects",
                "wall_s",
                "hardware",
                "best_step",
                "best_val",
                "world_size",
            )
            if k in info
        },
        "eval": {},
    }
    # the weights of the terms beside the image loss
    terms = {k: v for k, v in info.get("config", {}).items() if k in EXTRA_TERMS}
    if terms:
        meta["training"]["terms"] = terms
    if info.get("config", {}).get("recolour"):
        meta["training"]["recolour"] = info["config"]["recolour"]
    if "dataset" in meta["training"]:  # its folder's name: the training machine's paths do not ship
        meta["training"]["dataset"] = Path(meta["training"]["dataset"]).name
    if (run / "eval.json").exists():
        ev = json.loads((run / "eval.json").read_text())
        meta["eval"] = ev.get("summary", ev)
    # motion and stereo sets evaluated into RUN/eval-NAME/: their flicker and stereo figures
    for extra in sorted(run.glob("eval-*/eval.json")):
        summary = json.loads(extra.read_text()).get("summary", {})
        figures = {k: summary[k] for k in ("flicker", "stereo") if summary.get(k)}
        if figures:
            meta["eval"].setdefault("sets", {})[extra.parent.name.removeprefix("eval-")] = figures
    meta["eval"] = _json_safe(meta["eval"])
    return meta


def _json_safe(value: Any) -> Any:
    """NaN and infinities (a figure with nothing to divide by) as null: JSON.parse in the viewer
    rejects them."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def export_run(
    run: str | os.PathLike[str], out: str | os.PathLike[str], opset: int = 17, which: str = "best"
) -> dict[str, Any]:
    """Export the checkpoint of ``run`` to ``out`` (see module docstring)."""
    model, ckpt = load_checkpoint(run, which)
    run_dir = Path(run) if Path(run).is_dir() else Path(run).parent
    meta = run_meta(run_dir)
    tile = meta["tile"]
    s = cast(int, model.stride)  # of this very network (the fast net's coarse branch doubles it)
    meta["tile"] = max(s, tile // s * s)
    meta["training"]["checkpoint_step"] = ckpt.get("step")
    meta["training"]["arch_kwargs"] = ckpt.get("arch_kwargs") or {}  # the design: `train --init` continues it
    return export_model(model, out, meta, opset=opset)
