"""Architectures, losses and metrics of pointlift.nn."""

import collections

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch

from pointlift.errors import PointliftError
from pointlift.export import export_model
from pointlift.nn import losses, metrics
from pointlift.model_meta import LAYOUTS, filter_sigma, read_metadata, validate_model
from pointlift.model_meta import data_channels as data_channels_of
from pointlift.nn.arch import (
    FILTER_DESIGN,
    apply_filter,
    build,
    data_channels,
    in_channels,
    count_macs,
    count_params,
    depth_to_space,
    rgb_of,
    space_to_depth,
    stride,
)

# the README lists the same ops (the fast net in the browser engine: one shader pass each)
ALLOWED_FAST_OPS = {"Conv", "Relu", "Clip", "Add", "DepthToSpace", "SpaceToDepth"}


@pytest.mark.parametrize("arch", ["paper", "fast"])
def test_shapes_and_range(arch):
    torch.manual_seed(0)
    net = build(arch).eval()
    s = stride(arch)
    for h, w in [(s * 4, s * 6), (s * 9, s * 5)]:
        x = torch.rand(2, 3, h, w)
        with torch.no_grad():
            y = net(x)
        assert y.shape == x.shape
        assert float(y.min()) >= 0.0 and float(y.max()) <= 1.0


def test_paper_is_table_1():
    net = build("paper")
    assert stride("paper") == 4
    # Table 1 with additive skips: 107 971 conv weights + 800 InstanceNorm affine
    assert count_params(net) == 108_771
    assert sum(isinstance(m, torch.nn.InstanceNorm2d) for m in net.modules()) == 15
    convs = [m for m in net.modules() if isinstance(m, torch.nn.Conv2d)]
    assert [
        tuple(c.weight.shape[:2]) + (c.kernel_size[0], c.stride[0]) for c in (convs[0], convs[1], convs[2], convs[-1])
    ] == [(8, 3, 9, 1), (16, 8, 3, 2), (32, 16, 3, 2), (3, 8, 9, 1)]
    assert 6.0e9 < count_macs(net, 720, 720) < 7.5e9


def test_fast_is_small_identity_at_start():
    assert stride("fast") == 8 and stride("fast", blocks=1, coarse=3) == 16
    for net in (build("fast").eval(), build("fast", blocks=1, coarse=3).eval()):  # with the 1/16 branch too
        assert not any(isinstance(m, (torch.nn.InstanceNorm2d, torch.nn.BatchNorm2d)) for m in net.modules())
        assert count_macs(net, 720, 720) <= 0.805e9  # 64 hidden units: 0.8046 GMAC (FILTER_DESIGN's 57: 0.798)
        assert count_macs(net, 720, 720) * 8 < count_macs(build("paper"), 720, 720)
        x = torch.rand(1, 3, 64, 64)
        with torch.no_grad():
            assert torch.allclose(net(x), x)  # untrained = identity (global residual, zero last layer)


