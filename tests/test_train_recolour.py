"""`pointlift train --recolour P`: channel orders of the crops, training with them, errors."""

import pytest
import torch

from nn_synth import make_dataset, run_weights
from pointlift.cli import main as cli
from pointlift.data.dataset import CHANNEL_ORDERS, PARTNER_KEYS, SHIFT_KEY, CropStream, PairDataset
from pointlift.train import TrainConfig, train


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("recolour") / "data", subjects=("ann", "bob"), pairs=True, code=True)


def test_recoloured_crops_are_the_same_crops_in_another_channel_order(data):
    pairs = PairDataset(data, ["ann", "bob"], first_frames=True, channels=4)
    plain = CropStream(pairs, 32, seed=5, partners=True, shift=8)
    mixed = CropStream(pairs, 32, seed=5, partners=True, shift=8, recolour=0.5)
    images = ("input", "target", PARTNER_KEYS["input"], PARTNER_KEYS["target"], SHIFT_KEY)
    changed = 0
    for k in range(120):
        a, b = plain[k], mixed[k]
        assert torch.equal(a["mask"], b["mask"]) and torch.equal(a[PARTNER_KEYS["mask"]], b[PARTNER_KEYS["mask"]])
        assert torch.equal(a["input"][3:], b["input"][3:])  # the splat code is not a colour
        if all(torch.equal(a[key], b[key]) for key in images):
            continue
        changed += 1
        # one order for every image of the sample: the crops themselves are those of the plain stream
        order = next(o for o in CHANNEL_ORDERS if torch.equal(a["target"][list(o)], b["target"]))
        for key in images:
            assert torch.equal(a[key][list(order)], b[key][:3]), key
    assert 35 <= changed <= 85  # about half of 120
    # white (the background) stays white under every order
    white = torch.ones(3, 2, 2)
    assert all(torch.equal(white[list(o)], white) for o in CHANNEL_ORDERS)
    every = CropStream(pairs, 32, seed=5, recolour=1.0)
    assert all(
        not torch.equal(plain[k]["target"], every[k]["target"])
        for k in range(20)
        if plain[k]["target"].std(0).max() > 0
    )


def test_recolour_reaches_training_the_metadata_and_checks_its_range(data, tmp_path, capsys):
    base = {"dataset": str(data), "out": "", "steps": 3, "batch": 2, "crop": 32, "lr": 3e-3, "loss": "l1",
            "save_every": 3, "val_views": 2, "progress": False, "workers": 0, "val_subjects": ["bob"]}  # fmt: skip
    train(TrainConfig(**{**base, "out": str(tmp_path / "off")}))
    train(TrainConfig(**{**base, "out": str(tmp_path / "on"), "recolour": 1.0}))
    a, _ = run_weights(tmp_path / "off")
    b, _ = run_weights(tmp_path / "on")
    assert any(not torch.equal(a[k], b[k]) for k in a)
    assert cli(["export", str(tmp_path / "on"), "--out", str(tmp_path / "m.onnx")]) == 0
    from pointlift.model_meta import read_metadata

    assert read_metadata(tmp_path / "m.onnx")["training"]["recolour"] == 1.0
    args = ["train", str(data), "--out", str(tmp_path / "r"), "--steps", "2", "--no-progress", "--workers", "0"]
    assert cli([*args, "--recolour", "1.5"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--recolour 1.5" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "r" / "last.pt").exists()
