"""`pointlift eval`: Table 3 per depth (and density) for baseline and model, from the ONNX file; temporal
(flicker) and stereo scores on tracks of generated sequences."""

import json
import shutil

import numpy as np
import onnx
import pytest
import torch
from onnx import TensorProto, helper
from PIL import Image

from nn_synth import DEPTHS, make_dataset
from pointlift.cli import main as cli
from pointlift.data.manifest import Manifest
from pointlift.evaluate import density_key, twarp
from pointlift.model_meta import write_metadata
from pointlift.train import TrainConfig, train


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("ev")
    data = make_dataset(root / "data", views_per_depth=1)
    train(
        TrainConfig(
            dataset=str(data),
            out=str(root / "run"),
            steps=2,
            batch=2,
            crop=32,
            loss="l1",
            val_subjects=["cid"],
            val_views=2,
            progress=False,
            workers=0,
        )
    )
    return data, root / "run"


def test_eval_of_a_run_uses_its_held_out_subjects(setup):
    data, run = setup
    assert cli(["eval", str(data), "--model", str(run), "--no-progress"]) == 0
    result = json.loads((run / "eval.json").read_text())
    assert result["subjects"] == ["cid"] and result["views"] == len(DEPTHS)
    assert result["metrics"] == ["l1", "ssim", "stlpips_alex"]
    groups = ["all"] + [f"{d:g}m" for d in DEPTHS]
    for row in ("baseline", "model", "ratio"):
        assert sorted(result["table"][row]) == sorted(groups)
    for g in groups:
        for m in result["metrics"]:
            b, o, r = (result["table"][row][g][m] for row in ("baseline", "model", "ratio"))
            assert b > 0 and o >= 0 and r == pytest.approx(o / b)
    md = (run / "eval.md").read_text()
    assert "ST-LPIPS (alex)" in md and "LPIPS (alex, ImageNet)" not in md
    assert md.count("baseline (input)") == len(groups) and "| 6m | 1 | model |" in md
    grid = Image.open(run / "grid.png")
    assert grid.width > 3 * 64 and grid.height > len(DEPTHS) * 64
    assert (run / "model.onnx").exists()


def test_eval_of_an_onnx_file_with_subjects_and_view_limit(setup, tmp_path):
    data, run = setup
    onnx = tmp_path / "m.onnx"
    assert cli(["export", str(run), "--out", str(onnx)]) == 0
    out = tmp_path / "ev"
    assert (
        cli(
            [
                "eval",
                str(data),
                "--model",
                str(onnx),
                "--out",
                str(out),
                "--subjects",
                "ann,bob",
                "--views",
                "4",
                "--metrics",
                "l1,ssim",
                "--no-progress",
            ]
        )
        == 0
    )
    result = json.loads((out / "eval.json").read_text())
    assert result["views"] == 4 and set(result["subjects"]) <= {"ann", "bob"}
    assert sorted(result["counts"]) == sorted(["all"] + [f"{d:g}m" for d in DEPTHS])  # one per depth
    assert result["runtime"].startswith("onnxruntime")


def test_eval_errors(setup, tmp_path, capsys):
    data, _ = setup
    assert cli(["eval", str(data), "--model", str(tmp_path / "none.onnx")]) == 2
    assert "no such model" in capsys.readouterr().err
    assert cli(["eval", str(data), "--model", str(tmp_path), "--metrics", "lpipz"]) == 2
    assert "unknown lpipz" in capsys.readouterr().err


