"""Reading checkpoints without running code: the one place pointlift calls ``torch.load``.

A ``.pt`` file is a pickle, and a pickle can name any Python callable to run while it is
read. ``torch.load(weights_only=True)`` only rebuilds tensors and plain containers, so a
crafted file fails with a message instead of running a command. Checkpoints therefore hold
only tensors, numbers, strings, lists, tuples and dicts: the numpy RNG state is stored as a
plain dict (``numpy_rng_state``). Checkpoints written before that (numpy arrays inside)
still load: numpy's array reconstruction is allowed on top of torch's list, nothing else.
"""

from __future__ import annotations

import os
import pickle
import random
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..errors import fail
from .arch import upgrade_state


def _numpy_array_globals() -> list:
    """What pickles of numpy arrays name: array reconstruction, ndarray and dtype classes only."""
    multiarray = getattr(np, "_core", None) or np.core
    names = [multiarray.multiarray._reconstruct, np.ndarray, np.dtype]
    names += [type(np.dtype(t)) for t in ("u4", "i8", "f8", "f4", "u1")]
    return names


def _first_sentence(exc: BaseException) -> str:
    text = (str(exc).splitlines() or [""])[0].split(". ")[0][:160]
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def load_torch_file(path: str | os.PathLike, what: str = "checkpoint") -> Any:
    """``torch.load`` that cannot run code; a truncated, corrupt or foreign file -> one-line PointliftError."""
    path = Path(path)
    if not path.is_file():
        raise fail(path, f"no {what} here")
    try:
        with warnings.catch_warnings(), torch.serialization.safe_globals(_numpy_array_globals()):
            warnings.simplefilter("ignore")
            return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        # torch's message spans many lines; the first names the refused global
        first = next(
            (ln.strip() for ln in str(exc).splitlines() if "Unsupported" in ln or "global" in ln.lower()),
            str(exc).splitlines()[0] if str(exc) else "unpickling failed",
        )
        raise fail(path, f"not a pointlift {what}: it holds more than weights, refused ({first[:160]})") from None
    except (
        RuntimeError,
        EOFError,
        OSError,
        ValueError,
        zipfile.BadZipFile,
        KeyError,
        IndexError,
        AttributeError,
        TypeError,
        MemoryError,
        OverflowError,
    ) as exc:
        raise fail(path, f"cannot read {what} (truncated or corrupt: {_first_sentence(exc)})") from None


def load_checkpoint_dict(path: str | os.PathLike) -> dict:
    """A pointlift training checkpoint (``last.pt`` / ``best.pt``) as a dict, checked for its keys."""
    ckpt = load_torch_file(path)
    missing = [k for k in ("arch", "model") if not isinstance(ckpt, dict) or k not in ckpt]
    if missing:
        raise fail(path, f"not a pointlift checkpoint (no {', '.join(missing)})")
    return ckpt


def resume_state(
    path: str | os.PathLike, model: torch.nn.Module, opt: torch.optim.Optimizer, scaler: torch.amp.GradScaler
) -> tuple:
    """Load ``path`` into the model, optimiser and AMP scaler and restore every RNG:
    (step, best_val, best_step, wall_s). A checkpoint of another run -> one line."""
    ckpt = load_checkpoint_dict(path)
    try:
        saved = ckpt["model"]
        model.load_state_dict(saved)  # a fast net of the earlier layout is upgraded as it loads
        upgraded = upgrade_state(saved) is not saved
        opt.load_state_dict(_upgraded_adam(saved, ckpt["optimizer"], model) if upgraded else ckpt["optimizer"])
        if ckpt.get("scaler"):
            scaler.load_state_dict(ckpt["scaler"])
        out = ckpt["step"], ckpt["best_val"], ckpt["best_step"], ckpt["wall_s"]
        set_rng_state(ckpt["rng"])
    except (KeyError, RuntimeError, ValueError, TypeError, IndexError) as exc:
        raise fail(path, f"checkpoint does not fit this run ({_first_sentence(exc)})") from None
    return out


def _upgraded_adam(saved: dict, opt_state: dict, model: torch.nn.Module) -> dict:
    """Adam's state of a fast net saved in the earlier layout (``saved``: its tensors, in the order its
    optimiser held them) for ``model`` in this one: each moment laid out as its parameter is by
    ``upgrade_state`` (they are elementwise), in ``model``'s parameter order, so the run goes on exactly."""
    names, per = list(saved), opt_state["state"]
    moments = {
        key: upgrade_state({n: per[i][key] for i, n in enumerate(names) if i in per})
        for key in ("exp_avg", "exp_avg_sq")
    }
    steps = {n: per[i]["step"] for i, n in enumerate(names) if i in per}
    if "mix.weight" in steps:  # split off the MLP's first layer: its steps, in a tensor of its own (Adam adds in place)
        steps["cells.weight"] = steps["mix.weight"].clone()
    order = [n for n, _ in model.named_parameters()]
    state = {
        j: {"step": steps[n], **{k: m[n] for k, m in moments.items()}}
        for j, n in enumerate(order)
        if n in moments["exp_avg"]
    }
    (group,) = opt_state["param_groups"]
    return {"state": state, "param_groups": [{**group, "params": list(range(len(order)))}]}