def _covered_blur(code: np.ndarray, y: np.ndarray, sigma: float) -> np.ndarray:
    """The reconstruction filter written out: each pixel of ``y`` (C, H, W) where the splat code
    (H, W) shows a splat becomes the 3x3-Gaussian-weighted mean of its covered neighbours, the
    border pixels repeated; an uncovered pixel keeps its value."""
    h, w = y.shape[1:]
    cover = (code > 0).astype(np.float64)[None]
    taps = [(dy, dx, np.exp(-(dy * dy + dx * dx) / (2 * sigma**2))) for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    total = sum(wt for _, _, wt in taps)

    def blur(t: np.ndarray) -> np.ndarray:
        pad = np.pad(t, ((0, 0), (1, 1), (1, 1)), mode="edge")
        return sum(wt * pad[:, 1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] for dy, dx, wt in taps) / total

    return y + cover * (blur(y * cover) / (blur(cover) + 1e-4) - y)


def _person(rgb: torch.Tensor) -> torch.Tensor:
    """A splat image (1, 4, 40, 48): ``rgb`` (3, 22, 30) on the white background, splat codes of
    0.6-1 under it (0 around), half of it white cloth: coverage the colour cannot tell from the background."""
    x = torch.ones(1, 4, 40, 48)
    x[:, 3] = 0
    x[0, :3, 8:30, 10:40] = rgb
    x[0, :3, 8:30, 25:40] = 1.0  # white cloth
    x[0, 3, 8:30, 10:40] = 0.6 + 0.4 * torch.rand(22, 30)
    return x


def test_fast_reconstruction_filter_blurs_only_what_the_splats_cover(tmp_path):
    """FastNet(smooth=S): the net's image through a Gaussian of S px over the pixels the splat code
    covers, then the clip (untrained: the input so filtered); the background and a uniform patch's
    rim stay exact (no white bleeds in, where a plain blur mixed it), white cloth is filtered with
    the rest; never trained; within the 720² budget with hidden 57; the exported graph takes RGB
    and ends before the filter, which onnxruntime's output through apply_filter matches."""
    torch.manual_seed(0)
    net = build("fast", **FILTER_DESIGN).eval()
    assert data_channels(net) == 4 and in_channels(net) == 3
    x = _person(torch.rand(3, 22, 30) * 0.9)
    code = x[0, 3].numpy()
    with torch.no_grad():
        y = net(x)
    assert y.shape == (1, 3, 40, 48)
    np.testing.assert_allclose(y[0].numpy(), _covered_blur(code, x[0, :3].numpy(), 1.0), atol=1e-5)
    assert torch.equal(y[..., :8, :], x[:, :3, :8, :])  # the background is not touched
    assert not torch.equal(y[..., 8:30, 24:27], x[:, :3, 8:30, 24:27])  # the edge onto white cloth is
    patch = _person(torch.tensor([0.2, 0.5, 0.7])[:, None, None].expand(3, 22, 30))
    patch[0, :3, 8:30, 25:40] = torch.tensor([0.2, 0.5, 0.7])[:, None, None]
    with torch.no_grad():
        np.testing.assert_allclose(net(patch).numpy(), patch[:, :3].numpy(), atol=1e-3)  # its rim keeps its colour
        net.out.bias.fill_(0.4)  # the clip comes after the filter: a delta past [0, 1] is filtered first
        want = np.clip(_covered_blur(code, x[0, :3].numpy() + 0.4, 1.0), 0, 1)
        np.testing.assert_allclose(net(x)[0].numpy(), want, atol=1e-5)
        net.out.bias.zero_()
        with pytest.raises(ValueError, match="splat code"):
            net(x[:, :3])  # the filter has no coverage without the code
    assert count_params(net) == count_params(build("fast", hidden=57))  # nothing to learn in it
    assert count_macs(net, 720, 720) <= 0.8e9 < count_macs(build("fast", hidden=58, smooth=1.0), 720, 720)
    for p in net.parameters():  # trained in spirit
        p.data.add_(0.02 * torch.randn_like(p))
    meta = {"tile": 64, "splat": {}, "input_points": {}, "eval": {}, "training": {}}
    info = export_model(net, tmp_path / "s.onnx", meta)
    graph = onnx.load(str(tmp_path / "s.onnx")).graph
    # the graph takes RGB and ends before the filter and the clip: its metadata names them for the
    # consumer, and parity is onnxruntime's output through apply_filter against torch
    assert {n.op_type for n in graph.node} == ALLOWED_FAST_OPS - {"Clip", "SpaceToDepth"} and info["parity"] < 1e-4
    assert info["filter"] == {"sigma": 1.0, "coverage": "splat code"} and info["input_channels"] == 3
    assert data_channels_of(info) == 4
    sess = ort.InferenceSession(str(tmp_path / "s.onnx"), providers=["CPUExecutionProvider"])
    graph_out = sess.run(None, {"input": x[:, :3].numpy()})[0]
    with torch.no_grad():
        want = np.clip(_covered_blur(code, graph_out[0], 1.0), 0, 1)  # the filter as written out above
        np.testing.assert_allclose(net(x)[0].numpy(), want, atol=1e-5)
    raw = torch.from_numpy(graph_out)
    assert apply_filter(None, x, raw) is raw  # a model without a filter: its graph's output is the image
    with pytest.raises(ValueError, match="splat code"):
        apply_filter(info["filter"], x[:, :3], raw)
    # the filter is the model's: metadata carried over from this model onto a net without one names none
    plain = export_model(build("fast", hidden=57), tmp_path / "p.onnx", {**meta, "filter": info["filter"]})
    assert "filter" not in plain and data_channels_of(plain) == 3


def test_a_filter_whose_sigma_follows_the_distance(tmp_path):
    """FastNet(smooth=[[metres, px], ...]): each image of a batch filtered at the sigma of its person's
    distance (model_meta.filter_sigma: linear between knots, held beyond them), as the one-sigma filter
    does at that sigma; no distance is an error, not a guess; the metadata carries the knots and
    onnxruntime's output through apply_filter at a distance matches torch at it."""
    torch.manual_seed(1)
    knots = [[1.0, 0.75], [2.0, 0.5]]
    net = build("fast", hidden=57, smooth=knots).eval()
    for p in net.parameters():
        p.data.add_(0.02 * torch.randn_like(p))
    x = torch.cat([_person(torch.rand(3, 22, 30) * 0.9) for _ in range(4)])
    dists = [0.5, 1.0, 1.5, 6.0]
    with torch.no_grad():
        y = net(x, torch.tensor(dists))
        for i, (d, sigma) in enumerate(zip(dists, [0.75, 0.75, 0.625, 0.5], strict=True)):
            one = build("fast", hidden=57, smooth=sigma).eval()
            one.load_state_dict(net.state_dict())
            np.testing.assert_allclose(y[i].numpy(), one(x[i : i + 1])[0].numpy(), atol=1e-6)
            assert filter_sigma(knots, d) == pytest.approx(sigma)
        assert not torch.allclose(y[0], net(x[:1], 6.0)[0], atol=1e-3)  # the distance counts
        with pytest.raises(ValueError, match="distance"):
            net(x)
    info = export_model(
        net, tmp_path / "k.onnx", {"tile": 64, "splat": {}, "input_points": {}, "eval": {}, "training": {}}
    )
    assert info["filter"] == {"sigma": knots, "coverage": "splat code"} and info["parity"] < 1e-4
    meta = read_metadata(tmp_path / "k.onnx")
    sess = ort.InferenceSession(str(tmp_path / "k.onnx"), providers=["CPUExecutionProvider"])
    graph_out = torch.cat([torch.from_numpy(sess.run(None, {"input": x[i : i + 1, :3].numpy()})[0]) for i in range(4)])
    with torch.no_grad():
        np.testing.assert_allclose(apply_filter(meta["filter"], x, graph_out, dists).numpy(), y.numpy(), atol=1e-5)
    with pytest.raises(ValueError, match="distance"):
        apply_filter(meta["filter"], x, graph_out)
    for bad in ([], [[2.0, 0.5], [1.0, 0.75]], [[1.0, -0.5]]):
        with pytest.raises(ValueError, match="knots"):
            build("fast", smooth=bad)


def test_refit_starts_a_narrower_mlp_where_the_wider_one_was():
    """FastNet.adopt drops the weakest MLP units; refit_output then solves the output layer so the
    narrow net's image matches the wide one's on inputs it was not fitted on far better than the
    dropped units allow, and leaves the reference as it was."""
    from pointlift.nn.refit import refit_output

    torch.manual_seed(0)
    wide = build("fast").eval()
    for p in wide.parameters():  # trained in spirit: a delta spread over all 64 units
        p.data.add_(0.05 * torch.randn_like(p))
    narrow = build("fast", hidden=40).eval()
    narrow.load_state_dict(narrow.adopt(wide.state_dict())[0])
    before = {k: v.clone() for k, v in wide.state_dict().items()}
    fit, test = torch.rand(4, 1, 3, 64, 64), torch.rand(1, 3, 64, 96)
    with torch.no_grad():
        adopted = float((narrow(test) - wide(test)).abs().mean())
        refit_output(wide, narrow, fit)
        refitted = float((narrow(test) - wide(test)).abs().mean())
    assert refitted < 0.5 * adopted, (refitted, adopted)
    assert all(torch.equal(v, wide.state_dict()[k]) for k, v in before.items())


def test_fast_coarse_branch_starts_at_zero():
    """The 1/16 branch adds nothing until trained, so weights of the design without it load and
    the net computes what that design computes with them."""
    torch.manual_seed(0)
    with_branch = build("fast", blocks=1, coarse=3).eval()
    without = build("fast", blocks=1).eval()
    own = with_branch.state_dict()
    without.load_state_dict({k: own[k] for k in without.state_dict()})
    for k in without.state_dict():  # train a little in spirit: the shared layers away from their init
        own[k].add_(0.01 * torch.randn_like(own[k]))
    with_branch.load_state_dict(own)
    without.load_state_dict({k: own[k] for k in without.state_dict()})
    x = torch.rand(1, 3, 64, 96)
    with torch.no_grad():
        assert torch.allclose(with_branch(x), without(x), atol=1e-6)
        with_branch.coarse_out.weight.normal_()  # once it has learnt something, it is used
        assert not torch.allclose(with_branch(x), without(x), atol=1e-3)


def test_fast_with_the_splat_code_starts_as_the_rgb_model_it_adopts(tmp_path):
    """FastNet(in_ch=4) takes RGB + the splat code and outputs 4 channels (the image, then the code
    passed through); ``adopt`` fits an RGB model's tensors so that, at the same MLP width, it
    computes exactly that model's image whatever the code; a narrower MLP keeps the strongest
    units. The code design stays within the 720² budget."""
    torch.manual_seed(0)
    rgb = build("fast").eval()
    for p in rgb.parameters():  # trained in spirit: every layer away from its init
        p.data.add_(0.02 * torch.randn_like(p))
    x, code = torch.rand(1, 3, 64, 96), torch.rand(1, 1, 64, 96)
    same = build("fast", in_ch=4).eval()
    state, fitted = same.adopt(rgb.state_dict())
    same.load_state_dict(state)
    narrow = build("fast", in_ch=4, hidden=44).eval()
    narrow.load_state_dict(narrow.adopt(rgb.state_dict())[0])
    with torch.no_grad():
        want = rgb(x)
        y = same(torch.cat([x, code], 1))
        assert fitted == 6 and y.shape == (1, 4, 64, 96)
        assert torch.allclose(rgb_of(y), want, atol=1e-6) and torch.allclose(y[:, 3:], code)
        err = (rgb_of(narrow(torch.cat([x, code], 1))) - want).abs().mean()
        assert 0 < err < (x - want).abs().mean()  # close to the adopted model, not to its input
        same.embed.weight[:, 3].normal_()  # once the code's weights have learnt something, it is read
        assert not torch.allclose(rgb_of(same(torch.cat([x, code], 1))), want, atol=1e-3)
    assert same.adopt(same.state_dict())[1] == 0  # its own design: nothing to fit
    assert count_macs(narrow, 720, 720) <= 0.8e9 < count_macs(same, 720, 720)
    meta = {"tile": 64, "splat": {}, "input_points": {}, "eval": {}, "training": {}}
    info = export_model(narrow, tmp_path / "c.onnx", meta)
    ops = collections.Counter(n.op_type for n in onnx.load(str(tmp_path / "c.onnx")).graph.node)
    assert set(ops) <= ALLOWED_FAST_OPS and info["parity"] < 1e-4
    assert info["input_channels"] == 4 and info["layout"] == LAYOUTS[4]


def test_model_metadata_says_its_input_channels(tmp_path):
    """input_channels is written by the exporter, read as 3 from files that predate it, and a value
    the engines cannot feed is refused in one line."""
    meta = {"tile": 64, "splat": {}, "input_points": {}, "eval": {}, "training": {}}
    export_model(build("paper"), tmp_path / "p.onnx", meta)
    assert read_metadata(tmp_path / "p.onnx")["input_channels"] == 3
    old = onnx.load(str(tmp_path / "p.onnx"))
    keep = [e for e in old.metadata_props if e.key != "pointlift.input_channels"]
    del old.metadata_props[:]
    old.metadata_props.extend(keep)
    onnx.save(old, str(tmp_path / "old.onnx"))
    assert validate_model(tmp_path / "old.onnx")["input_channels"] == 3
    for e in old.metadata_props:
        if e.key == "pointlift.layout":
            e.value = "NCHW"
    old.metadata_props.add(key="pointlift.input_channels", value="5")
    onnx.save(old, str(tmp_path / "bad.onnx"))
    with pytest.raises(PointliftError, match=r"bad\.onnx.*input_channels 5"):
        validate_model(tmp_path / "bad.onnx")


def test_space_depth_match_onnx_definition():
    x = torch.arange(2 * 3 * 8 * 8, dtype=torch.float32).reshape(2, 3, 8, 8)
    y = space_to_depth(x, 4)
    # ONNX SpaceToDepth: out[n, (dy*b+dx)*C + c, i, j] = x[n, c, i*b+dy, j*b+dx]
    assert y[1, (2 * 4 + 3) * 3 + 1, 1, 0] == x[1, 1, 1 * 4 + 2, 0 * 4 + 3]
    assert torch.equal(depth_to_space(y, 4), x)


@pytest.mark.parametrize("opset", [9, 17])
@pytest.mark.parametrize("coarse", [0, 3])
def test_fast_onnx_uses_only_shader_ops(tmp_path, opset, coarse):
    meta = {"tile": 64, "splat": {}, "input_points": {}, "eval": {}, "training": {}}
    info = export_model(build("fast", coarse=coarse), tmp_path / "f.onnx", meta, opset=opset)
    ops = collections.Counter(n.op_type for n in onnx.load(str(tmp_path / "f.onnx")).graph.node)
    assert set(ops) <= ALLOWED_FAST_OPS, ops
    # the input is read by strided convs (embed, cells), not laid out: space-to-depth only into the 1/16
    # branch; depth-to-space by 2 and 4 (and 2 out of the 1/16 branch)
    assert ops["SpaceToDepth"] == (1 if coarse else 0) and ops["DepthToSpace"] == (3 if coarse else 2)
    assert info["parity"] < 1e-4


def _fast_by_definition(net, old, x):
    """FastNet's forward as its docstring defines it, every layout op spelled out, on weights ``old`` of
    the earlier layout (the patch embedding a 1x1 conv over space-to-depth by 8; the MLP's first layer
    a 1x1 conv over the context concatenated with space-to-depth by 4), ``net``'s for the rest; the
    delta added in the space-to-depth layout, then one depth-to-space by 4."""
    import torch.nn.functional as F

    from pointlift.nn.arch import _run_blocks, clamp01

    h = F.relu(F.conv2d(space_to_depth(x, 8), old["embed.weight"], old["embed.bias"]))
    h = _run_blocks(net.blocks, F.relu(net.head(h)))
    if hasattr(net, "coarse"):
        c = _run_blocks(net.coarse, F.relu(net.coarse_in(space_to_depth(h, 2))))
        h = F.relu(h + depth_to_space(net.coarse_out(c), 2))
    h = F.relu(depth_to_space(net.up2(h), 2))
    x4 = space_to_depth(x, 4)
    h = F.relu(F.conv2d(torch.cat([h, x4], dim=1), old["mix.weight"], old["mix.bias"]))
    return clamp01(depth_to_space(x4 + net.out(h), 4))


@pytest.mark.parametrize("design", [{}, {"in_ch": 4, "hidden": 44}, {"coarse": 2, "blocks": 1}])
def test_fast_strided_convs_compute_the_layout_definition(design):
    """The fast path (an 8x8 and a 4x4 conv of stride 8 and 4 reading the image) against the plain
    definition (space-to-depth + 1x1 convs + concat) on weights of the earlier layout, which
    upgrade_state turns into this one (and load_state_dict does for a file of it): every tap must
    land on its space-to-depth channel, so a transposed kernel or a swapped dy / dx fails."""
    from pointlift.nn.arch import upgrade_state

    torch.manual_seed(3)
    net = build("fast", **design).eval()
    for p in net.parameters():
        p.data.add_(0.05 * torch.randn_like(p))
    c, width, hidden = net.in_ch, net.embed.out_channels, net.mix.out_channels
    old = {k: v for k, v in net.state_dict().items() if not k.startswith("cells.")}
    old["embed.weight"] = 0.05 * torch.randn(width, 64 * c, 1, 1)
    old["mix.weight"] = 0.1 * torch.randn(hidden, net.mix.in_channels + 16 * c, 1, 1)
    x = torch.rand(2, c, 32, 48)
    with torch.no_grad():
        ref = _fast_by_definition(net, old, x)
        net.load_state_dict(upgrade_state(old))
        fast = net(x)
        assert (fast - x).abs().max() > 0.05  # the delta is far from zero: the test can see a wrong one
        torch.testing.assert_close(fast, ref, atol=2e-6, rtol=0)
        net.load_state_dict(old)  # a checkpoint of the earlier layout loads as it is
        torch.testing.assert_close(net(x), ref, atol=2e-6, rtol=0)
    state = net.state_dict()
    assert upgrade_state(state) is state and set(upgrade_state(old)) == set(state)  # this layout stays as it is


def test_paper_exports_at_opset_9(tmp_path):
    meta = {"tile": 64, "splat": {}, "input_points": {}, "eval": {}, "training": {}}
    export_model(build("paper"), tmp_path / "p.onnx", meta, opset=9)
    ops = {n.op_type for n in onnx.load(str(tmp_path / "p.onnx")).graph.node}
    assert {"InstanceNormalization", "Upsample", "Pad"} <= ops


@pytest.mark.parametrize("name", ["l1", "ssim", "stlpips_alex", "stlpips_vgg"])
def test_metrics_zero_for_identical_positive_otherwise(name):
    g = torch.Generator().manual_seed(1)
    a = torch.rand(2, 3, 48, 48, generator=g)
    b = (a + 0.2 * torch.rand(2, 3, 48, 48, generator=g)).clamp(0, 1)
    fn = metrics.get(name)
    same, diff = fn(a, a), fn(a, b)
    assert same.shape == (2,) and torch.isfinite(diff).all()
    assert float(same.abs().max()) < 1e-5
    assert float(diff.min()) > 1e-4


def test_ssim_properties():
    a = torch.rand(1, 3, 32, 32)
    assert float(metrics.ssim(a, a)) == pytest.approx(1.0, abs=1e-5)
    flat = torch.full_like(a, 0.5)
    assert float(metrics.ssim(a, flat)) < 0.2
    noisy = (a + 0.02 * torch.randn_like(a)).clamp(0, 1)
    assert metrics.ssim(a, noisy) > metrics.ssim(a, (a + 0.2 * torch.randn_like(a)).clamp(0, 1))


def test_loss_spec_parser():
    assert losses.parse_loss("stlpips_alex+vgg:1.0") == [("stlpips_alex", 1.0), ("vgg", 1.0)]
    assert losses.parse_loss(" l1:2 + ssim:0.5 ") == [("l1", 2.0), ("ssim", 0.5)]
    for bad in ["lpips_alex", "l1:x", "l1+l1", "l1:0", "", "l1+"]:
        with pytest.raises(PointliftError):
            losses.parse_loss(bad)


def test_loss_value_and_gradient():
    loss = losses.Loss("stlpips_alex+l1:0.5+ssim:0.1")
    a = torch.rand(2, 3, 32, 32, requires_grad=True)
    total, parts = loss(a, a.detach())
    assert float(total) < 1e-5 and set(parts) == {"stlpips_alex", "l1", "ssim"}
    b = torch.rand(2, 3, 32, 32)
    total, parts = loss(a, b)
    total.backward()
    assert torch.isfinite(a.grad).all() and float(a.grad.abs().sum()) > 0
    assert float(total) == pytest.approx(
        float(parts["stlpips_alex"] + 0.5 * parts["l1"] + 0.1 * parts["ssim"]), rel=1e-5
    )


def test_imagenet_metrics_say_which_file_is_missing(tmp_path, monkeypatch):
    monkeypatch.setenv("TORCH_HOME", str(tmp_path / "empty"))
    for name, file in [
        ("lpips", "alexnet-owt-7be5be79.pth"),
        ("vgg", "vgg16-397923af.pth"),
        ("npbg", "vgg19-dcbb9e9d.pth"),
    ]:
        assert not metrics.available(name)
        with pytest.raises(PointliftError, match=file):
            metrics._make(name)
    assert metrics.default_metrics() == ["l1", "ssim", "stlpips_alex"]


def test_imagenet_vgg_path_runs_when_weights_are_present(tmp_path, monkeypatch):
    """The VGG16 loss loads torchvision's file from the hub cache (here a randomly
    initialised VGG16 saved under the real file name: the code path is the real one)."""
    import torchvision

    monkeypatch.setenv("TORCH_HOME", str(tmp_path))
    path = metrics.imagenet_weights_path("vgg16")
    path.parent.mkdir(parents=True)
    torch.manual_seed(0)
    torch.save(torchvision.models.vgg16(weights=None).state_dict(), path)
    assert metrics.available("vgg") and "vgg" in metrics.default_metrics()
    fn = metrics._make("vgg")
    a, b = torch.rand(1, 3, 32, 32), torch.rand(1, 3, 32, 32)
    assert float(fn(a, a)) == 0.0 and float(fn(a, b)) > 0


def test_clip_gradient_only_leads_saturated_values_back_into_range():
    from pointlift.nn.arch import clamp01

    y = torch.tensor([-0.5, -0.5, 0.5, 0.5, 1.5, 1.5], requires_grad=True)
    g = torch.tensor([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0])  # descent moves y by -g
    out = clamp01(y)
    assert out.tolist() == [0.0, 0.0, 0.5, 0.5, 1.0, 1.0]
    out.backward(g)
    # below 0: only the gradient that raises y; inside: all; above 1: only the one that lowers y
    assert y.grad.tolist() == [-1.0, 0.0, -1.0, 1.0, 0.0, 1.0]