def _model(path, node, channels=3):
    """A one-node pointlift model ("input" -> "output") carrying the required metadata."""
    x = helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, channels, None, None])
    y = helper.make_tensor_value_info("output", TensorProto.FLOAT, [1, channels, None, None])
    graph = helper.make_graph(
        [node], "m", [x], [y], initializer=[helper.make_tensor("one", TensorProto.FLOAT, [], [1.0])]
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    meta = {"arch": "fast", "input_name": "input", "output_name": "output", "stride": 4, "input_channels": channels}
    write_metadata(model, meta)
    onnx.save(model, str(path))
    return path


@pytest.fixture(scope="module")
def tracks(humans, tmp_path_factory):
    """Tiny generated datasets: an orbit (one track of 3 frames per depth), stereo pairs, two densities;
    an identity model and an inverting one (1 - x)."""
    root = tmp_path_factory.mktemp("tracks")
    person = str(humans / "anny" / "anny_child.glb")
    common = ["--size", "64", "--depths", "1,2"]
    sets = {
        "orbit": ["--views-per-depth", "3", "--orbit", "0.5"],
        "stereo": ["--views-per-depth", "2", "--stereo", "0.063"],
        "density": ["--views-per-depth", "1", "--points-levels", "10000,30000"],
    }
    out = {}
    for name, flags in sets.items():
        assert cli(["generate", person, "--out", str(root / name), *common, *flags]) == 0
        out[name] = root / name
    out["identity"] = _model(root / "identity.onnx", helper.make_node("Identity", ["input"], ["output"]))
    out["invert"] = _model(root / "invert.onnx", helper.make_node("Sub", ["one", "input"], ["output"]))
    out["identity4"] = _model(root / "identity4.onnx", helper.make_node("Identity", ["input"], ["output"]), 4)
    return out


def _eval(data, model, out, *flags):
    assert (
        cli(
            [
                "eval",
                str(data),
                "--model",
                str(model),
                "--out",
                str(out),
                "--metrics",
                "l1,ssim",
                "--no-progress",
                *flags,
            ]
        )
        == 0
    )
    return json.loads((out / "eval.json").read_text()), (out / "eval.md").read_text()


def test_twarp_by_hand():
    # 1 x 2 pixels; the foreground is the union: pixel 0 in frame t-1, pixel 1 in frame t
    g0 = torch.zeros(3, 1, 2)
    g1 = torch.full((3, 1, 2), 0.5)
    x0 = torch.zeros(3, 1, 2)
    x1 = torch.tensor([[[0.5, 0.25]], [[0.5, 0.25]], [[1.0, 0.5]]])
    m0, m1 = torch.tensor([[[1.0, 0.0]]]), torch.tensor([[[0.0, 0.9]]])
    # |dx - dg| per channel and pixel: [0, .25], [0, .25], [.5, 0] -> mean 1/6
    assert twarp(x0, x1, g0, g1, m0, m1) == pytest.approx(1 / 6)
    only0 = torch.tensor([[[1.0, 0.4]]])  # mask <= 0.5 is background: pixel 0 only
    assert twarp(x0, x1, g0, g1, only0, only0) == pytest.approx(0.5 / 3)
    assert np.isnan(twarp(x0, x1, g0, g1, torch.zeros(1, 1, 2), torch.zeros(1, 1, 2)))
    assert density_key(10000) == "10k" and density_key(300000) == "300k" and density_key(1500) == "1.5k"


def test_density_rows(tracks, setup, tmp_path):
    _, run = setup
    result, md = _eval(tracks["density"], run / "model.onnx", tmp_path / "ev")
    assert result["density"].keys() == {"10k", "30k"}
    assert result["density"]["10k"]["points"] == 10000 and result["density"]["10k"]["views"] == 2
    assert result["counts"]["10k"] == result["counts"]["30k"] == 2 and result["counts"]["all"] == 4
    for g in ("10k", "30k"):
        for m in ("l1", "ssim"):
            b, o, r = (result["table"][row][g][m] for row in ("baseline", "model", "ratio"))
            assert b > 0 and r == pytest.approx(o / b) and result["density"][g]["ratio"][m] == r
    # fewer points, worse input
    assert result["table"]["baseline"]["10k"]["l1"] > result["table"]["baseline"]["30k"]["l1"]
    assert "## Density" in md and "| 10k | 2 | model / baseline |" in md and "## Stereo" not in md
    assert result["summary"]["density"]["30k"]["l1"] == pytest.approx(result["table"]["ratio"]["30k"]["l1"], rel=1e-4)
    assert result["temporal"] == {} and result["stereo"] == {}
    assert not (tmp_path / "ev" / "strip.png").exists()


def test_identity_model_flicker_is_one(tracks, tmp_path):
    result, md = _eval(tracks["orbit"], tracks["identity"], tmp_path / "ev")
    t = result["temporal"]
    assert sorted(t) == ["1m", "2m", "all"] and result["stereo"] == {} and result["density"] == {}
    assert t["all"]["pairs"] == 4 and t["1m"]["pairs"] == 2  # 3 frames per track: 2 consecutive pairs
    for g in t.values():
        assert g["input"] > 0 and g["output"] == g["input"] and g["flicker"] == 1.0
    assert result["summary"]["flicker"] == {"1m": 1.0, "2m": 1.0, "all": 1.0}
    assert "## Temporal (flicker)" in md and "## Density" not in md and "## Stereo" not in md
    strip = Image.open(tmp_path / "ev" / "strip.png")
    assert strip.width > 3 * 64 and strip.height > 3 * 64  # 3 frames x (input, output, target)


def test_four_channel_model_reads_the_splat_code_and_is_scored_on_rgb(tracks, tmp_path, capsys):
    """A 4-channel model gets RGB + the splat code (the inputs' alpha) and is scored on its first
    three output channels; inputs without the code are refused in one line."""
    result, _ = _eval(tracks["orbit"], tracks["identity4"], tmp_path / "ev")
    for g in result["temporal"].values():
        assert g["input"] > 0 and g["output"] == g["input"] and g["flicker"] == 1.0
    assert result["table"]["ratio"]["all"]["l1"] == 1.0
    data = tmp_path / "rgb"
    shutil.copytree(tracks["orbit"], data)
    view = Manifest.load(data).views[0]
    Image.open(data / view.input).convert("RGB").save(data / view.input)  # a dataset of an earlier version
    assert cli(["eval", str(data), "--model", str(tracks["identity4"]), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and view.input in err and "no alpha" in err, err


def test_model_that_outputs_the_target_has_no_flicker(tracks, tmp_path):
    data = tmp_path / "orbit"
    shutil.copytree(tracks["orbit"], data)
    for v in Manifest.load(data).views:  # input = 1 - target, so 1 - x gives the target back
        target = np.asarray(Image.open(data / v.target).convert("RGB"))
        Image.fromarray(255 - target).save(data / v.input)
    result, _ = _eval(data, tracks["invert"], tmp_path / "ev")
    for g in result["temporal"].values():
        assert g["input"] > 0 and g["output"] == pytest.approx(0, abs=1e-6) and g["flicker"] < 1e-4
    assert result["table"]["model"]["all"]["l1"] == pytest.approx(0, abs=1e-6)


def test_stereo_only_for_stereo_datasets(tracks, tmp_path):
    result, md = _eval(tracks["stereo"], tracks["identity"], tmp_path / "ev")
    st = result["stereo"]
    assert sorted(st) == ["1m", "2m", "all"] and result["temporal"] == {}
    assert st["all"]["pairs"] == 4 and st["all"]["input"] > 0 and st["all"]["ratio"] == 1.0
    assert result["summary"]["stereo"]["all"] == 1.0 and "flicker" not in result["summary"]
    assert "## Stereo" in md and "## Temporal" not in md
    assert (tmp_path / "ev" / "strip.png").exists()


def test_views_keep_whole_tracks(tracks, tmp_path):
    # 4 stereo pairs over 2 depths: 3 views -> two whole pairs, one per depth
    result, _ = _eval(tracks["stereo"], tracks["identity"], tmp_path / "st", "--views", "3")
    assert result["views"] == 4 and result["counts"]["1m"] == result["counts"]["2m"] == 2
    assert result["stereo"]["1m"]["pairs"] == result["stereo"]["2m"]["pairs"] == 1
    # orbit tracks of 3 frames: 2 views -> the whole first track
    result, _ = _eval(tracks["orbit"], tracks["identity"], tmp_path / "or", "--views", "2")
    assert result["views"] == 3 and sorted(result["temporal"]) == ["1m", "all"]
    assert result["temporal"]["all"]["pairs"] == 2


def test_baseline_scores_are_computed_once_per_dataset(tracks, tmp_path):
    """The raw input's scores are kept in DATASET/baseline_scores.json and read back by the next
    evaluation (whatever the model); a changed manifest starts afresh."""
    import shutil

    from pointlift.evaluate import BASELINE_CACHE

    data = tmp_path / "density"
    shutil.copytree(tracks["density"], data)
    first, _ = _eval(data, tracks["identity"], tmp_path / "a")
    cache = json.loads((data / BASELINE_CACHE).read_text())
    assert len(cache["scores"]) == 2 * 4  # two metrics of four views
    assert cache["key"].endswith(":64x64")  # the size scored: any stride that divides 64 reads them
    # the next evaluation reads them: a planted value comes back as the baseline
    planted = {k: (0.5 if k.startswith("l1:") else v) for k, v in cache["scores"].items()}
    (data / BASELINE_CACHE).write_text(json.dumps({**cache, "scores": planted}))
    second, _ = _eval(data, tracks["invert"], tmp_path / "b")
    assert second["table"]["baseline"]["all"]["l1"] == 0.5
    assert second["table"]["baseline"]["all"]["ssim"] == first["table"]["baseline"]["all"]["ssim"]
    # another manifest (another dataset in the same folder): computed again
    manifest = json.loads((data / "manifest.json").read_text())
    manifest["seed"] = 99
    (data / "manifest.json").write_text(json.dumps(manifest))
    third, _ = _eval(data, tracks["identity"], tmp_path / "c")
    assert third["table"]["baseline"]["all"]["l1"] == pytest.approx(first["table"]["baseline"]["all"]["l1"])
