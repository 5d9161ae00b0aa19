"""The hole fill before the network (splat.fill): the closing against a plain loop, what pull-push
gives a gap, the density scale generated inputs carry for its radius, and a model with a fill
trained, exported and evaluated end to end (its inputs filled, its baseline the raw input)."""

import json

import numpy as np
import onnx
import pytest
import torch
from PIL import Image

from pointlift.assets import write_ply
from pointlift.cli import main as cli
from pointlift.data.dataset import PairDataset, read_density
from pointlift.data.generate import GenerateConfig, generate
from pointlift.data.manifest import DENSITY_KEY, Manifest
from pointlift.errors import PointliftError
from pointlift.model_meta import data_channels, read_metadata, validate_model
from pointlift.splat.fill import closing, edge_px, fill_holes, fill_radius, pull_push
from pointlift.splat.params import SplatParams
from test_generate import body_cloud


def plain_closing(covered: np.ndarray, r: int) -> np.ndarray:
    """A closing by a (2r + 1)² square, pixel by pixel: dilate (only pixels in the image count),
    then erode (the same for the uncovered ones)."""

    def grow(m: np.ndarray) -> np.ndarray:
        h, w = m.shape
        return np.array(
            [[m[max(0, y - r) : y + r + 1, max(0, x - r) : x + r + 1].any() for x in range(w)] for y in range(h)]
        )

    return ~grow(~grow(covered))


@pytest.mark.parametrize("r", [1, 2, 4])
def test_closing_matches_a_plain_loop(r):
    rng = np.random.default_rng(r)
    covered = rng.random((23, 30)) < 0.3
    got = closing(torch.from_numpy(covered)[None, None], r)[0, 0].numpy()
    assert np.array_equal(got, plain_closing(covered, r))


def splat_image(h=32, w=48) -> torch.Tensor:
    """Two squares, red and blue, with a 3-px gap between them, on white; the code 0.8 on them."""
    x = torch.ones(1, 4, h, w)
    x[:, 3] = 0
    x[:, :3, 8:24, 6:22] = torch.tensor([1.0, 0, 0])[:, None, None]
    x[:, :3, 8:24, 25:41] = torch.tensor([0, 0, 1.0])[:, None, None]
    x[:, 3, 8:24, 6:22] = x[:, 3, 8:24, 25:41] = 0.8
    return x


def test_the_fill_closes_a_narrow_gap_from_its_sides_and_leaves_the_rest():
    x = splat_image()
    y = fill_holes(x, 2)  # closes gaps up to about 4 px
    gap = y[0, :3, 8:24, 22:25]
    assert not torch.equal(gap, x[0, :3, 8:24, 22:25])  # the gap was white, now it is not
    assert (gap[1] < 1e-6).all() and (gap[0] > 0.05).all() and (gap[2] > 0.05).all()  # red and blue, no white
    outside = torch.ones_like(x[0, 0], dtype=torch.bool)
    outside[8:24, 6:41] = False
    assert torch.equal(y[0, :, outside], x[0, :, outside])  # the outline does not grow
    assert torch.equal(y[0, :, 8:24, 6:22], x[0, :, 8:24, 6:22]) and torch.equal(y[0, 3], x[0, 3])  # splats and code
    assert torch.equal(fill_holes(x, 1), x)  # a 3-px gap is wider than a closing of 1 closes


def test_pull_push_gives_a_lone_colour_everywhere_and_keeps_covered_pixels():
    rgb = torch.rand(1, 3, 37, 21)
    covered = torch.zeros(1, 1, 37, 21, dtype=torch.bool)
    covered[0, 0, 30, 3] = True
    out = pull_push(rgb, covered)
    assert torch.allclose(out, rgb[:, :, 30:31, 3:4].expand_as(out), atol=1e-6)
    covered = torch.rand(1, 1, 37, 21) < 0.4
    out = pull_push(rgb, covered)
    assert torch.equal(out[covered.expand_as(out)], rgb[covered.expand_as(rgb)])


def test_the_radius_follows_the_splat_edge_in_pixels():
    p = SplatParams()
    edge = edge_px(p, 2.0, 1.5, 800.0)
    assert edge == pytest.approx(800 * p.size(2.0) * 1.5 / 2.0)
    assert fill_radius(0.2, 10.0) == 2 and fill_radius(0.25, 10.0) == 3 and fill_radius(0.15, 1.0) == 1


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    root = tmp_path_factory.mktemp("fill")
    clouds = [write_ply(body_cloud(20000, seed), root / f"capsule{seed}.ply") for seed in (0, 1)]
    from pointlift.assets import load_subject

    cfg = GenerateConfig(views_per_depth=2, depths=(1.0, 2.0), size=64, points_levels=(2000, 8000))
    generate([load_subject(c) for c in clouds], root / "data", cfg, progress=False)
    return root / "data"


