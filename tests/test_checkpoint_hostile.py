"""Checkpoints and models that are not what they claim: refused with one line, and a crafted
checkpoint never runs its code (torch.load is weights-only, in pointlift.nn.checkpoint)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import onnx
import pytest
import torch
from nn_synth import make_dataset
from onnx import TensorProto, helper

from pointlift.errors import PointliftError
from pointlift.model_meta import validate_model, write_metadata
from pointlift.nn.checkpoint import load_checkpoint_dict, numpy_rng_state, set_numpy_rng_state

REPO = Path(__file__).resolve().parents[1]
POINTLIFT = REPO / ".venv" / "bin" / "pointlift"


def pointlift(*args, env=None):
    exe = [str(POINTLIFT)] if POINTLIFT.exists() else [sys.executable, "-m", "pointlift.cli"]
    return subprocess.run(
        exe + [str(a) for a in args], capture_output=True, text=True, timeout=120, env={**os.environ, **(env or {})}
    )


class _Shell:
    """Unpickling this runs a shell command (what a hostile checkpoint does)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def _crafted(path: Path, marker: Path) -> Path:
    torch.save({"arch": "fast", "model": {}, "payload": _Shell(marker)}, path)
    return path


def _one_line(r, name: str) -> None:
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in r.stderr, r.stderr


def test_export_of_a_crafted_checkpoint_runs_nothing(tmp_path):
    marker = tmp_path / "pwned"
    evil = _crafted(tmp_path / "evil.pt", marker)
    r = pointlift("export", evil, "--out", tmp_path / "m.onnx")
    _one_line(r, "evil.pt")
    assert "refused" in r.stderr
    assert not marker.exists() and not (tmp_path / "m.onnx").exists()


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("nn") / "data", views_per_depth=1)


@pytest.mark.parametrize("kind", ["crafted", "truncated", "foreign"])
def test_resume_from_a_bad_last_pt(kind, data, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    from dataclasses import asdict

    from pointlift.train import TrainConfig

    cfg = TrainConfig(dataset=str(data), out=str(run), steps=2, batch=2, crop=32, loss="l1", val_views=1, workers=0)
    (run / "run.json").write_text(json.dumps({"config": asdict(cfg)}))
    marker = tmp_path / "pwned"
    if kind == "crafted":
        _crafted(run / "last.pt", marker)
    elif kind == "truncated":
        torch.save({"arch": "fast", "model": {"w": torch.zeros(1000)}}, run / "last.pt")
        (run / "last.pt").write_bytes((run / "last.pt").read_bytes()[:500])
    else:
        torch.save({"something": "else"}, run / "last.pt")
    r = pointlift("train", data, "--out", run, "--resume", "--steps", 2, "--workers", 0, "--no-progress")
    _one_line(r, "last.pt")
    assert not marker.exists()


def test_resume_with_a_broken_run_json(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    torch.save({"arch": "fast", "model": {}}, run / "last.pt")
    (run / "run.json").write_text("{}")
    _one_line(pointlift("train", tmp_path, "--out", run, "--resume", "--steps", 2), "run.json")


def test_checkpoint_of_another_network_is_one_line(tmp_path):
    from pointlift.nn.arch import build
    from pointlift.nn.checkpoint import resume_state

    net = build("fast")
    torch.save({"arch": "fast", "model": {"conv.weight": torch.zeros(3)}}, tmp_path / "last.pt")
    opt = torch.optim.Adam(net.parameters())
    with pytest.raises(PointliftError, match="does not fit this run"):
        resume_state(tmp_path / "last.pt", net, opt, torch.amp.GradScaler("cuda", enabled=False))


def test_old_checkpoints_with_numpy_state_still_load(tmp_path):
    np.random.seed(5)
    old = np.random.get_state()  # what checkpoints stored before (a tuple holding a uint32 array)
    torch.save({"arch": "fast", "model": {}, "rng": {"numpy": old}}, tmp_path / "old.pt")
    ckpt = load_checkpoint_dict(tmp_path / "old.pt")
    expected = np.random.random(3)
    set_numpy_rng_state(ckpt["rng"]["numpy"])
    assert np.array_equal(np.random.random(3), expected)
    # and the plain form checkpoints hold now round-trips exactly
    state = numpy_rng_state()
    torch.save({"arch": "fast", "model": {}, "rng": state}, tmp_path / "new.pt")
    expected = np.random.random(3)
    set_numpy_rng_state(load_checkpoint_dict(tmp_path / "new.pt")["rng"])
    assert np.array_equal(np.random.random(3), expected)


# --- models -------------------------------------------------------------------------------------------------------
def _onnx(path: Path, meta: dict | None = None, op: str = "Relu", domain: str = "", raw_meta=None) -> Path:
    x = helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, None, None])
    y = helper.make_tensor_value_info("output", TensorProto.FLOAT, [1, 3, None, None])
    node = helper.make_node(op, ["input"], ["output"], domain=domain)
    opsets = [helper.make_opsetid("", 17)] + ([helper.make_opsetid(domain, 1)] if domain else [])
    model = helper.make_model(helper.make_graph([node], "g", [x], [y]), opset_imports=opsets)
    if meta is not None:
        write_metadata(model, meta)
    for k, v in (raw_meta or {}).items():
        e = model.metadata_props.add()
        e.key, e.value = k, v
    onnx.save(model, str(path))
    return path


