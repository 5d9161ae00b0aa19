"""`pointlift train`: learning, resume identity, Ctrl-C, DDP (two gloo processes), errors."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from nn_synth import small_train_config, make_dataset
from pointlift.cli import main as cli
from pointlift.data.dataset import PairDataset
from pointlift.errors import PointliftError
from pointlift.export import load_checkpoint, run_onnx
from pointlift.model_meta import read_metadata
from pointlift.train import LR_FLOOR, TrainConfig, lr_at, train

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("nn") / "data", views_per_depth=1, code=True)  # as generated: RGBA


def _cfg(data, out, **kw):
    return small_train_config(data, out, **{"save_every": 100, "val_subjects": None, **kw})


def _weights(run, which="last"):
    model, ckpt = load_checkpoint(run, which)
    return {k: v.clone() for k, v in model.state_dict().items()}, ckpt


def test_training_learns_a_trivial_task(tmp_path):
    data = make_dataset(tmp_path / "cast", cast=True, views_per_depth=1)
    info = train(_cfg(data, tmp_path / "run", steps=20, batch=4, lr=1e-2))
    pairs = PairDataset(data)
    x = torch.stack([p["input"] for p in pairs])
    y = torch.stack([p["target"] for p in pairs])
    model, _ = load_checkpoint(tmp_path / "run", "last")
    with torch.no_grad():
        after = float((model(x) - y).abs().mean())
    before = float((x - y).abs().mean())  # the untrained fast net is the identity
    assert after < 0.5 * before
    # the run records its split, its data and its progress
    assert info["val_subjects"] and not set(info["val_subjects"]) & set(info["train_subjects"])
    assert info["status"] == "done" and info["step"] == 20
    rows = list(csv.DictReader(open(tmp_path / "run" / "log.csv")))
    assert [int(r["step"]) for r in rows] == list(range(1, 21))
    assert rows[-1]["val_stlpips_alex"] != ""
    cfg = TrainConfig(**info["config"])
    assert [float(r["lr"]) for r in rows] == pytest.approx([lr_at(cfg, s, 20) for s in range(20)])
    assert all(float(r["grad_norm"]) > 0 for r in rows)  # the norm before clipping, per step
    assert (tmp_path / "run" / "loss.png").stat().st_size > 1000
    assert (tmp_path / "run" / "best.pt").exists()


def test_cosine_schedule_warms_up_peaks_and_decays_to_the_floor():
    cfg = TrainConfig(dataset="d", out="o", lr=1e-3)
    lrs = [lr_at(cfg, s, 100) for s in range(100)]
    assert lrs[0] == pytest.approx(1e-3 / 5)  # 5 % warm-up: 5 steps
    assert max(lrs) == pytest.approx(1e-3) and lrs.index(max(lrs)) == 4
    assert all(a >= b for a, b in zip(lrs[4:], lrs[5:]))  # monotone decay after the peak
    assert lrs[-1] == pytest.approx(1e-3 * LR_FLOOR)
    const = TrainConfig(dataset="d", out="o", lr=1e-3, schedule="constant")
    assert {lr_at(const, s, 100) for s in range(100)} == {1e-3}


def test_resume_is_identical_to_an_uninterrupted_run(data, tmp_path):
    train(_cfg(data, tmp_path / "straight", steps=6, save_every=2))
    with pytest.raises(KeyboardInterrupt):  # stopped half-way through the same (cosine) schedule
        train(_cfg(data, tmp_path / "split", steps=6, save_every=2), stop_at=3)
    train(_cfg(data, tmp_path / "split", steps=6), resume=True)
    a, ca = _weights(tmp_path / "straight")
    b, cb = _weights(tmp_path / "split")
    assert ca["step"] == cb["step"] == 6
    for k in a:
        assert torch.allclose(a[k], b[k], atol=1e-6, rtol=0), k
    # the resumed log continues without duplicates
    steps = [int(r["step"]) for r in csv.DictReader(open(tmp_path / "split" / "log.csv"))]
    assert steps == list(range(1, 7))
    # a run is never silently overwritten
    with pytest.raises(PointliftError, match="--resume"):
        train(_cfg(data, tmp_path / "split", steps=6))


def test_a_run_saved_in_the_earlier_layout_resumes_exactly(data, tmp_path):
    """A checkpoint of the fast net's earlier layout (weights and Adam's moments) resumes as if it were
    never converted: the weights and the optimiser's state are upgraded together (upgrade_state)."""
    from pointlift.nn.arch import earlier_state

    train(_cfg(data, tmp_path / "straight", steps=4, save_every=2))
    with pytest.raises(KeyboardInterrupt):
        train(_cfg(data, tmp_path / "split", steps=4, save_every=2), stop_at=2)
    path = tmp_path / "split" / "last.pt"
    ckpt = torch.load(path, weights_only=False)
    names = list(ckpt["model"])
    adam = ckpt["optimizer"]
    moments = {
        k: earlier_state({n: adam["state"][i][k] for i, n in enumerate(names)}) for k in ("exp_avg", "exp_avg_sq")
    }
    ckpt["model"] = earlier_state(ckpt["model"])
    old_names = list(ckpt["model"])
    assert ckpt["model"]["embed.weight"].shape[-1] == 1 and "cells.weight" not in old_names
    step = adam["state"][0]["step"]
    adam["state"] = {
        i: {"step": step.clone(), **{k: m[n] for k, m in moments.items()}} for i, n in enumerate(old_names)
    }
    adam["param_groups"][0]["params"] = list(range(len(old_names)))
    torch.save(ckpt, path)
    train(_cfg(data, tmp_path / "split", steps=4), resume=True)
    a, _ = _weights(tmp_path / "straight")
    b, _ = _weights(tmp_path / "split")
    for k in a:
        assert torch.allclose(a[k], b[k], atol=1e-6, rtol=0), k