def rng_state() -> dict:
    """Every RNG training draws from (torch, CUDA, numpy, Python), in weights-only types."""
    state = {"torch": torch.get_rng_state(), "numpy": numpy_rng_state(), "python": random.getstate()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    set_numpy_rng_state(state["numpy"])
    random.setstate(state["python"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def numpy_rng_state() -> dict:
    """numpy's global RNG state as plain types (a weights-only checkpoint cannot hold the arrays)."""
    kind, keys, pos, has_gauss, gauss = np.random.get_state(legacy=True)
    assert isinstance(keys, np.ndarray)  # the legacy tuple: (kind, keys, pos, has_gauss, gauss)
    return {
        "kind": kind,
        "keys": keys.tolist(),
        "pos": int(pos),
        "has_gauss": int(has_gauss),
        "cached_gaussian": float(gauss),
    }


def set_numpy_rng_state(state: dict | tuple) -> None:
    """Restore ``numpy_rng_state()`` (or the tuple that older checkpoints stored)."""
    if isinstance(state, dict):
        state = (
            state["kind"],
            np.asarray(state["keys"], np.uint32),
            state["pos"],
            state["has_gauss"],
            state["cached_gaussian"],
        )
    np.random.set_state(state)


def design_of(path: str | os.PathLike, arch: str) -> dict:
    """The architecture keywords (e.g. the fast net's ``hidden`` and ``smooth``) a pointlift ONNX model
    or training checkpoint of ``arch`` was made with; {} for another architecture (``init_weights``
    says so) or a model from before its design was recorded."""
    path = Path(path)
    if path.suffix == ".onnx":
        from ..model_meta import validate_model

        meta = validate_model(path)
        found, kwargs = meta.get("arch"), meta.get("training", {}).get("arch_kwargs")
    else:
        ckpt = load_checkpoint_dict(path)
        found, kwargs = ckpt["arch"], ckpt.get("arch_kwargs")
    return dict(kwargs or {}) if found == arch else {}


def init_weights(path: str | os.PathLike, model: torch.nn.Module, arch: str) -> str:
    """Load starting weights into ``model`` (architecture ``arch``) from a pointlift ONNX model
    (its initialisers carry the parameter names) or a training checkpoint; returns what was
    loaded, for the run's record. Tensors of the same name load; the model's others keep their
    initialisation. Another architecture, a tensor of another shape or none in common -> one line."""
    path = Path(path)
    if path.suffix == ".onnx":
        from onnx import numpy_helper

        from ..model_meta import validate_model

        meta = validate_model(path)
        if meta.get("arch") != arch:
            raise fail(path, f"is a {meta.get('arch')!r} model, this run trains {arch!r}")
        import onnx

        graph = onnx.load(str(path)).graph
        state = {  # the parameters; the exporter's own constants are named /...
            i.name: torch.from_numpy(numpy_helper.to_array(i).copy())
            for i in graph.initializer
            if not i.name.startswith("/")
        }
    else:
        ckpt = load_checkpoint_dict(path)
        if ckpt["arch"] != arch:
            raise fail(path, f"is a {ckpt['arch']!r} checkpoint, this run trains {arch!r}")
        state = ckpt["model"]
    own = model.state_dict()
    adopt = getattr(model, "adopt", None)  # a net that can fit an earlier design's tensors (FastNet)
    state, fitted = adopt(state) if adopt else (state, 0)
    shared = [k for k in own if k in state]
    other = [k for k in shared if tuple(state[k].shape) != tuple(own[k].shape)]
    if other or not shared:
        what = f"{len(other)} tensors of another shape" if other else "no tensor in common"
        raise fail(path, f"does not fit the {arch} network ({what})")
    # a model of an earlier design of the same arch: its layers load, the new ones keep their
    # initialisation (zero-started branches, so the net starts as the loaded one)
    model.load_state_dict({**own, **{k: state[k] for k in shared}})
    fresh, unused = len(own) - len(shared), len(state) - len(shared)
    parts = [f"{arch}, {len(shared)} tensors"] + [f"{fitted} of them fitted"] * bool(fitted)
    parts += [f"{fresh} new ones fresh"] * bool(fresh)
    return f"{path.name} ({'; '.join(parts + [f'{unused} of the file unused'] * bool(unused))})"