GOOD = {"arch": "fast", "input_name": "input", "output_name": "output", "stride": 1, "tile": 64}


def test_a_valid_model_passes(tmp_path):
    assert validate_model(_onnx(tmp_path / "m.onnx", GOOD))["stride"] == 1
    spec = {"sigma": 1.0, "coverage": "splat code"}
    assert validate_model(_onnx(tmp_path / "f.onnx", {**GOOD, "filter": spec}))["filter"] == spec
    knots = {"sigma": [[1.0, 0.75], [2.0, 0.5]], "coverage": "splat code"}  # sigma by the person's distance
    assert validate_model(_onnx(tmp_path / "k.onnx", {**GOOD, "filter": knots}))["filter"] == knots


@pytest.mark.parametrize(
    "sigma", [[], [[2.0, 0.5], [1.0, 0.75]], [[1.0, 0.75], [1.0, 0.5]], [[1.0, 0.0]], [[1.0]], [[1.0, "0.5"]], [1, 0.5]]
)
def test_bad_filter_knots_are_refused(sigma, tmp_path):
    """Knots the viewer could not read a sigma from (empty, unordered, repeated, not positive, not pairs)."""
    path = _onnx(tmp_path / "k.onnx", {**GOOD, "filter": {"sigma": sigma, "coverage": "splat code"}})
    with pytest.raises(PointliftError, match=r"k\.onnx: bad pointlift metadata \(filter .*knots at increasing"):
        validate_model(path)


@pytest.mark.parametrize(
    "case,problem",
    [
        ("garbage", "not an ONNX model"),
        ("no_metadata", "not a pointlift model"),
        ("bad_json", "bad pointlift metadata"),
        ("bad_filter", r"bad pointlift metadata \(filter .*positive sigma"),
        ("custom_op", "operators the viewer cannot run"),
        ("wrong_input", "input or output the graph does not have"),
    ],
)
def test_bad_models_are_refused(case, problem, tmp_path):
    path = tmp_path / f"{case}.onnx"
    if case == "garbage":
        path.write_bytes(b"\x08\x07garbage that is not protobuf \xff\xff\xff")
    elif case == "no_metadata":
        _onnx(path)
    elif case == "bad_json":
        _onnx(path, GOOD, raw_meta={"pointlift.splat": "{not json"})
    elif case == "bad_filter":  # a filter the viewer cannot apply (sigma 0: a 0 / 0 kernel)
        _onnx(path, {**GOOD, "filter": {"sigma": 0, "coverage": "splat code"}})
    elif case == "custom_op":
        _onnx(path, GOOD, op="Evil", domain="com.example")
    else:
        _onnx(path, {**GOOD, "input_name": "image"})
    with pytest.raises(PointliftError, match=problem):
        validate_model(path)


def test_eval_and_view_refuse_a_garbage_model(data, tmp_path):
    bad = tmp_path / "garbage.onnx"
    bad.write_bytes(b"this is not a model")
    _one_line(pointlift("eval", data, "--model", bad, "--no-progress"), "garbage.onnx")
    dist = tmp_path / "dist"
    dist.mkdir()
    (dist / "index.html").write_text("<!doctype html>")
    r = pointlift("view", "--model", bad, "--port", 0, env={"POINTLIFT_WEB_DIST": str(dist)})
    _one_line(r, "garbage.onnx")
    assert "serving" not in r.stdout