def test_ctrl_c_saves_and_resumes(data, tmp_path):
    run = tmp_path / "run"
    cmd = [
        PY,
        "-m",
        "pointlift.cli",
        "train",
        str(data),
        "--out",
        str(run),
        "--steps",
        "100000",
        "--batch",
        "2",
        "--crop",
        "32",
        "--loss",
        "l1",
        "--val-views",
        "1",
        "--workers",
        "0",
        "--no-progress",
        "--save-every",
        "100000",
    ]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    log = run / "log.csv"
    deadline = time.time() + 120
    while time.time() < deadline and not (log.exists() and len(log.read_text().splitlines()) > 3):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    info = json.loads((run / "run.json").read_text())
    assert info["status"] == "interrupted" and info["step"] >= 3
    _, ckpt = _weights(run)
    assert ckpt["step"] == info["step"]
    assert (
        cli(
            [
                "train",
                str(data),
                "--out",
                str(run),
                "--resume",
                "--steps",
                str(info["step"] + 2),
                "--no-progress",
                "--workers",
                "0",
            ]
        )
        == 0
    )
    assert json.loads((run / "run.json").read_text())["step"] == info["step"] + 2


def test_ddp_two_gloo_processes_match_one_process_with_the_whole_batch(data, tmp_path):
    """2 processes x batch 2 (gloo) == 1 process x batch 4: same samples, averaged gradients."""
    train(_cfg(data, tmp_path / "one", steps=3, batch=4))
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [
        PY,
        "-m",
        "torch.distributed.run",
        "--standalone",
        "--nproc_per_node",
        "2",
        "-m",
        "pointlift.cli",
        "train",
        str(data),
        "--out",
        str(tmp_path / "two"),
        "--steps",
        "3",
        "--batch",
        "2",
        "--crop",
        "32",
        "--lr",
        "3e-3",
        "--loss",
        "l1",
        "--val-views",
        "2",
        "--workers",
        "0",
        "--no-progress",
        "--device",
        "cpu",
    ]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    info = json.loads((tmp_path / "two" / "run.json").read_text())
    assert info["world_size"] == 2 and info["step"] == 3
    a, _ = _weights(tmp_path / "one")
    b, _ = _weights(tmp_path / "two")
    for k in a:
        assert torch.allclose(a[k], b[k], atol=1e-5, rtol=0), k


def test_bad_arguments_are_one_line_errors(data, tmp_path, capsys):
    assert cli(["train", str(data), "--out", str(tmp_path / "r"), "--steps", "2", "--crop", "30"]) == 2
    assert "multiple of 8" in capsys.readouterr().err
    assert (
        cli(["train", str(data), "--out", str(tmp_path / "r"), "--steps", "2", "--crop", "32", "--loss", "lpips_alex"])
        == 2
    )
    assert "unknown term" in capsys.readouterr().err
    assert cli(["train", str(data), "--out", str(tmp_path / "r"), "--steps", "2", "--val-subjects", "zed"]) == 2
    assert "zed" in capsys.readouterr().err
    assert cli(["train", str(tmp_path / "nothing"), "--out", str(tmp_path / "r"), "--steps", "2"]) == 2
    assert "manifest.json" in capsys.readouterr().err


