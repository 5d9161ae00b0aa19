"""paper vs fast: latency at 720x720 (onnxruntime CPU and torch), MACs, params, and
training steps per second — measured interleaved in one run, reported as ratios."""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

import torch.nn.functional as F

from pointlift.export import export_model
from pointlift.nn.arch import (
    FILTER_DESIGN,
    DepthToSpace,
    FastNet,
    SpaceToDepth,
    _run_blocks,
    build,
    clamp01,
    count_macs,
    count_params,
    data_channels,
    earlier_state,
    in_channels,
    rgb_of,
)
from pointlift.nn.losses import Loss

SIZE = 720
QUICK = os.environ.get("POINTLIFT_BENCH_QUICK") == "1"


def _time(fn, reps):
    out = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def _session(path: Path, spin: bool):
    """An onnxruntime CPU session whose intra-op threads spin between runs (onnxruntime's default) or
    sleep: on this 2-core machine the spinning threads of a session slowed the runs of every model
    (paper 157 -> 190-265 ms) and the more so the more sessions were loaded, fast the most."""
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.add_session_config_entry("session.intra_op.allow_spinning", "1" if spin else "0")
    return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])


class SpaceToDepthGraph(torch.nn.Module):
    """A fast net (without the 1/16 branch) computed as it was exported before 2026-12-23, the same
    weights giving the same image: the image laid out by space-to-depth by 8 and by 4 for 1x1 convs
    (the patch embedding; the MLP's first layer over the context concatenated with the cell's
    values) and the delta added in that layout, where the net now reads the image with an 8x8 and a
    4x4 conv of stride 8 and 4 and adds the delta to it (tests/test_nn.py holds the two equal)."""

    def __init__(self, net: FastNet):
        super().__init__()
        self.net, self.arch, self.stride, self.in_ch = net, net.arch, net.stride, net.in_ch
        self.down8, self.down4, self.up4 = SpaceToDepth(8), SpaceToDepth(4), DepthToSpace(4)
        if hasattr(net, "smooth"):
            self.smooth = net.smooth

    def forward(self, x, dist=None):
        n, data = self.net, x
        x = x[:, : self.in_ch]
        old = earlier_state(dict(n.named_parameters()))  # the same weights in the earlier layout (differentiable)
        h = F.relu(F.conv2d(self.down8(x), old["embed.weight"], n.embed.bias))
        h = _run_blocks(n.blocks, F.relu(n.head(h)))
        h = F.relu(n.shuffle2(n.up2(h)))
        x4 = self.down4(x)
        y = self.up4(x4 + n.out(F.relu(F.conv2d(torch.cat([h, x4], dim=1), old["mix.weight"], n.mix.bias))))
        if not hasattr(self, "smooth"):
            return clamp01(y)
        return y if torch.onnx.is_in_onnx_export() else clamp01(self.smooth(data, y, dist))


def _time_alone(path: Path, x: np.ndarray, reps: int) -> list[float]:
    """``reps`` runs of a spinning session (onnxruntime's default) loaded on its own, after a warm-up."""
    session = _session(path, spin=True)
    session.run(None, {"input": x})
    return _time(lambda: session.run(None, {"input": x}), reps)


