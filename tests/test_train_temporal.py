"""`pointlift train --temporal W` (pairs of nearby frames) and `--monitor-subjects` (a second,
never-chosen-on validation curve): the term's values, the paired crops, training, resume, errors."""

import json
import os
import subprocess
import sys

import pytest
import torch

from nn_synth import log_rows, make_dataset, run_weights, small_train_config
from pointlift.cli import main as cli
from pointlift.data.dataset import PARTNER_KEYS, CropStream, PairDataset
from pointlift.nn.losses import temporal_loss
from pointlift.train import train


@pytest.fixture(scope="module")
def paired(tmp_path_factory):
    return make_dataset(
        tmp_path_factory.mktemp("pairs") / "data", subjects=("ann", "bob", "cid", "dan"), views_per_depth=1, pairs=True
    )


def _cfg(data, out, **kw):
    return small_train_config(data, out, **kw)


def test_temporal_term_is_zero_for_an_identity_on_consistent_motion_and_hand_checked_otherwise():
    g = torch.rand(2, 3, 8, 8)
    g_b = torch.roll(g, 2, dims=-1)  # the target moves; the identity's output moves with it
    m = (torch.rand(2, 1, 8, 8) > 0.5).float()
    assert float(temporal_loss(g, g_b, g, g_b, m, torch.roll(m, 2, dims=-1))) == 0.0
    # a still output while the target changes by 0.5 in one channel at one pixel of the union of masks
    a = torch.zeros(1, 2, 1, 2)
    b = a.clone()
    b[0, 0, 0, 1] = 0.5
    mask_a = torch.tensor([[[[1.0, 0.0]]]])
    mask_b = torch.tensor([[[[0.0, 1.0]]]])
    # foreground = both pixels x 2 channels = 4 values; one of them is off by 0.5
    assert float(temporal_loss(a, a, a, b, mask_a, mask_b)) == pytest.approx(0.5 / 4)
    # outside the union of the masks nothing counts; a sample without a partner counts nowhere
    assert float(temporal_loss(a, a, a, b, mask_a, mask_a)) == 0.0
    assert float(temporal_loss(a, a, a, b, mask_a, mask_b, torch.tensor([0.0]))) == 0.0
    # per sample, then the batch mean: a second, partnerless sample halves it
    two = [torch.cat([t, t]) for t in (a, a, a, b, mask_a, mask_b)]
    assert float(temporal_loss(*two, torch.tensor([1.0, 0.0]))) == pytest.approx(0.5 / 4 / 2)


def test_tracks_count_once_and_partner_crops_share_the_window_and_the_flip(paired):
    every = PairDataset(paired, ["ann"])
    firsts = PairDataset(paired, ["ann"], first_frames=True)
    assert len(every) == 2 * len(firsts) and not any(v.id.endswith("_b") for v in firsts.views)
    assert all(firsts.partner_of(i).id == firsts.views[i].id + "_b" for i in range(len(firsts)))
    with_b = CropStream(firsts, 32, seed=3, partners=True)
    alone = CropStream(firsts, 32, seed=3)
    flips = set()
    for k in range(12):
        s, t = with_b[k], alone[k]
        for key in ("input", "target", "mask"):
            assert torch.equal(s[key], t[key])  # frame a's crop does not depend on the partner
        assert s["paired"] == 1.0
        # frame b is frame a moved 2 px right: the same window shows it moved, or mirrored moved left
        a, b = s["target"], s[PARTNER_KEYS["target"]]
        same = torch.equal(b[..., 2:], a[..., :-2])
        mirrored = torch.equal(b[..., :-2], a[..., 2:])
        assert same or mirrored, k
        flips.add(mirrored and not same)
    assert flips == {True, False}  # both orientations occur, always shared by the two frames


