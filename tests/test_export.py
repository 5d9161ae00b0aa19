"""`pointlift export`: ONNX parity with torch and the metadata round trip."""

import json

import numpy as np
import onnxruntime as ort
import pytest
import torch

from nn_synth import make_dataset
from pointlift.cli import main as cli
from pointlift.export import export_run, load_checkpoint
from pointlift.model_meta import read_metadata
from pointlift.splat.params import SplatParams
from pointlift.train import TrainConfig, train


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("exp")
    data = make_dataset(root / "data", views_per_depth=1)
    train(
        TrainConfig(
            dataset=str(data),
            out=str(root / "run"),
            steps=2,
            batch=2,
            crop=32,
            loss="l1",
            outline=0.5,
            val_views=2,
            progress=False,
            workers=0,
        )
    )
    return root / "run"


@pytest.mark.parametrize("opset", [9, 17])
def test_export_parity_and_metadata(run, tmp_path, opset):
    out = tmp_path / "model.onnx"
    assert cli(["export", str(run), "--out", str(out), "--opset", str(opset)]) == 0
    meta = read_metadata(out)
    info = json.loads((run / "run.json").read_text())
    assert meta["arch"] == "fast" and meta["stride"] == 8 and meta["tile"] == 64
    assert meta["layout"] == "NCHW float32 RGB [0,1]"
    assert SplatParams.from_dict(meta["splat"]) == SplatParams.from_dict(info["splat"])
    assert meta["input_points"] == {"fraction": 0.1}
    assert meta["training"]["steps"] == 2 and meta["training"]["val_subjects"] == info["val_subjects"]
    assert meta["training"]["terms"] == {"temporal": 0.0, "outline": 0.5, "shift": 0.0}
    # onnxruntime agrees with torch on an input size it was not traced at
    model, _ = load_checkpoint(run)
    x = torch.rand(1, 3, 40, 72)
    with torch.no_grad():
        ref = model(x).numpy()
    sess = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    got = sess.run([meta["output_name"]], {meta["input_name"]: x.numpy()})[0]
    assert np.abs(got - ref).max() < 1e-4


def test_eval_figures_go_into_the_metadata(run, tmp_path):
    (run / "eval.json").write_text(json.dumps({"summary": {"views": 3, "model": {"all": {"l1": 0.5}}}}))
    try:
        meta = export_run(run, tmp_path / "m.onnx")
    finally:
        (run / "eval.json").unlink()
    assert meta["eval"] == {"views": 3, "model": {"all": {"l1": 0.5}}}
    assert meta["parity"] < 1e-4


def test_untrained_export_and_errors(tmp_path, capsys):
    assert cli(["export", "--untrained", "paper", "--out", str(tmp_path / "p.onnx"), "--opset", "9"]) == 0
    assert read_metadata(tmp_path / "p.onnx")["arch"] == "paper"
    assert cli(["export", str(tmp_path / "norun"), "--out", str(tmp_path / "x.onnx")]) == 2
    assert "no checkpoint" in capsys.readouterr().err
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    assert cli(["export", str(bad), "--out", str(tmp_path / "x.onnx")]) == 2
    assert "not a pointlift checkpoint" in capsys.readouterr().err
    assert not (tmp_path / "x.onnx").exists()
