"""scripts/train_default.sh end to end at a tiny size (TINY=1): varied pairs, the four evaluation
sets, training with the temporal term and a monitored test curve, export, evaluation and the
model card. It proves the pipeline that makes the shipped model, not the model."""

import json
import os
import subprocess
from pathlib import Path

import onnx

REPO = Path(__file__).resolve().parents[1]


def test_tiny_run_of_the_default_model_script(tmp_path, humans):
    env = {
        **os.environ,
        "TINY": "1",
        "OUT": str(tmp_path / "model"),
        "WORK": str(tmp_path / "work"),
        "POINTLIFT_HUMANS": str(humans),
        "OUTLINE": "2",  # knobs set away from their defaults, so that their way to train and the card is tested
        "SHIFT": "3",
    }
    proc = subprocess.run(
        ["bash", "scripts/train_default.sh"], cwd=REPO, env=env, capture_output=True, text=True, timeout=900
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    card = (tmp_path / "model/MODEL_CARD.md").read_text()
    for section in (
        "## Acceptance",
        "## Every density",
        "## Orbit",
        "## Walking person",
        "## Stereo",
        "validation predict",
    ):
        assert section in card, section
    assert "| 10k points: ST-LPIPS model / input |" in card and "| flicker, orbit 0.5°/frame, 1m |" in card
    assert (
        "--points-range 10000,300000" in card
        and "--temporal 0.5 --outline 2 --shift 3 --recolour 0.5" in card
        and "--init models/default/model.onnx" in card
    )
    assert str(humans) not in card  # the data root is written as $HUMANS
    assert str(tmp_path) not in card and "--out $OUT/model.onnx" in card  # so is an output folder elsewhere
    assert (
        "`HUMANS=../shared/data/humans` (the data root), `WORK=.cache/train_default` and `OUT=models/default`" in card
    )
    meta = {p.key: p.value for p in onnx.load(str(tmp_path / "model/model.onnx")).metadata_props}
    summary = json.loads(meta["pointlift.eval"])
    assert set(summary["density"]) == {"10k", "30k", "100k", "300k"}
    assert set(summary["sets"]) == {"orbit", "walk", "stereo"} and "1m" in summary["sets"]["orbit"]["flicker"]
    run = next((tmp_path / "work").glob("run_fast_*"))
    info = json.loads((run / "run.json").read_text())
    assert info["init"].startswith("model.onnx (fast") and info["config"]["temporal"] == 0.5
    # the run's design, recorded in the model for `train --init` to continue
    assert json.loads(meta["pointlift.training"])["arch_kwargs"] == info["config"]["arch_kwargs"]
    assert info["config"]["outline"] == 2 and "outline term × 2" in card
    assert info["config"]["shift"] == 3 and "shift term × 3" in card
    assert info["config"]["recolour"] == 0.5 and "50% of the crops with their RGB channels" in card
    assert set(info["monitor_subjects"]).isdisjoint(info["train_subjects"] + info["val_subjects"])
    # validation and test people are scored on cameras of their own at the four densities, best.pt on the ratio
    assert info["val_data"].endswith("val-density") and info["monitor_data"].endswith("density")
    assert {v.split("_d")[0] for v in info["val_views"]} <= set(info["val_subjects"])
    assert info["val_score"] == "density_ratio"
    # the shipped model the run starts from is scored first: the curve's step 0
    assert info["best_step"] >= 0 and info["init_scores"]["val"] > 0 and "| 0 | " in card
    assert {v.rsplit("_p", 1)[1] for v in info["val_views"]} == {"10000", "30000", "100000", "300000"}
    assert (
        "--val-data $WORK/eval_64_1/val-density" in card
        and "| step | validation / input | test people / input |" in card
    )
    # a walking person made by `pointlift human` trains beside the shared people, its pairs two
    # frames of a walk a step apart
    assert "walker0" in info["train_subjects"] and "walking people: 1 made by" in card
    walk = json.loads((run.parent / "walk_64_1_1" / "manifest.json").read_text())["views"]
    assert len(walk) == 8 and all(b["time"] > a["time"] for a, b in zip(walk[::2], walk[1::2], strict=True))
    for name in ("eval-orbit", "eval-walk", "eval-stereo"):
        assert (run / name / "eval.json").exists() and (run / name / "strip.png").exists()
    assert "temporal" in json.loads((run / "eval-orbit/eval.json").read_text())
    assert "stereo" in json.loads((run / "eval-stereo/eval.json").read_text())
