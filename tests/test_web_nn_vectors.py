"""The browser engines' test vectors (tests/fixtures/web_nn.py) are what the web tests
assume: valid models, onnxruntime references that are not trivial, and between them
every op and attribute variant the gl engine claims to run."""

from __future__ import annotations

import sys
from pathlib import Path

import google.protobuf.message
import numpy as np
import onnx
import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "fixtures"))
import web_nn  # noqa: E402

OUT = REPO / ".cache" / "web-nn"


@pytest.fixture(scope="module")
def vectors():
    index = web_nn.up_to_date(OUT) or web_nn.build(OUT)
    return index, {c["name"]: onnx.load(str(OUT / c["onnx"])) for c in index["cases"]}


def _attr(node, name, default=None):
    for a in node.attribute:
        if a.name == name:
            return onnx.helper.get_attribute_value(a)
    return default


def test_models_are_valid_and_outputs_not_trivial(vectors):
    index, models = vectors
    assert {"fast", "paper", "fast_opset9", "paper_opset9", "fast_coarse", "fast_code", "fast_smooth"} <= set(models)
    for case in index["cases"]:
        onnx.checker.check_model(models[case["name"]])
        x = np.fromfile(OUT / case["input"], np.float32).reshape(case["inputShape"])
        y = np.fromfile(OUT / case["output"], np.float32).reshape(case["outputShape"])
        assert np.isfinite(y).all(), case["name"]
        # `fast` outputs its net's input channels (the image first), `paper` and the op nets 3; a model
        # with a filter is run on RGB + splat code and its reference is the filtered image (3)
        shown = 3 if case["arch"] == "paper" or "pointlift.filter" in case["metadata"] else x.shape[1]
        assert y.shape == (1, shown, index["size"], index["size"])
        # a gl result within 2e-3 of the reference must mean something: the net changes its input
        assert np.abs(y - x[:, : y.shape[1]]).max() > 0.02, case["name"]
        assert y.std() > 0.01, case["name"]


def test_splat_code_case(vectors):
    """fast_code: a 4-channel model (RGB + the splat code) whose input's alpha looks like a splat render."""
    from pointlift.model_meta import LAYOUTS
    from pointlift.splat.params import CODE_EDGE

    index, _ = vectors
    case = next(c for c in index["cases"] if c["name"] == "fast_code")
    assert case["metadata"]["pointlift.input_channels"] == "4"
    assert case["metadata"]["pointlift.layout"] == LAYOUTS[4]
    assert case["inputShape"][1] == 4 and case["outputShape"][1] == 4
    code = np.fromfile(OUT / case["input"], np.float32).reshape(case["inputShape"])[0, 3]
    covered = code > 0
    assert 0.1 < covered.mean() < 0.9  # background and splats both present
    assert code[covered].min() >= CODE_EDGE - 1e-6 and code.max() <= 1
    assert len(np.unique(code[covered])) > 2  # a code that varies inside the squares
    # the rest are RGB models (input_channels 3, also where older exports lack the key); the filter's
    # case is fed RGB + the splat code it reads coverage from, its graph RGB
    assert all(c["inputShape"][1] == 3 for c in index["cases"] if c["name"] not in ("fast_code", "fast_smooth"))
    smooth = next(c for c in index["cases"] if c["name"] == "fast_smooth")
    assert smooth["inputShape"][1] == 4 and smooth["metadata"].get("pointlift.input_channels", "3") == "3"


def test_every_claimed_op_and_variant_is_covered(vectors):
    _, models = vectors
    nodes = [n for m in models.values() for n in m.graph.node]
    ops = {n.op_type for n in nodes}
    claimed = {
        "Conv",
        "Pad",
        "Relu",
        "Clip",
        "Add",
        "Sub",
        "Mul",
        "Div",
        "Concat",
        "Resize",
        "Upsample",
        "DepthToSpace",
        "SpaceToDepth",
        "Sigmoid",
        "Tanh",
        "LeakyRelu",
        "InstanceNormalization",
        "BatchNormalization",
        "Shape",
        "Slice",
        "Transpose",
        "Reshape",
        "ConstantOfShape",
        "Cast",
    }
    assert claimed <= ops, claimed - ops
    conv = [n for n in nodes if n.op_type == "Conv"]
    assert any(_attr(n, "group", 1) > 1 for n in conv)
    assert any(max(_attr(n, "dilations", [1])) > 1 for n in conv)
    assert any(max(_attr(n, "strides", [1])) > 1 for n in conv)
    assert {_attr(n, "mode", b"constant") for n in nodes if n.op_type == "Pad"} >= {b"reflect", b"edge", b"constant"}
    resize = [n for n in nodes if n.op_type == "Resize"]
    assert {_attr(n, "mode") for n in resize} >= {b"nearest", b"linear"}
    assert {_attr(n, "coordinate_transformation_mode") for n in resize} >= {
        b"half_pixel",
        b"align_corners",
        b"asymmetric",
    }
    assert {_attr(n, "mode", b"DCR") for n in nodes if n.op_type == "DepthToSpace"} >= {b"DCR", b"CRD"}
    # dynamic H x W exports (shape arithmetic to fold) and static ones are both present
    dims = [m.graph.input[0].type.tensor_type.shape.dim[2] for m in models.values()]
    assert any(d.dim_param for d in dims) and any(d.dim_value for d in dims)


def test_bad_models(vectors):
    index, _ = vectors
    bad = onnx.load(str(OUT / index["bad"]["unsupported"]))
    assert index["bad"]["unsupportedOp"] in {n.op_type for n in bad.graph.node}
    with pytest.raises(google.protobuf.message.Error):
        onnx.load(str(OUT / index["bad"]["corrupt"]))
