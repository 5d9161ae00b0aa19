"""`pointlift train --shift W`: the term's values, the shifted windows, training, resume, errors."""

import pytest
import torch

from nn_synth import small_train_config, log_rows, make_dataset, run_weights
from pointlift.cli import main as cli
from pointlift.data.dataset import SHIFT_KEY, CropStream, PairDataset
from pointlift.nn.arch import FastNet
from pointlift.nn.losses import shift_loss
from pointlift.train import train


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("shift") / "data", subjects=("ann", "bob", "cid"), views_per_depth=1)


def _cfg(data, out, **kw):
    return small_train_config(data, out, **{"crop": 48, **kw})


def test_shift_term_is_zero_for_a_moved_image_and_hand_checked_otherwise():
    img = torch.rand(1, 3, 12, 12)
    window = img[..., :8, :8]
    for dy, dx in ((1, 2), (3, 0), (0, 4)):
        moved = img[..., dy : dy + 8, dx : dx + 8]  # moved[i, j] == window[i + dy, j + dx]
        assert float(shift_loss(window, moved, torch.tensor([[dy, dx]]), margin=0)) == 0.0
    # the other sign: the second window starts before the first
    assert float(shift_loss(img[..., 2:10, 3:11], img[..., :8, :8], torch.tensor([[-2, -3]]), margin=0)) == 0.0
    # a still output while the content moves by one column: the mean of |column j - column j + 1| over the overlap
    a = torch.zeros(1, 1, 3, 4)  # three equal rows
    a[..., 2] = 1.0
    assert float(shift_loss(a, a, torch.tensor([[0, 1]]), margin=0)) == pytest.approx(2 / 3)  # 3 overlap pixels
    # the margin leaves out each window's border; no overlap left adds 0; the batch mean of the samples
    assert float(shift_loss(a, a, torch.tensor([[0, 1]]), margin=1)) == 1.0  # row 1, pixel 1 vs 2, is all that is left
    b = torch.zeros(1, 1, 3, 6)
    b[..., 2] = 1.0
    assert float(shift_loss(b, b, torch.tensor([[0, 1]]), margin=1)) == pytest.approx(2 / 3)  # row 1, pixels 1-3 vs 2-4
    assert float(shift_loss(b, b, torch.tensor([[0, 5]]), margin=1)) == 0.0
    two = torch.cat([b, b])
    assert float(shift_loss(two, two, torch.tensor([[0, 1], [0, 0]]), margin=1)) == pytest.approx(1 / 3)


def test_the_fast_net_depends_on_its_grid_until_trained_not_to():
    torch.manual_seed(0)
    img = torch.rand(1, 3, 80, 80)
    net = FastNet().eval()  # the zero-initialised output: the identity, translation-equivariant
    shift = torch.tensor([[3, 5]])
    a, b = img[..., :64, :64], img[..., 3:67, 5:69]
    with torch.no_grad():
        assert float(shift_loss(net(a), net(b), shift, margin=0)) == pytest.approx(0.0, abs=1e-7)
        torch.nn.init.normal_(net.out.weight, std=0.05)  # any edit: its 8x8 cells show
        off_grid = float(shift_loss(net(a), net(b), shift))
        # moved by whole cells the net is equivariant again, but for the zero padding past the margin
        whole = float(shift_loss(net(a), net(img[..., 8:72, 8:72]), torch.tensor([[8, 8]])))
        assert off_grid > 1e-3 and whole < off_grid / 20


def test_shifted_windows_leave_the_crops_alone_and_hold_their_displacement(data):
    pairs = PairDataset(data, ["ann"])
    with_shift, alone = CropStream(pairs, 48, seed=3, shift=8), CropStream(pairs, 48, seed=3)
    seen = set()
    for k in range(24):
        s, t = with_shift[k], alone[k]
        for key in ("input", "target", "mask"):
            assert torch.equal(s[key], t[key])  # the crop does not depend on the shifted window
        dy, dx = (int(v) for v in s["shift"])
        assert (dy % 8, dx % 8) != (0, 0) and max(abs(dy), abs(dx)) < 8
        x, moved = s["input"], s[SHIFT_KEY]
        h, w = x.shape[-2:]
        overlap = moved[:, max(0, -dy) : h - max(0, dy), max(0, -dx) : w - max(0, dx)]
        assert torch.equal(overlap, x[:, max(0, dy) : h + min(0, dy), max(0, dx) : w + min(0, dx)]), k
        seen.add((dy > 0, dx > 0))
    assert len(seen) == 4  # every sign of the displacement occurs


def test_shift_weight_changes_training_and_resumes_exactly(data, tmp_path):
    train(_cfg(data, tmp_path / "off", steps=4))
    train(_cfg(data, tmp_path / "on", steps=4, shift=3.0))
    a, _ = run_weights(tmp_path / "off")
    b, _ = run_weights(tmp_path / "on")
    assert any(not torch.equal(a[k], b[k]) for k in a)  # the term reaches the gradient
    rows = log_rows(tmp_path / "on")
    assert "shift" not in log_rows(tmp_path / "off")[0]
    assert float(rows[0]["shift"]) == 0.0  # the zero-initialised net starts equivariant
    assert any(float(r["shift"]) > 0 for r in rows[1:])
    assert [float(r["loss"]) for r in rows] == pytest.approx([float(r["l1"]) + 3 * float(r["shift"]) for r in rows])
    # the image loss sees the same crops: step 1 (before any update) logs the same l1 with and without the term
    assert float(rows[0]["l1"]) == pytest.approx(float(log_rows(tmp_path / "off")[0]["l1"]))
    with pytest.raises(KeyboardInterrupt):
        train(_cfg(data, tmp_path / "split", steps=4, shift=3.0), stop_at=2)
    train(_cfg(data, tmp_path / "split", steps=4, shift=3.0), resume=True)
    c, cc = run_weights(tmp_path / "split")
    assert cc["step"] == 4 and all(torch.equal(b[k], c[k]) for k in b)


def test_bad_shift_settings_are_one_line_errors(data, tmp_path, capsys):
    base = [str(data), "--out", str(tmp_path / "r"), "--steps", "2", "--no-progress", "--workers", "0"]
    cases = [
        (["--crop", "48", "--shift", "-1"], "--shift -1"),
        (["--crop", "64", "--shift", "1"], "crop 64 + shift 8 is larger than the images"),  # 64² views
    ]
    for args, message in cases:
        assert cli(["train", *base, *args]) == 2, args
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "r" / "last.pt").exists()
