"""What `pointlift train` chooses best.pt on: `density_ratio` (the model card's density table averaged
over the densities), on the validation people's own dataset with `--val-data` and the test people's
with `--monitor-data`; how views are spread over depths and densities; errors."""

import json

import numpy as np
import pytest

from nn_synth import log_rows, make_dataset, small_train_config
from pointlift.cli import main as cli
from pointlift.data.dataset import PairDataset, spread_over_depths
from pointlift.train import train
from pointlift.validation import density_ratio, ratio_curve

LEVELS = (1000, 3000, 10000, 30000)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("val")
    return {
        "train": make_dataset(root / "train", subjects=("ann", "bob", "cid", "dan"), views_per_depth=1),
        "val": make_dataset(root / "val", subjects=("bob",), views_per_depth=1, levels=LEVELS, seed=1),
        "test": make_dataset(root / "test", subjects=("dan",), views_per_depth=1, levels=LEVELS, seed=2),
    }


def _cfg(data, out, **kw):
    return small_train_config(data["train"], out, **{"val_views": 8, "monitor_subjects": ["dan"], **kw})


def test_density_ratio_is_the_mean_over_densities_of_the_density_tables_ratio():
    # two densities: (1 + 3) / (2 + 2) at 10 k and 1 / 4 at 30 k; each density weighs the same
    assert density_ratio([1, 3, 1], [2, 2, 4], [10_000, 10_000, 30_000]) == pytest.approx((1.0 + 0.25) / 2)
    # no levels (training pairs, each view its own density): the mean of per-view ratios
    assert density_ratio([1, 3], [2, 2], [None, None]) == pytest.approx((0.5 + 1.5) / 2)
    assert density_ratio([1, 3], [2, 2], [12_345, 23_456]) == pytest.approx((0.5 + 1.5) / 2)
    # a raw mean would weigh the 10 k views' large scores most; this does not
    assert density_ratio([4, 0.1], [8, 0.1], [10_000, 300_000]) == pytest.approx(0.75)
    assert np.isnan(density_ratio([], [], []))


def test_views_spread_over_depths_and_densities_when_the_dataset_has_levels(data):
    views = PairDataset(data["val"]).views  # 1 person x 4 depths x 1 camera x 4 levels
    by_depth = [views[i] for i in spread_over_depths(views, 4)]
    by_both = [views[i] for i in spread_over_depths(views, 4, levels=True)]
    assert len({v.depth for v in by_depth}) == 4 and len({v.depth for v in by_both}) == 4
    # by depth alone, four views show the first level in id order of each depth; with levels, all four
    assert len({v.points for v in by_depth}) == 1
    assert sorted(v.points for v in by_both) == sorted(LEVELS)
    assert sorted(spread_over_depths(views, 16, levels=True)) == list(range(16))


def test_a_pick_of_one_view_per_depth_and_density_shows_every_person_at_each(tmp_path):
    # 3 people x 4 depths x 4 levels: 16 views, one per (depth, density), used to show the
    # alphabetically first person alone; each depth's and each density's views now show all three
    views = PairDataset(
        make_dataset(tmp_path / "d", subjects=("ann", "bob", "cid"), views_per_depth=1, levels=LEVELS)
    ).views
    picked = [views[i] for i in spread_over_depths(views, 16, levels=True)]
    assert len({(v.depth, v.points) for v in picked}) == 16
    for key in ("depth", "points"):
        for value in {getattr(v, key) for v in picked}:
            assert {v.subject for v in picked if getattr(v, key) == value} == {"ann", "bob", "cid"}, (key, value)


