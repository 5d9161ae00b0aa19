"""Joining datasets: one manifest over both parts' PNGs (symlinks), refusals in one line."""

import json
import subprocess
import sys

from nn_synth import make_dataset
from pointlift.cli import main
from pointlift.data.dataset import PairDataset
from pointlift.data.manifest import Manifest


def test_join_lists_every_view_and_links_the_same_files(tmp_path):
    a = make_dataset(tmp_path / "still", subjects=("ann", "bob"), pairs=True)
    b = make_dataset(tmp_path / "walking", subjects=("cid",), seed=1, pairs=True)
    assert main(["join", str(a), str(b), "--out", str(tmp_path / "all")]) == 0
    joined, ma, mb = (Manifest.load(tmp_path / n) for n in ("all", "still", "walking"))
    assert [v.id for v in joined.views] == [v.id for v in ma.views + mb.views]
    assert [s.name for s in joined.subjects] == ["ann", "bob", "cid"]
    for folder, m in ((a, ma), (b, mb)):
        for v in m.views:
            for rel in (v.input, v.target, v.mask):
                link = tmp_path / "all" / rel
                assert link.is_symlink() and not link.readlink().is_absolute()  # the folders may move together
                assert link.read_bytes() == (folder / rel).read_bytes()
    # training reads it like any dataset, partners (frame b) included
    pairs = PairDataset(tmp_path / "all", ["bob", "cid"], first_frames=True)
    assert {v.subject for v in pairs.views} == {"bob", "cid"}
    assert all(pairs.partner_of(i) is not None for i in range(len(pairs)))
    assert pairs[0]["input"].shape[0] == 3
    # re-running changes nothing; split works on the result
    before = (tmp_path / "all" / "manifest.json").read_bytes()
    assert main(["join", str(a), str(b), "--out", str(tmp_path / "all")]) == 0
    assert (tmp_path / "all" / "manifest.json").read_bytes() == before
    assert main(["split", str(tmp_path / "all"), "--test", "cid"]) == 0
    assert {v.subject for v in Manifest.load(tmp_path / "all.test").views} == {"cid"}


def test_join_refuses_parts_drawn_differently_or_sharing_a_person(tmp_path):
    a = make_dataset(tmp_path / "a", subjects=("ann",))
    same_person = make_dataset(tmp_path / "b", subjects=("ann",), seed=1)
    other_size = make_dataset(tmp_path / "c", subjects=("cid",), size=32)
    cases = (
        ([a, same_person], "person 'ann'"),
        ([a, other_size], "size differs"),
        ([a], "at least two"),
        ([a, other_size, tmp_path / "nowhere"], "nowhere"),
    )
    for parts, problem in cases:
        r = subprocess.run(
            [sys.executable, "-m", "pointlift.cli", "join", *map(str, parts), "--out", str(tmp_path / "j")],
            capture_output=True,
            text=True,
        )
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and problem in lines[0] and "Traceback" not in r.stderr, r.stderr
    r = subprocess.run(
        [sys.executable, "-m", "pointlift.cli", "join", str(a), str(other_size), "--out", str(a)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "one of the datasets" in r.stderr
    assert json.loads((a / "manifest.json").read_text())["subjects"][0]["name"] == "ann"  # untouched