def run() -> dict:
    import onnxruntime as ort

    reps = 3 if QUICK else 20
    # "fast (1/8 + 1/16)": the fast net with its coarse context branch (bench/context.py);
    # "fast + code": with the splat code as a fourth input channel (bench/code.py); "fast + filter": with
    # the reconstruction filter (bench/smooth.py), which its graph leaves to the viewer's composite pass:
    # onnxruntime runs its network, torch the filter too (bench/web_nn.py times the composite); "..., space-
    # to-depth graph": the shipped design as its graph was before 2026-12-23 (SpaceToDepthGraph)
    designs = {
        "paper": lambda: build("paper"),
        "fast": lambda: build("fast"),
        "fast (1/8 + 1/16)": lambda: build("fast", blocks=1, coarse=3),
        "fast + code": lambda: build("fast", in_ch=4, hidden=44),
        "fast + filter": lambda: build("fast", **FILTER_DESIGN),
        "fast + filter, space-to-depth graph": lambda: SpaceToDepthGraph(build("fast", **FILTER_DESIGN)),
    }
    archs = tuple(designs)
    torch.manual_seed(0)
    nets = {a: make().eval() for a, make in designs.items()}
    x4 = np.random.default_rng(0).random((1, 4, SIZE, SIZE), dtype=np.float32)
    xs = {a: np.ascontiguousarray(x4[:, : in_channels(nets[a])]) for a in archs}  # each graph's own input channels
    # torch runs the whole model: with the filter, on the splat code too (data_channels)
    xts = {a: torch.from_numpy(np.ascontiguousarray(x4[:, : data_channels(nets[a])])) for a in archs}
    sessions, paths = {}, {}
    tmp = tempfile.TemporaryDirectory()
    for i, a in enumerate(archs):
        paths[a] = Path(tmp.name) / f"net{i}.onnx"
        export_model(nets[a], paths[a], {"tile": SIZE, "splat": {}, "input_points": {}, "eval": {}, "training": {}})
        sessions[a] = _session(paths[a], spin=False)
    ort_ms = {a: [] for a in archs}
    spin_ms = {a: [] for a in archs}
    torch_ms = {a: [] for a in archs}
    for a in archs:  # warm-up
        sessions[a].run(None, {"input": xs[a]})
    # one engine at a time, the networks interleaved within it (they see the same machine load): the
    # threads of one engine that spin after its run (torch's OpenMP, onnxruntime by default) would slow the other's
    for _ in range(reps):
        for a in archs:
            ort_ms[a] += _time(lambda: sessions[a].run(None, {"input": xs[a]}), 1)
    # onnxruntime's spinning default as an application has it: one session loaded at a time (the threads
    # of six loaded sessions spinning after their runs made this column a measure of each other, 30-50 ms
    # for the same fast net), the networks taking turns in rounds of a few runs
    rounds = 1 if QUICK else 4
    for _ in range(rounds):
        for a in archs:
            spin_ms[a] += _time_alone(paths[a], xs[a], reps // rounds)
    tmp.cleanup()
    with torch.no_grad():
        for _ in range(reps):
            for a in archs:
                torch_ms[a] += _time(lambda: nets[a](xts[a]), 1)

    # training steps per second (CPU, batch 4 of 128^2 crops, default loss)
    loss_fn = Loss("stlpips_alex+l1")
    steps_s = {}
    g = torch.Generator().manual_seed(0)
    xb, yb = torch.rand(4, 4, 128, 128, generator=g), torch.rand(4, 3, 128, 128, generator=g)
    for a, make in designs.items():
        net = make().train()
        opt = torch.optim.Adam(net.parameters(), 1e-3)
        xa = xb[:, : data_channels(net)]

        def step():
            loss, _ = loss_fn(rgb_of(net(xa)), yb)
            opt.zero_grad()
            loss.backward()
            opt.step()

        step()
        steps_s[a] = 1.0 / statistics.median(_time(step, 2 if QUICK else 5))

    med = {a: statistics.median(ort_ms[a]) * 1e3 for a in archs}
    smed = {a: statistics.median(spin_ms[a]) * 1e3 for a in archs}
    tmed = {a: statistics.median(torch_ms[a]) * 1e3 for a in archs}
    rows = []
    for a in archs:
        rows.append(
            {
                "arch": a,
                "params": count_params(nets[a]),
                "GMAC @720²": round(count_macs(nets[a], SIZE, SIZE) / 1e9, 3),
                "onnxruntime ms": round(med[a], 1),
                "speed-up vs paper (ort)": round(med["paper"] / med[a], 1),
                "ort ms, threads spinning": round(smed[a], 1),
                "speed-up (spinning)": round(smed["paper"] / smed[a], 1),
                "torch ms": round(tmed[a], 1),
                "speed-up vs paper (torch)": round(tmed["paper"] / tmed[a], 1),
                "train steps/s (4×128², CPU)": round(steps_s[a], 2),
            }
        )
    return {
        "name": "nn_latency",
        "title": f"Enhancement network latency at {SIZE}×{SIZE}: paper (Table 1) vs fast (and variants of fast)",
        "rows": rows,
        "notes": [
            f"median of {reps} interleaved single-image runs, NCHW float32, onnxruntime {ort.__version__} "
            f"CPUExecutionProvider (default thread count; threads sleep between runs: "
            f"session.intra_op.allow_spinning 0) and torch {torch.__version__} eager, on {os.cpu_count()} CPUs",
            "ort ms, threads spinning: onnxruntime's default (allow_spinning 1), one session loaded at a time, the "
            f"networks taking turns in {rounds} rounds: on few cores the threads that spin between runs take the "
            "cores from the work, the more sessions the more",
            "each engine timed on its own (onnxruntime, onnxruntime spinning, torch), the networks interleaved within it",
            "training steps/s: Adam step with the stlpips_alex+l1 loss on a batch of 4 random 128² crops",
            "fast + filter: onnxruntime runs its graph, which ends before the filter (the model metadata's "
            "'filter'; the viewer's composite pass applies it: bench/web_nn.py); torch runs the filter too",
            "fast + filter, space-to-depth graph: the same network as its graph was before 2026-12-23, the image laid "
            "out by space-to-depth by 8 and 4 for 1x1 convs, where the net now reads it with an 8x8 and a 4x4 conv of "
            "stride 8 and 4",
        ],
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