def test_validation_and_monitor_on_their_own_datasets_choose_best_on_the_ratio_and_resume(data, tmp_path):
    info = train(_cfg(data, tmp_path / "r", val_data=str(data["val"]), monitor_data=str(data["test"])))
    assert info["val_score"] == "density_ratio"
    assert info["val_data"] == str(data["val"].resolve()) and info["monitor_data"] == str(data["test"].resolve())
    assert all(v.startswith("bob_") and "_p" in v for v in info["val_views"]) and len(info["val_views"]) == 8
    assert all(v.startswith("dan_") and "_p" in v for v in info["monitor_views"])
    assert {v.rsplit("_p", 1)[1] for v in info["val_views"]} == {str(p) for p in LEVELS}
    assert len(info["val_inputs"]) == 8 and info["val_baseline"] == pytest.approx(np.mean(info["val_inputs"]))
    assert info["train_subjects"] == ["ann", "cid"]
    rows = log_rows(tmp_path / "r")
    scored = [r for r in rows if r["val_ratio"]]
    assert [int(r["step"]) for r in scored] == [2, 4]
    assert all(float(r["monitor_ratio"]) > 0 and float(r["monitor_stlpips_alex"]) > 0 for r in scored)
    best = min(scored, key=lambda r: float(r["val_ratio"]))
    assert info["best_step"] == int(best["step"]) and info["best_val"] == pytest.approx(float(best["val_ratio"]))
    assert ratio_curve(rows, info, "monitor") == [(int(r["step"]), float(r["monitor_ratio"])) for r in scored]
    # a resume reads the inputs' scores back and keeps the log's columns
    train(_cfg(data, tmp_path / "r", steps=6), resume=True)
    again = json.loads((tmp_path / "r" / "run.json").read_text())
    assert again["val_inputs"] == info["val_inputs"] and again["step"] == 6
    assert list(log_rows(tmp_path / "r")[-1]) == list(rows[0]) and log_rows(tmp_path / "r")[-1]["val_ratio"]


def test_the_weights_a_run_starts_from_are_scored_at_step_0_and_kept_when_nothing_beats_them(data, tmp_path):
    kw = {"val_data": str(data["val"]), "monitor_data": str(data["test"])}
    train(_cfg(data, tmp_path / "a", **kw))
    # lr 0: the weights never move, so no validation beats step 0 and best.pt stays the start
    info = train(_cfg(data, tmp_path / "b", init=str(tmp_path / "a" / "last.pt"), lr=0.0, **kw))
    start = info["init_scores"]
    assert start["val"] > 0 and start["monitor"] > 0 and info["best_step"] == 0
    rows = log_rows(tmp_path / "b")
    assert all(float(r["val_ratio"]) == pytest.approx(start["val"]) for r in rows if r["val_ratio"])
    curve = ratio_curve(rows, info, "monitor")
    assert curve[0] == (0, start["monitor"]) and [s for s, _ in curve] == [0, 2, 4]


def test_a_log_from_before_the_ratio_gives_its_curve_over_the_baseline():
    rows = [{"step": "2", "val_stlpips_alex": "0.3"}, {"step": "3", "val_stlpips_alex": ""}]
    assert ratio_curve(rows, {"val_baseline": 0.6}, "val") == [(2, pytest.approx(0.5))]
    assert ratio_curve(rows, {}, "monitor") == []


def test_a_scoring_dataset_that_shows_training_people_or_other_splats_is_a_one_line_error(data, tmp_path, capsys):
    other = make_dataset(tmp_path / "other", subjects=("bob",), views_per_depth=1, levels=LEVELS)
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["splat"]["scale"] = 2.0
    (other / "manifest.json").write_text(json.dumps(manifest))
    base = ["--out", str(tmp_path / "r"), "--steps", "2", "--crop", "32", "--no-progress", "--workers", "0"]
    base += ["--val-subjects", "bob", "--monitor-subjects", "dan"]
    cases = [
        (["--val-data", str(data["test"])], "--val-data: shows dan"),
        (["--monitor-data", str(data["val"])], "--monitor-data: shows bob"),
        (["--val-data", str(data["train"])], "--val-data: shows ann, cid, dan"),
        (["--val-data", str(other)], "--val-data: rendered with other splat parameters"),
        (["--val-data", str(tmp_path / "nowhere")], "nowhere"),
    ]
    for args, message in cases:
        assert cli(["train", str(data["train"]), *base, *args]) == 2, args
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "r" / "last.pt").exists()