def test_init_starts_from_an_onnx_model_or_a_checkpoint(data, tmp_path, capsys):
    """--init loads the shipped ONNX model's weights exactly (its outputs match onnxruntime's), or
    a run's checkpoint; another architecture or a foreign file is one line."""
    import onnxruntime as ort

    from pointlift.nn.arch import build, data_channels
    from pointlift.nn.checkpoint import design_of, init_weights

    shipped = Path(__file__).resolve().parents[1] / "models/default/model.onnx"
    net = build("fast", **design_of(shipped, "fast"))  # the design it records (e.g. its output filter)
    tensors = len(net.state_dict())
    assert init_weights(shipped, net, "fast") == f"model.onnx (fast, {tensors} tensors)"  # all of it, nothing else
    x = torch.rand(1, 3, 64, 64)
    x = torch.cat([x, (torch.rand(1, 1, 64, 64) > 0.3) * 0.8], 1)[:, : data_channels(net)]  # + a code if it reads one
    sess = ort.InferenceSession(str(shipped), providers=["CPUExecutionProvider"])
    for dist in (1.0, 1.7, 4.0):  # a person this far away, for a filter whose sigma follows the distance
        want = run_onnx(sess, x, read_metadata(shipped), dist)  # the graph, then any filter its metadata names
        np.testing.assert_allclose(net(x, dist).detach().numpy(), want.numpy(), atol=1e-5)

    train(_cfg(data, tmp_path / "a", steps=1, lr=1e-12, init=str(shipped)))
    info = json.loads((tmp_path / "a/run.json").read_text())
    assert info["init"].startswith("model.onnx (fast")
    started, _ = _weights(tmp_path / "a")
    for k, v in net.state_dict().items():  # a step of lr 1e-12 leaves the loaded weights
        assert torch.allclose(started[k], v, atol=1e-6), k
    train(_cfg(data, tmp_path / "b", steps=1, init=str(tmp_path / "a/last.pt")))
    assert json.loads((tmp_path / "b/run.json").read_text())["init"].startswith("last.pt (fast")

    with pytest.raises(PointliftError, match="is a 'fast' model, this run trains 'paper'"):
        init_weights(shipped, build("paper"), "paper")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    assert (
        cli(
            [
                "train",
                str(data),
                "--out",
                str(tmp_path / "c"),
                "--steps",
                "1",
                "--crop",
                "32",
                "--init",
                str(tmp_path / "junk.pt"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert err.startswith("pointlift train: error: ") and "junk.pt" in err and "\n" not in err


def test_a_design_with_the_output_filter_trains_and_is_continued(tmp_path, capsys):
    """--arch-kwargs '{"smooth": S}' trains the fast net with its fixed output filter (the design's,
    never stored as weights) on inputs with the splat code it reads coverage from, the export
    records the design and takes RGB, and --init of that model without --arch-kwargs continues it:
    the same filter, the same image; inputs without the code are one line naming a file."""
    import onnxruntime as ort

    from nn_synth import make_dataset

    from pointlift.nn.arch import gaussian3

    data = make_dataset(tmp_path / "code", code=True)
    base = ["train", "--steps", "2", "--crop", "32", "--lr", "1e-2", "--no-progress"]
    design = '{"hidden": 57, "smooth": 1.0}'
    assert cli([*base, str(data), "--out", str(tmp_path / "a"), "--arch-kwargs", design]) == 0
    weights, ckpt = _weights(tmp_path / "a")
    assert ckpt["arch_kwargs"] == {"hidden": 57, "smooth": 1.0}
    assert not any(k.startswith("smooth.") for k in weights)  # nothing of it is trained or stored
    assert cli(["export", str(tmp_path / "a"), "--out", str(tmp_path / "a.onnx")]) == 0
    meta = read_metadata(tmp_path / "a.onnx")
    assert meta["training"]["arch_kwargs"] == {"hidden": 57, "smooth": 1.0}
    assert meta["filter"] == {"sigma": 1.0, "coverage": "splat code"} and meta["input_channels"] == 3
    assert (
        cli([*base, "--lr", "1e-12", str(data), "--out", str(tmp_path / "b"), "--init", str(tmp_path / "a.onnx")]) == 0
    )
    model, ckpt = load_checkpoint(tmp_path / "b", "last")
    assert ckpt["arch_kwargs"] == {"hidden": 57, "smooth": 1.0}
    assert torch.equal(model.smooth.kernel, gaussian3(1.0))
    x = PairDataset(data, None, channels=4)[0]["input"][None]  # RGB + the splat code
    sess = ort.InferenceSession(str(tmp_path / "a.onnx"), providers=["CPUExecutionProvider"])
    want = run_onnx(sess, x, meta)  # the graph on RGB, then the filter over the code's coverage
    with torch.no_grad():
        np.testing.assert_allclose(model(x).numpy(), want.numpy(), atol=1e-4)
    capsys.readouterr()
    no_code = make_dataset(tmp_path / "rgb")
    assert cli([*base, str(no_code), "--out", str(tmp_path / "bad"), "--arch-kwargs", design]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no alpha" in err and "input/" in err, err


def test_splat_code_design_trains_from_an_rgb_run(data, tmp_path, capsys):
    """--arch-kwargs '{"in_ch": 4, "hidden": 44}' trains on RGB + the inputs' splat code, starting
    from an RGB run's weights fitted to it (recorded), and exports a 4-channel model; a dataset
    whose inputs carry no code is one line naming a file."""
    from nn_synth import make_dataset

    code_data = make_dataset(tmp_path / "code", code=True)
    base = ["train", "--steps", "1", "--crop", "32", "--no-progress"]
    assert cli([*base, str(code_data), "--out", str(tmp_path / "rgb")]) == 0  # an RGB model ignores the code
    four = [*base, "--arch-kwargs", '{"in_ch": 4, "hidden": 44}', "--init", str(tmp_path / "rgb/last.pt")]
    assert cli([*four, str(code_data), "--out", str(tmp_path / "c4")]) == 0
    record = json.loads((tmp_path / "c4/run.json").read_text())["init"]
    assert "6 of them fitted" in record and "refitted by least squares" in record  # 64 units narrowed to 44
    assert cli(["export", str(tmp_path / "c4"), "--out", str(tmp_path / "c4.onnx")]) == 0
    assert read_metadata(tmp_path / "c4.onnx")["input_channels"] == 4
    capsys.readouterr()
    assert cli([*four, str(make_dataset(tmp_path / "rgb")), "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no alpha" in err and "input/" in err, err


def test_init_from_an_earlier_design_loads_the_shared_layers(data, tmp_path, capsys):
    """Weights of the fast net without its 1/16 branch load into the design with it (--arch-kwargs
    '{"blocks": 1, "coarse": 3}'): every tensor of the same name and shape, the branch starting
    fresh, the second 1/8 block unused; a tensor of another shape is one line, and so is an unknown
    keyword."""
    from pointlift.nn.arch import build
    from pointlift.nn.checkpoint import init_weights

    assert (
        cli(["train", str(data), "--out", str(tmp_path / "old"), "--steps", "1", "--crop", "32", "--no-progress"]) == 0
    )
    old, _ = _weights(tmp_path / "old")
    net = build("fast", blocks=1, coarse=3)
    assert (
        init_weights(tmp_path / "old/last.pt", net, "fast")
        == "last.pt (fast, 15 tensors; 16 new ones fresh; 4 of the file unused)"
    )
    own = net.state_dict()
    assert [k for k in old if k in own and not torch.equal(old[k], own[k])] == []
    assert {k.split(".")[0] for k in own if k not in old} == {"coarse_in", "coarse", "coarse_out"}
    with pytest.raises(PointliftError, match="tensors of another shape"):
        init_weights(tmp_path / "old/last.pt", build("fast", mid=8), "fast")
    # a run of that design from those weights: recorded, and exported with the stride it needs
    coarse = ["train", str(data), "--steps", "1", "--no-progress", "--arch-kwargs", '{"blocks": 1, "coarse": 3}',
              "--init", str(tmp_path / "old/last.pt")]  # fmt: skip
    assert cli([*coarse, "--out", str(tmp_path / "c"), "--crop", "40"]) == 2
    assert "multiple of 16" in capsys.readouterr().err  # the 1/16 branch doubles the stride
    assert cli([*coarse, "--out", str(tmp_path / "c"), "--crop", "32"]) == 0
    assert "16 new ones fresh" in json.loads((tmp_path / "c/run.json").read_text())["init"]
    assert cli(["export", str(tmp_path / "c"), "--out", str(tmp_path / "c.onnx")]) == 0
    assert read_metadata(tmp_path / "c.onnx")["stride"] == 16
    capsys.readouterr()
    assert (
        cli(
            [
                "train",
                str(data),
                "--out",
                str(tmp_path / "x"),
                "--steps",
                "1",
                "--crop",
                "32",
                "--arch-kwargs",
                '{"depth": 3}',
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert "--arch-kwargs" in err and "depth" in err and "\n" not in err
