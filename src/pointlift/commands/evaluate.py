"""`pointlift eval`: Table 3 (baseline vs model, per depth) for a run or an ONNX model."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = (
    "evaluate a run or model.onnx (onnxruntime) against the raw input: Table 3 per depth and density, flicker and "
    "stereo on tracks + image grid"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ..config_cli import add_config_arguments
    from ..evaluate import EvalConfig

    add_config_arguments(p, EvalConfig)


def run(args: argparse.Namespace) -> int:
    from ..config_cli import config_from_args
    from ..errors import PointliftError
    from ..evaluate import EvalConfig, evaluate
    from ..nn import metrics

    cfg = config_from_args(EvalConfig, args)
    bad = [m for m in cfg.metrics or [] if m not in metrics.METRICS]
    if bad:
        raise PointliftError(f"--metrics: unknown {', '.join(bad)} (choose from {', '.join(metrics.METRICS)})")
    if cfg.views is not None and cfg.views < 1:
        raise PointliftError("--views must be >= 1")
    result = evaluate(
        cfg.dataset,
        cfg.model,
        out=cfg.out,
        views=cfg.views,
        subjects=cfg.subjects or None,
        metric_names=cfg.metrics or None,
        progress=cfg.progress,
    )
    print((Path(result["out"]) / "eval.md").read_text())
    strip = ", strip.png" if (Path(result["out"]) / "strip.png").exists() else ""
    print(f"wrote {result['out']}/eval.md, eval.json, grid.png{strip}")
    return 0