def test_temporal_weight_changes_training_and_resumes_exactly_with_a_monitor(paired, tmp_path):
    kw = {"steps": 6, "temporal": 2.0, "monitor_subjects": ["dan"]}
    off = train(_cfg(paired, tmp_path / "off", steps=6, monitor_subjects=["dan"]))
    on = train(_cfg(paired, tmp_path / "on", **kw))
    a, _ = run_weights(tmp_path / "off")
    b, _ = run_weights(tmp_path / "on")
    assert any(not torch.equal(a[k], b[k]) for k in a)  # the term reaches the gradient
    rows = log_rows(tmp_path / "on")
    assert "temporal" not in log_rows(tmp_path / "off")[0]
    assert all(float(r["temporal"]) > 0 for r in rows)
    # the logged loss is the image loss plus W x the term
    assert [float(r["loss"]) for r in rows] == pytest.approx([float(r["l1"]) + 2 * float(r["temporal"]) for r in rows])
    # epochs count a track once; the monitor person is neither trained on nor validated on
    assert on["train_views"] == 2 * 4 and on["train_subjects"] == ["ann", "cid"]
    assert on["monitor_subjects"] == ["dan"] and all(v.startswith("dan_") for v in on["monitor_views"])
    assert not any(v.endswith("_b") for v in on["val_views"] + on["monitor_views"])
    assert on["monitor_baseline"] > 0 and off["monitor_baseline"] == on["monitor_baseline"]
    scored = [r for r in rows if r["val_stlpips_alex"]]
    assert [int(r["step"]) for r in scored] == [2, 4, 6] and all(float(r["monitor_stlpips_alex"]) > 0 for r in scored)
    # best.pt is chosen on validation alone
    best = min(scored, key=lambda r: float(r["val_stlpips_alex"]))
    assert on["best_step"] == int(best["step"])
    assert (tmp_path / "on" / "loss.png").stat().st_size > 1000
    # resume: stopped half-way, continued, the same weights as straight through
    with pytest.raises(KeyboardInterrupt):
        train(_cfg(paired, tmp_path / "split", **kw), stop_at=3)
    train(_cfg(paired, tmp_path / "split", steps=6), resume=True)
    c, cc = run_weights(tmp_path / "split")
    assert cc["step"] == 6
    for k in b:
        assert torch.equal(b[k], c[k]), k
    assert [r["temporal"] for r in log_rows(tmp_path / "split")] == [r["temporal"] for r in rows]
    assert json.loads((tmp_path / "split" / "run.json").read_text())["config"]["temporal"] == 2.0


def test_bad_combinations_are_one_line_errors(paired, tmp_path, capsys):
    lone = make_dataset(tmp_path / "lone", views_per_depth=1)
    base = ["--out", str(tmp_path / "r"), "--steps", "2", "--crop", "32", "--no-progress", "--workers", "0"]
    cases = [
        ([str(lone), "--temporal", "1"], "--pair-step 2"),
        ([str(paired), "--temporal", "-1"], "--temporal -1"),
        ([str(paired), "--monitor-subjects", "zed"], "--monitor-subjects: no subject(s) zed"),
        ([str(paired), "--val-subjects", "bob", "--monitor-subjects", "bob,dan"], "overlap (bob)"),
        ([str(paired), "--val-subjects", "bob", "--monitor-subjects", "ann,cid,dan"], "no subjects left"),
    ]
    for args, message in cases:
        assert cli(["train", *args, *base]) == 2, args
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "r" / "last.pt").exists()


def test_ddp_two_gloo_processes_match_one_process_with_the_temporal_term(paired, tmp_path):
    """2 processes x batch 2 == 1 process x batch 4 with --temporal: the pairs shard with their samples."""
    train(_cfg(paired, tmp_path / "one", steps=2, batch=4, temporal=1.0))
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2", "-m"]
    cmd += ["pointlift.cli", "train", str(paired), "--out", str(tmp_path / "two"), "--steps", "2", "--batch", "2"]
    cmd += ["--crop", "32", "--lr", "3e-3", "--loss", "l1", "--val-views", "2", "--val-subjects", "bob"]
    cmd += ["--save-every", "2", "--temporal", "1", "--workers", "0", "--no-progress", "--device", "cpu"]
    res = subprocess.run(cmd, env={**os.environ, "OMP_NUM_THREADS": "1"}, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    a, _ = run_weights(tmp_path / "one")
    b, _ = run_weights(tmp_path / "two")
    # Adam's first steps are about lr x sign(g): where a gradient is near eps, the all-reduce's other order of
    # sums moves a weight by a few 1e-5 on some CPUs (3.5e-5 seen); pairs sharded apart from their samples
    # would move them by the order of lr (3e-3)
    for k in a:
        assert torch.allclose(a[k], b[k], atol=1e-4, rtol=0), k
    assert [float(r["temporal"]) for r in log_rows(tmp_path / "one")] == pytest.approx(
        [float(r["temporal"]) for r in log_rows(tmp_path / "two")], rel=1e-5
    )