def test_generated_inputs_carry_the_density_their_splats_were_drawn_at(pairs):
    """A quarter of the points: twice the spacing, so twice the density scale (spacing ~ 1/sqrt(n))."""
    man = Manifest.load(pairs)
    by_points = {}
    for v in man.views:
        by_points.setdefault(v.points, []).append(read_density(pairs / v.input))
    sparse, dense = np.mean(by_points[2000]), np.mean(by_points[8000])
    assert 1.6 < sparse / dense < 2.5


def test_an_input_without_its_density_is_a_one_line_error(pairs, tmp_path):
    import shutil

    data = tmp_path / "old"
    shutil.copytree(pairs, data)
    v = Manifest.load(data).views[0]
    Image.open(data / v.input).save(data / v.input)  # saved again, without the text chunk
    ds = PairDataset(data, fill=0.2)
    assert PairDataset(data).load(v)["input"].shape[0] == 3  # no fill: nothing needs it
    with pytest.raises(PointliftError, match=rf"{v.id}\.png.*no {DENSITY_KEY}.*regenerate"):
        ds.load(v)


def test_a_model_with_a_fill_trains_exports_and_evaluates_on_filled_inputs(pairs, tmp_path):
    """train --arch-kwargs '{"fill": c}' records the design, the export says it in its metadata
    (the viewer fills with it), eval runs the model on filled inputs and still scores the raw input
    as the baseline: the same weights without the fill in their metadata score the same baseline
    and another output."""
    base = ["--steps", "2", "--crop", "32", "--lr", "1e-2", "--no-progress", "--val-views", "2"]
    assert cli(["train", str(pairs), "--out", str(tmp_path / "run"), "--arch-kwargs", '{"fill": 0.5}', *base]) == 0
    assert cli(["export", str(tmp_path / "run"), "--out", str(tmp_path / "fill.onnx")]) == 0
    meta = validate_model(tmp_path / "fill.onnx")
    assert meta["fill"] == {"close": 0.5} and data_channels(meta) == 4 and meta["input_channels"] == 3
    assert meta["training"]["arch_kwargs"] == {"fill": 0.5}
    model = onnx.load(str(tmp_path / "fill.onnx"))
    keep = [e for e in model.metadata_props if e.key != "pointlift.fill"]
    del model.metadata_props[:]
    model.metadata_props.extend(keep)
    onnx.save(model, str(tmp_path / "plain.onnx"))
    assert "fill" not in read_metadata(tmp_path / "plain.onnx")
    ds = PairDataset(pairs, fill=0.5)
    changed = [not torch.equal(s["input"], s["raw"]) for s in (ds[i] for i in range(len(ds)))]
    assert any(changed)  # some gaps filled at 2 k points
    figures = {}
    for name in ("fill", "plain"):
        out = tmp_path / f"eval-{name}"
        assert (
            cli(["eval", str(pairs), "--model", str(tmp_path / f"{name}.onnx"), "--out", str(out), "--no-progress"])
            == 0
        )
        figures[name] = json.loads((out / "eval.json").read_text())["table"]
    assert figures["fill"]["baseline"] == figures["plain"]["baseline"]
    assert figures["fill"]["model"] != figures["plain"]["model"]


@pytest.mark.parametrize("bad", [{"close": 0}, {"close": -1}, {"close": "big"}, {"close": 0.2, "x": 1}, [0.2]])
def test_a_bad_fill_in_the_metadata_is_refused(tmp_path, bad):
    from pointlift.export import export_model
    from pointlift.nn.arch import build

    meta = {"tile": 64, "splat": {}, "input_points": {}, "eval": {}, "training": {}}
    export_model(build("fast", fill=0.2), tmp_path / "f.onnx", meta)
    assert validate_model(tmp_path / "f.onnx")["fill"] == {"close": 0.2}
    model = onnx.load(str(tmp_path / "f.onnx"))
    for e in model.metadata_props:
        if e.key == "pointlift.fill":
            e.value = json.dumps(bad)
    onnx.save(model, str(tmp_path / "bad.onnx"))
    with pytest.raises(PointliftError, match=r"bad\.onnx.*bad pointlift metadata \(fill"):
        validate_model(tmp_path / "bad.onnx")
    with pytest.raises(ValueError, match="fill"):
        build("fast", fill=float("nan"))
