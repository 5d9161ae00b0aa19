"""Image-to-image networks that turn a sparse splat render into a dense one.

Two architectures, both NCHW float32 RGB in [0, 1] in and out, any H, W that
are multiples of ``STRIDES[arch]``:

- ``paper``: Table 1 of the reference paper, exactly: reflection pad + 9x9
  conv (8) + InstanceNorm + ReLU; 3x3 stride-2 ConvLayers to 16 and 32; five
  residual blocks of 32; UpLayers (nearest x2 + ConvLayer) to 16 and 8 with the
  additive skips of the table (X + Y3, X + Y2, X + Y1); reflection pad + 9x9
  conv to 3. 108 771 parameters, 6.5 GMAC at 720x720. Exports at opset 9.
- ``fast``: our design for latency (0.805 GMAC at 720x720 with its default 64 MLP units, ~78 k
  parameters; the default model's 57, ``FILTER_DESIGN``, make 0.798 with its reconstruction filter).
  Space-to-depth by 8 first, so the context work happens at 1/8 resolution
  (1x1 patch embedding, a 3x3 conv, two residual blocks); an ICNR-initialised
  3x3 conv + depth-to-space by 2 brings the context to 1/4, where a two-layer
  1x1 MLP sees it together with its 4x4 cell's own 48 input values (space-to-
  depth by 4) and predicts a delta for those 48 values; one depth-to-space by
  4 lays the delta out as an image, added to the input. The two space-to-
  depths are never materialised: a 1x1 conv over a space-to-depth by b is a
  bxb conv of stride b over the image (``embed``, and ``cells``, the MLP's
  weights on the cell's own values), so only those two convs, one layout op,
  the add and the final clip touch full resolution, which is where an earlier
  per-pixel full-resolution head spent 60 % of the time in onnxruntime.
  Output = ``clip(input + delta, 0, 1)`` with the last conv zero-initialised,
  so an untrained net is exactly the identity. No normalisation layers; the
  ONNX graph uses only Conv, Relu, Add, DepthToSpace and Clip (SpaceToDepth
  with the coarse branch), all of which a WebGL2 shader engine runs.
  Optional coarse branch (``coarse=N``, e.g. ``blocks=1, coarse=3``: 0.78
  GMAC, ~124 k parameters, stride 16): space-to-depth by 2 of the 1/8 map, N
  residual blocks at 1/16, a 1x1 conv + depth-to-space back, added to the 1/8
  map. At 10 k points a splat at 1 m is tens of pixels wide, about the reach
  of the 1/8 convolutions, and at 1/16 a 3x3 conv costs a quarter. Its last
  conv starts at zero, so weights of the design without it load into the
  shared layers and the net starts as that one (``bench/context.py``).
  Optional reconstruction filter (``smooth=SIGMA``; with ``hidden=57`` within 0.8 GMAC, the filter's
  0.019 included):
  a fixed 3x3 Gaussian before the clip over the pixels the splats cover (``Smooth``: a
  normalised convolution, so no white background bleeds into the outline). The splat image's
  texture edges jump from pixel to pixel as a person moves; the filter steadies them
  (``bench/smooth.py``). ``smooth=[[metres, px], ...]`` gives the sigma by the person's distance
  (model_meta.filter_sigma; the net then takes each image's distance, ``forward(x, dist)``): a near
  person's splat edges jump further from frame to frame, a far one's texture is finer in pixels.
  Not trained and not loaded from a file: the design's sigma is the
  filter. It is not part of the exported graph: the graph ends before the filter and the clip,
  the model metadata's ``filter`` (``Smooth.spec``) names it, and every consumer applies it
  (``apply_filter``; in the viewer one fused pass in the composite, where it costs next to
  nothing, while onnxruntime on a CPU spent 34 ms on its full-resolution ops: bench/nn_latency).
  Its coverage is the splat code, so a net with the filter is run on RGB + code in Python
  (``data_channels``) while its graph takes RGB.

Input channels (``in_ch``, the model metadata's ``input_channels``): 3 is RGB; 4 adds the
splat code the splat pass writes into alpha (``SplatParams.CODE_EDGE``: 1 at the point,
falling to 0.6 at its square's edge, 0 where no splat is). Both nets output ``in_ch``
channels for ``fast`` (the residual keeps the input's layout; the code passes through) and 3
for ``paper``; the first three are the image (``rgb_of``). ``fast`` with the code:
``FastNet(in_ch=4, hidden=44)``, 0.79 GMAC; ``FastNet.adopt`` turns an RGB model's weights
into it so that it starts as that model.

Space-to-depth / depth-to-space here follow the ONNX definitions
(``SpaceToDepth`` and ``DepthToSpace`` in DCR mode, channel index =
(dy * b + dx) * C + c), which differ from torch's PixelUnshuffle/PixelShuffle
channel order; they export as single ONNX nodes at any opset.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, cast

import torch
import torch.nn.functional as F
from torch import nn

from .. import model_meta

ARCHS = ("paper", "fast")
FILTER_DESIGN = {"hidden": 57, "smooth": 1.0}
"""``fast`` with the reconstruction filter (sigma 1 px) and its MLP narrowed to stay within 0.8 GMAC at 720²
(0.798 with the filter's 0.019; 58 hidden units made 0.801)."""
STRIDES = {"paper": 4, "fast": 8}
"""Input sides must be multiples of these (of twice the fast one with the coarse branch: ``stride``)."""


# --- ONNX-ordered space-to-depth / depth-to-space ---------------------------
def space_to_depth(x: torch.Tensor, b: int) -> torch.Tensor:
    """ONNX SpaceToDepth: (N, C, H, W) -> (N, C*b*b, H/b, W/b), channel = (dy*b+dx)*C + c."""
    n, c, h, w = x.shape
    x = x.reshape(n, c, h // b, b, w // b, b)
    return x.permute(0, 3, 5, 1, 2, 4).reshape(n, c * b * b, h // b, w // b)


def depth_to_space(x: torch.Tensor, b: int) -> torch.Tensor:
    """ONNX DepthToSpace (DCR): the inverse of :func:`space_to_depth`."""
    n, c, h, w = x.shape
    x = x.reshape(n, b, b, c // (b * b), h, w)
    return x.permute(0, 3, 4, 1, 5, 2).reshape(n, c // (b * b), h * b, w * b)


class _SpaceToDepth(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x, b):
        return space_to_depth(x, b)

    @staticmethod
    def symbolic(g, x, b):
        return g.op("SpaceToDepth", x, blocksize_i=b)


class _DepthToSpace(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x, b):
        return depth_to_space(x, b)

    @staticmethod
    def symbolic(g, x, b):
        return g.op("DepthToSpace", x, blocksize_i=b)


class SpaceToDepth(nn.Module):
    """Space-to-depth by ``block``; a single ONNX node when exported."""

    def __init__(self, block: int):
        super().__init__()
        self.block = block

    def forward(self, x):
        if torch.onnx.is_in_onnx_export():
            return _SpaceToDepth.apply(x, self.block)
        return space_to_depth(x, self.block)


class DepthToSpace(nn.Module):
    """Depth-to-space (DCR) by ``block``; a single ONNX node when exported."""

    def __init__(self, block: int):
        super().__init__()
        self.block = block

    def forward(self, x):
        if torch.onnx.is_in_onnx_export():
            return _DepthToSpace.apply(x, self.block)
        return depth_to_space(x, self.block)


class _ClampBackIntoRange(torch.autograd.Function):
    """Clip to [0, 1]; backward passes a saturated value's gradient only when the step
    it implies (``y -= lr * g``) moves the value back towards the range."""

    @staticmethod
    def forward(ctx, y):
        ctx.save_for_backward(y)
        return torch.clamp(y, 0.0, 1.0)

    @staticmethod
    def backward(ctx, g):
        (y,) = ctx.saved_tensors
        keep = ((y >= 0) & (y <= 1)) | ((y > 1) & (g > 0)) | ((y < 0) & (g < 0))
        return g * keep


def clamp01(y: torch.Tensor) -> torch.Tensor:
    """Clip to [0, 1]. While training, a saturated pixel still gets the gradient that
    brings it back into range (so it can learn its way out), but never one that pushes
    it further out: the loss cannot see how far out it is, and a plain straight-through
    clip let the white background's values grow without bound until the run diverged.
    The exported graph is a plain Clip."""
    if torch.is_grad_enabled() and y.requires_grad and not torch.onnx.is_in_onnx_export():
        return _ClampBackIntoRange.apply(y)
    return torch.clamp(y, 0.0, 1.0)


# --- paper (Table 1) --------------------------------------------------------
class ConvLayer(nn.Module):
    """Table 1 ConvLayer: reflection pad K//2, KxK conv with stride S, InstanceNorm, ReLU."""

    def __init__(self, cin: int, cout: int, k: int, stride: int = 1, relu: bool = True):
        super().__init__()
        self.pad = nn.ReflectionPad2d(k // 2)
        self.conv = nn.Conv2d(cin, cout, k, stride)
        self.norm = nn.InstanceNorm2d(cout, affine=True)
        self.relu = relu

    def forward(self, x):
        x = self.norm(self.conv(self.pad(x)))
        return F.relu(x) if self.relu else x


class ResidualBlock(nn.Module):
    """Two 3x3 ConvLayers with an identity skip (the second without ReLU)."""

    def __init__(self, ch: int):
        super().__init__()
        self.a = ConvLayer(ch, ch, 3)
        self.b = ConvLayer(ch, ch, 3, relu=False)

    def forward(self, x):
        return x + self.b(self.a(x))


class UpLayer(nn.Module):
    """Table 1 UpLayer: nearest x2 interpolation, then a ConvLayer."""

    def __init__(self, cin: int, cout: int, k: int = 3):
        super().__init__()
        self.conv = ConvLayer(cin, cout, k)

    def forward(self, x):
        return self.conv(F.interpolate(x, scale_factor=2.0, mode="nearest"))


class PaperNet(nn.Module):
    """The network of Table 1 (additive U-Net skips, five residual blocks)."""

    arch = "paper"
    stride = STRIDES["paper"]

    def __init__(self, in_ch: int = 3):
        super().__init__()
        self.in_ch = in_ch
        self.c1 = ConvLayer(in_ch, 8, 9)
        self.c2 = ConvLayer(8, 16, 3, stride=2)
        self.c3 = ConvLayer(16, 32, 3, stride=2)
        self.res = nn.Sequential(*[ResidualBlock(32) for _ in range(5)])
        self.up1 = UpLayer(32, 16)
        self.up2 = UpLayer(16, 8)
        self.pad = nn.ReflectionPad2d(4)
        self.out = nn.Conv2d(8, 3, 9)

    def forward(self, x, dist=None):
        """``x``: RGB; ``dist`` (the person's distance) is the fast net's filter's and is not read here."""
        y1 = self.c1(x)
        y2 = self.c2(y1)
        y3 = self.c3(y2)
        h = self.res(y3)
        h = self.up1(h + y3)
        h = self.up2(h + y2)
        return clamp01(self.out(self.pad(h + y1)))


# --- fast -------------------------------------------------------------------
def icnr_(weight: torch.Tensor, block: int, scale: float = 1.0) -> None:
    """ICNR init for a conv followed by DCR depth-to-space: every sub-pixel copy of an
    output channel starts with the same kernel, so the upsampled map starts as a
    nearest-neighbour upsample (no checkerboard)."""
    cout = weight.shape[0] // (block * block)
    base = torch.empty(cout, *weight.shape[1:])
    nn.init.kaiming_normal_(base, nonlinearity="relu")
    with torch.no_grad():
        # DCR channel index = (dy*b + dx) * cout + c: repeat the base block b*b times
        weight.copy_(base.repeat(block * block, 1, 1, 1) * scale)


def _res_blocks(width: int, n: int) -> nn.ModuleList:
    """``n`` residual blocks of two 3x3 convs; each second conv starts small (identity-like)."""
    blocks = nn.ModuleList(
        nn.ModuleList([nn.Conv2d(width, width, 3, padding=1), nn.Conv2d(width, width, 3, padding=1)]) for _ in range(n)
    )
    for pair in blocks:
        _, b = cast(nn.ModuleList, pair)  # each block is a ModuleList of two convs (see above)
        assert isinstance(b, nn.Conv2d)
        b.weight.data.mul_(0.1)
    return blocks


def _run_blocks(blocks: nn.ModuleList, h: torch.Tensor) -> torch.Tensor:
    for pair in blocks:
        a, b = cast(nn.ModuleList, pair)  # each block is a ModuleList of two convs
        h = F.relu(h + b(F.relu(a(h))))
    return h


class Smooth(nn.Module):
    """The fast net's reconstruction filter: a fixed 3x3 Gaussian of ``sigma`` pixels over the
    pixels the splats cover, none elsewhere. A splat square snaps from pixel to pixel as its point
    moves, so a texture edge in the splat image jumps where the target's glides, and a network that
    sees one frame cannot tell where between two pixels the edge is; half a pixel to a pixel of
    blur trades a little sharpness for steadiness in motion (bench/smooth.py). Blurring across the
    outline mixed the white background into the person's rim, the error a 6 m view is made of, so
    the blur is a normalised convolution: each covered pixel becomes the weighted mean of its
    covered neighbours, ``blur(y * c) / blur(c)``, and an uncovered one (background, a hole the net
    fills) keeps its value. Coverage ``c`` is where the splat pass drew: its splat code (the splat
    image's alpha, SplatParams.CODE_EDGE..1 on a splat, 0 elsewhere) above 0. An earlier coverage,
    the colour's distance from the white background, read white cloth as background and left the
    walking person's white suit unfiltered (walk flicker at 1 m 0.904 where the code gives 0.884).
    Nothing here is trained, and the weights are the design's (buffers that no file overrides): the
    net learns to sharpen before the filter where its losses ask."""

    kernel: torch.Tensor

    def __init__(self, channels: int, sigma: float | list):
        super().__init__()
        if not model_meta.good_sigma(sigma):
            raise ValueError(
                f"smooth must be a sigma > 0 or [metres, sigma] knots at increasing distances, got {sigma!r}"
            )
        self.sigma = [[float(d), float(v)] for d, v in sigma] if isinstance(sigma, (list, tuple)) else float(sigma)
        self.channels = channels
        if isinstance(self.sigma, float):  # one kernel for every image (by distance: made per batch, ``kernels``)
            self.register_buffer("kernel", gaussian3(self.sigma), persistent=False)

    def spec(self) -> dict[str, Any]:
        """The filter as the model metadata's ``filter`` states it (model_meta.KEYS)."""
        return {"sigma": self.sigma, "coverage": model_meta.FILTER_COVERAGE}

    @classmethod
    def of_spec(cls, spec: dict[str, Any], channels: int) -> Smooth:
        """The filter a model metadata's ``filter`` names (validated by model_meta.validate_model)."""
        return cls(channels, spec["sigma"])

    def kernels(self, n: int, dist: Any = None) -> torch.Tensor:
        """One 3x3 kernel per image of a batch of ``n`` (n, 1, 3, 3): ``sigma`` at each one's person
        distance ``dist`` (a number, or one per image) where sigma follows the distance."""
        if isinstance(self.sigma, float):
            return self.kernel.expand(n, 1, 3, 3)
        d = [None] * n if dist is None else torch.as_tensor(dist, dtype=torch.float64).reshape(-1).expand(n).tolist()
        return torch.cat([gaussian3(model_meta.filter_sigma(self.sigma, v)) for v in d])

    def forward(self, x: torch.Tensor, y: torch.Tensor, dist: Any = None) -> torch.Tensor:
        """``y`` (the net's image) filtered over the pixels where the splat code of ``x`` (the splat
        image it came from, ``data_channels`` of them: the code is channel 3) shows a splat; ``dist``:
        the person's distance (model_meta.filter_sigma), where the sigma follows it."""
        if x.shape[1] < 4:
            raise ValueError("the reconstruction filter reads the splat code: the input needs it as channel 3")
        n, ch, h, w = y.shape
        k = self.kernels(n, dist).to(y)
        c = (x[:, 3:4] > 0).to(y.dtype)
        pad = (1, 1, 1, 1)
        # each image its own kernel: the batch folded into the channels of one grouped convolution
        weight = F.conv2d(F.pad(c, pad, mode="replicate").reshape(1, n, h + 2, w + 2), k, groups=n)
        yc = F.pad(y * c, pad, mode="replicate").reshape(1, n * ch, h + 2, w + 2)
        mean = F.conv2d(yc, k.repeat_interleave(ch, 0), groups=n * ch).reshape(n, ch, h, w)
        # weight >= the centre tap where c = 1; the 1e-4 only keeps 0 / 0 away where c = 0
        return y + c * (mean / (weight.reshape(n, 1, h, w) + 1e-4) - y)


class FastNet(nn.Module):
    """Latency-first enhancer: context at 1/8 (and 1/16) resolution, a per-cell MLP at 1/4
    resolution over the 4x4 cell's own pixels, global residual on the input.
    Nothing runs at full resolution but the convs that read the input, one layout op, the residual
    add and the clip."""

    arch = "fast"
    stride = STRIDES["fast"]

    def __init__(
        self,
        width: int = 32,
        blocks: int = 2,
        mid: int = 16,
        hidden: int = 64,
        coarse: int = 0,
        in_ch: int = 3,
        smooth: float | list = 0.0,
        fill: float = 0.0,
    ):
        super().__init__()
        self.stride = stride("fast", coarse=coarse)
        self.in_ch = in_ch
        if not (math.isfinite(fill) and fill >= 0):
            raise ValueError(f"fill must be a fraction of the splat edge >= 0, got {fill!r}")
        self.fill = float(fill)  # the consumer's hole fill before the net (splat.fill; 0: none)
        self._register_load_state_dict_pre_hook(_upgrade_hook)  # files of the earlier layout load too
        # 8x8 patch embedding: a 1x1 conv over space-to-depth by 8 is this strided conv, which reads
        # the image where it is (onnxruntime spent a full-resolution pass on each SpaceToDepth)
        self.embed = nn.Conv2d(in_ch, width, 8, stride=8)
        self.head = nn.Conv2d(width, width, 3, padding=1)
        self.blocks = _res_blocks(width, blocks)
        if coarse:  # 1/16: space-to-depth 2 -> 1x1 -> residual blocks -> 1x1 -> depth-to-space 2
            self.down2 = SpaceToDepth(2)
            self.coarse_in = nn.Conv2d(width * 4, width, 1)
            self.coarse = _res_blocks(width, coarse)
            self.coarse_out = nn.Conv2d(width, width * 4, 1)
            self.up_coarse = DepthToSpace(2)
            nn.init.zeros_(self.coarse_out.weight)  # zero start: the branch adds nothing yet
            nn.init.zeros_(cast(torch.Tensor, self.coarse_out.bias))  # made with bias=True
        self.up2 = nn.Conv2d(width, mid * 4, 3, padding=1)  # -> depth-to-space 2 -> mid @ 1/4
        self.shuffle2 = DepthToSpace(2)
        # per 4x4 cell: context + the cell's 16 * in_ch input values -> hidden -> a delta for them; the
        # first layer's weights on the cell's own values are a 4x4 conv of stride 4 over the image
        self.mix = nn.Conv2d(mid, hidden, 1)
        self.cells = nn.Conv2d(in_ch, hidden, 4, stride=4, bias=False)
        self.out = nn.Conv2d(hidden, in_ch * 16, 1)
        self.shuffle4 = DepthToSpace(4)
        if (
            isinstance(smooth, (list, tuple)) or smooth > 0
        ):  # a sigma, or [metres, sigma] knots (model_meta.filter_sigma)
            self.smooth = Smooth(in_ch, smooth)
        icnr_(self.up2.weight, 2)
        nn.init.zeros_(self.out.weight)  # zero start: output == input
        for conv in (self.up2, self.out):
            assert conv.bias is not None  # made with bias=True
            nn.init.zeros_(conv.bias)

    def cell_features(self, x: torch.Tensor) -> torch.Tensor:
        """The per-cell MLP's hidden units at 1/4 resolution for ``x`` (``in_ch`` channels): the context
        and each 4x4 cell's own values, what the delta of its 16 pixels is read from."""
        h = F.relu(self.embed(x))
        h = _run_blocks(self.blocks, F.relu(self.head(h)))
        if hasattr(self, "coarse"):
            c = _run_blocks(self.coarse, F.relu(self.coarse_in(self.down2(h))))
            h = F.relu(h + self.up_coarse(self.coarse_out(c)))
        h = F.relu(self.shuffle2(self.up2(h)))
        return F.relu(self.mix(h) + self.cells(x))

    def forward(self, x, dist=None):
        """``x``: the network's ``in_ch`` channels, and with the filter the splat code as channel 3
        (``data_channels``: RGB + code for an RGB net); an exported graph takes ``in_ch``. ``dist``: each
        image's person distance in metres, for a filter whose sigma follows it (``Smooth.kernels``)."""
        data = x
        if x.shape[1] != self.in_ch:  # the code the filter reads, beside an RGB net's input
            x = x[:, : self.in_ch]
        y = x + self.shuffle4(self.out(self.cell_features(x)))
        if not hasattr(self, "smooth"):
            return clamp01(y)
        if torch.onnx.is_in_onnx_export():
            return y  # the filter and the clip are the consumer's (the metadata's "filter": apply_filter)
        # the filter before the clip: the net can outweigh it where a loss asks for a sharp edge (past [0, 1]
        # beside a white background, say), so it costs sharpness only where steadiness is worth more
        return clamp01(self.smooth(data, y, dist))

    def adopt(self, state: dict[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor], int]:
        """``state`` of a fast net with fewer input channels or another MLP width, fitted to
        this one so that it computes the same image: new input channels get zero weights (and
        so does the delta of a new output channel); a narrower MLP keeps the hidden units with
        the largest output weights, a wider one starts its new units with their fresh input
        weights and zero output weights. Returns the state (in this layout: ``upgrade_state``)
        and how many tensors were fitted."""
        state = upgrade_state(state)
        own = self.state_dict()
        names = ("embed.weight", "mix.weight", "mix.bias", "cells.weight", "out.weight", "out.bias")
        if any(k not in state for k in names):
            return state, 0
        c_old, h_old = state["embed.weight"].shape[1], state["mix.weight"].shape[0]
        c_new, h_new = self.in_ch, own["mix.weight"].shape[0]
        if (
            (c_old, h_old) == (c_new, h_new)
            or c_old > c_new
            or state["mix.weight"].shape[1] != own["mix.weight"].shape[1]
        ):
            return state, 0  # the same design, or one this cannot fit: shapes decide
        out_w = _regroup(state["out.weight"], 0, 16, c_new)
        keep = out_w.flatten(1).norm(dim=0).argsort(descending=True)[:h_new].sort().values
        mix_w, mix_b = state["mix.weight"][keep], state["mix.bias"][keep]
        cells_w, out_w = _widen(state["cells.weight"], c_new)[keep], out_w[:, keep]
        if h_new > h_old:  # new hidden units: their own initial input weights, zero output weights
            mix_w = torch.cat([mix_w, own["mix.weight"][h_old:]])
            mix_b = torch.cat([mix_b, own["mix.bias"][h_old:]])
            cells_w = torch.cat([cells_w, own["cells.weight"][h_old:]])
            out_w = torch.cat([out_w, out_w.new_zeros(out_w.shape[0], h_new - h_old, 1, 1)], dim=1)
        fitted = {
            "embed.weight": _widen(state["embed.weight"], c_new),
            "mix.weight": mix_w,
            "mix.bias": mix_b,
            "cells.weight": cells_w,
            "out.weight": out_w,
            "out.bias": _regroup(state["out.bias"], 0, 16, c_new),
        }
        return {**state, **fitted}, len(fitted)


def upgrade_state(state: dict[str, torch.Tensor], prefix: str = "") -> dict[str, torch.Tensor]:
    """A fast net's tensors of the earlier layout (files before 2026-12-23: the patch embedding a 1x1
    conv over space-to-depth by 8, the MLP's first layer one 1x1 conv over the context and the
    cell's space-to-depth by 4 together) in this one (``embed`` an 8x8 conv of stride 8, the MLP's
    weights on the cell's values ``cells``, a 4x4 conv of stride 4): the same network, tap (dy, dx)
    of channel c being ONNX space-to-depth channel (dy * b + dx) * C + c. Anything else: as it is."""
    embed, mix = state.get(prefix + "embed.weight"), state.get(prefix + "mix.weight")
    if embed is None or mix is None or embed.shape[-1] != 1 or prefix + "cells.weight" in state:
        return state
    c = embed.shape[1] // 64
    mid = mix.shape[1] - 16 * c

    def as_conv(w: torch.Tensor, b: int) -> torch.Tensor:
        return w.reshape(w.shape[0], b, b, c).permute(0, 3, 1, 2).contiguous()

    return {
        **state,
        prefix + "embed.weight": as_conv(embed, 8),
        prefix + "mix.weight": mix[:, :mid].contiguous(),
        prefix + "cells.weight": as_conv(mix[:, mid:], 4),
    }


def earlier_state(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The inverse of ``upgrade_state``: a fast net's tensors (or Adam's moments of them, laid out
    alike) in the earlier layout, in its order (``cells`` folded back into ``mix``), for the earlier
    graph bench/nn_latency times and the checkpoints of it the tests make. Anything else: as it is."""
    if "cells.weight" not in state:
        return state

    def as_1x1(w: torch.Tensor) -> torch.Tensor:  # tap (dy, dx) of channel c -> channel (dy * b + dx) * C + c
        return w.permute(0, 2, 3, 1).reshape(w.shape[0], -1, 1, 1)

    old = {k: v for k, v in state.items() if k != "cells.weight"}
    old["embed.weight"] = as_1x1(state["embed.weight"])
    old["mix.weight"] = torch.cat([state["mix.weight"], as_1x1(state["cells.weight"])], dim=1)
    return old


def _upgrade_hook(state: dict, prefix: str, *_args: Any) -> None:
    """load_state_dict's pre-hook: ``upgrade_state`` in place (a checkpoint of the earlier layout)."""
    new = upgrade_state(state, prefix)
    if new is not state:
        state.update(new)


def _widen(w: torch.Tensor, c_new: int) -> torch.Tensor:
    """A conv's weights over ``c_new`` input channels, those it lacks zero (they read nothing yet)."""
    return torch.cat([w, w.new_zeros(w.shape[0], c_new - w.shape[1], *w.shape[2:])], dim=1)


def _regroup(t: torch.Tensor, dim: int, blocks: int, c_new: int) -> torch.Tensor:
    """``t`` with its ``dim`` in space-to-depth layout (``blocks`` groups of C channels) widened
    to groups of ``c_new`` channels, the new ones zero."""
    c_old = t.shape[dim] // blocks
    shape = (*t.shape[:dim], blocks, c_old, *t.shape[dim + 1 :])
    g = t.reshape(shape)
    pad = list(shape)
    pad[dim + 1] = c_new - c_old
    g = torch.cat([g, g.new_zeros(pad)], dim=dim + 1)
    return g.reshape(*t.shape[:dim], blocks * c_new, *t.shape[dim + 1 :])


def gaussian3(sigma: float) -> torch.Tensor:
    """A 3x3 Gaussian of ``sigma`` pixels, normalised to sum 1 (shape 1, 1, 3, 3)."""
    g = torch.exp(-torch.tensor([1.0, 0.0, 1.0]) / (2 * sigma**2))
    k = g[:, None] * g[None, :]
    return (k / k.sum())[None, None]


def fill_spec(model: nn.Module) -> dict[str, Any] | None:
    """The model metadata's ``fill`` of a network: the hole fill (``splat.fill``) its consumer applies
    to the splat image before it, {'close': fraction of the splat edge}; None when it has none."""
    close = float(getattr(model, "fill", 0.0) or 0.0)
    return {"close": close} if close > 0 else None


def filter_spec(model: nn.Module) -> dict[str, Any] | None:
    """The model metadata's ``filter`` of a network: its reconstruction filter, which its exported
    graph leaves to the consumer; None when it has none."""
    smooth = getattr(model, "smooth", None)
    return smooth.spec() if isinstance(smooth, Smooth) else None


def apply_filter(spec: dict[str, Any] | None, x: torch.Tensor, y: torch.Tensor, dist: Any = None) -> torch.Tensor:
    """What a consumer does with an exported graph's output ``y`` for the splat image ``x`` it was
    fed from (``data_channels`` of them: the splat code as channel 3 where the filter reads it): the
    reconstruction filter the metadata's ``filter`` names, at the person's distance ``dist`` where its
    sigma follows it, then the clip to [0, 1] (the viewer's composite pass does the same in GLSL:
    web/src/nn/pipeline.ts). Without a filter the graph has clipped already and ``y`` is returned as it is."""
    if not spec:
        return y
    return torch.clamp(Smooth.of_spec(spec, y.shape[1])(x, y, dist), 0.0, 1.0)


def data_channels(model: nn.Module) -> int:
    """Channels of the splat image a network is run on in Python (model_meta.data_channels): its own
    input channels, and the splat code (channel 3) where its filter reads coverage from it."""
    return model_meta.data_channels(
        {"input_channels": in_channels(model), "filter": filter_spec(model), "fill": fill_spec(model)}
    )


def in_channels(model: nn.Module) -> int:
    """Input channels of a network of this module (3: RGB, 4: RGB + splat code)."""
    return int(getattr(model, "in_ch", 3))


def rgb_of(y: torch.Tensor) -> torch.Tensor:
    """The image of a network's output (its first three channels)."""
    return y[:, :3]


# --- factory and counters ---------------------------------------------------
def build(arch: str, **kwargs: Any) -> nn.Module:
    """A fresh network by name (``paper`` or ``fast``)."""
    if arch == "paper":
        return PaperNet(**kwargs)
    if arch == "fast":
        return FastNet(**kwargs)
    raise ValueError(f"unknown architecture {arch!r} (expected one of {ARCHS})")


def stride(arch: str, **kwargs: Any) -> int:
    """H and W of an input of ``build(arch, **kwargs)`` must be multiples of this."""
    if arch not in STRIDES:
        raise ValueError(f"unknown architecture {arch!r} (expected one of {ARCHS})")
    return STRIDES[arch] * (2 if arch == "fast" and kwargs.get("coarse") else 1)  # the 1/16 map tiles it too


def crop_to_stride(t: torch.Tensor, s: int) -> torch.Tensor:
    """Centre-crop H, W down to multiples of the stride ``s`` (what the nets take whole)."""
    h, w = t.shape[-2:]
    hh, ww = h // s * s, w // s * s
    y, x = (h - hh) // 2, (w - ww) // 2
    return t[..., y : y + hh, x : x + ww]


def count_params(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def count_macs(model: nn.Module, height: int = 720, width: int = 720) -> int:
    """Multiply-accumulates of one forward pass at ``height`` x ``width`` (``macs_of``)."""
    model.eval()
    return macs_of(model, torch.zeros(1, data_channels(model), height, width))


def macs_of(fn: Callable[..., Any], *inputs: torch.Tensor) -> int:
    """Multiply-accumulates of ``fn(*inputs)``: every convolution it runs (torch's FLOP counter, 2 FLOPs
    a MAC), module or functional (the filter's); the rest (adds, ReLUs, layout) is a rounding error of the work."""
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with torch.no_grad(), counter:
        fn(*inputs)
    return counter.get_total_flops() // 2
