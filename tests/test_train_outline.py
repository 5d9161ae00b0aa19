"""`pointlift train --outline W`: the outline term (the L1 over the pixels where the input's splats and
the target's person disagree) hand-checked, reaching training, logged, and its bad weight one line."""

import csv

import pytest
import torch

from nn_synth import make_dataset
from pointlift.cli import main as cli
from pointlift.export import load_checkpoint
from pointlift.nn.losses import outline_loss
from pointlift.train import TrainConfig, train


def test_outline_term_counts_spill_holes_and_their_band_only_and_hand_checked():
    # one row of 6 pixels on a white background: the person covers pixels 2-3 (mask), the splats 1-2
    mask = torch.tensor([[[[0.0, 0.0, 1.0, 1.0, 0.0, 0.0]]]])
    inp = torch.ones(1, 3, 1, 6)
    inp[..., 1:3] = 0.2  # pixel 1 spills past the outline, pixel 3 is a hole
    target = torch.ones(1, 3, 1, 6)
    target[..., 2:4] = 0.4
    assert float(outline_loss(target, target, inp, mask)) == 0.0
    # the raw input, no band: off by 0.8 at the spill pixel, 0.6 at the hole, over 6 pixels x 3 channels
    assert float(outline_loss(inp, target, inp, mask, band=0)) == pytest.approx((0.8 + 0.6) * 3 / 18)
    # an error where splats and person agree (pixels 2 and 5) is not this term's business without a band
    pred = target.clone()
    pred[..., 2] = 0.0
    pred[..., 5] = 0.0
    assert float(outline_loss(pred, target, inp, mask, band=0)) == 0.0
    # a band of 1 widens the region to pixels 0-4: a fringe at pixel 2 counts (off by 0.4), pixel 5 not
    assert float(outline_loss(pred, target, inp, mask, band=1)) == pytest.approx(0.4 * 3 / 18)
    # the background is the dataset's: on black, the white pixels are the splats
    assert float(outline_loss(inp, target, 1 - inp, mask, background=(0.0, 0.0, 0.0))) > 0
    # per image, then the batch mean: an image whose splats match the person adds 0
    agree = torch.cat([inp, (1 - mask) + mask * 0.3 * torch.ones(1, 3, 1, 6)])
    two = [torch.cat([t, t]) for t in (inp, target)]
    one = float(outline_loss(inp, target, inp, mask))
    assert float(outline_loss(*two, agree, torch.cat([mask, mask]))) == pytest.approx(one / 2)


def test_outline_weight_reaches_training_and_is_logged(tmp_path):
    data = make_dataset(tmp_path / "data", subjects=("ann", "bob"), views_per_depth=1)
    base = {"dataset": str(data), "steps": 3, "batch": 2, "crop": 32, "lr": 3e-3, "loss": "l1", "save_every": 3,
            "val_views": 1, "progress": False, "workers": 0, "val_subjects": ["bob"]}  # fmt: skip
    train(TrainConfig(out=str(tmp_path / "off"), **base))
    train(TrainConfig(out=str(tmp_path / "on"), outline=0.5, **base))
    a, _ = load_checkpoint(tmp_path / "off", "last")
    b, _ = load_checkpoint(tmp_path / "on", "last")
    sa, sb = a.state_dict(), b.state_dict()
    assert any(not torch.equal(sa[k], sb[k]) for k in sa)
    with open(tmp_path / "on" / "log.csv") as f:
        rows = list(csv.DictReader(f))
    assert all(float(r["outline"]) > 0 for r in rows)
    assert [float(r["loss"]) for r in rows] == pytest.approx([float(r["l1"]) + 0.5 * float(r["outline"]) for r in rows])


def test_negative_outline_weight_is_one_line(tmp_path, capsys):
    data = make_dataset(tmp_path / "data", views_per_depth=1)
    args = ["train", str(data), "--out", str(tmp_path / "r"), "--steps", "2", "--crop", "32", "--outline", "-1"]
    assert cli([*args, "--no-progress", "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--outline -1" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "r" / "last.pt").exists()
