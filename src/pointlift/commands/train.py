"""`pointlift train`: train an enhancement network on a pointlift dataset."""

from __future__ import annotations

import argparse

HELP = "train the enhancement network (fast or paper) on a dataset of splat/target pairs"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ..config_cli import add_config_arguments
    from ..train import TrainConfig

    add_config_arguments(p, TrainConfig)
    p.add_argument(
        "--resume", action="store_true", help="continue RUN from last.pt (same settings; may extend --steps)"
    )


def run(args: argparse.Namespace) -> int:
    from ..config_cli import config_from_args
    from ..errors import PointliftError
    from ..train import TrainConfig, train

    if not args.resume and args.steps is None and args.epochs is None:
        raise PointliftError("give --steps N or --epochs N")
    for name in ("batch", "crop", "save_every", "val_views"):
        if getattr(args, name) < 1:
            raise PointliftError(f"--{name.replace('_', '-')} must be >= 1")
    if args.steps is not None and args.steps < 1:
        raise PointliftError("--steps must be >= 1")
    info = train(config_from_args(TrainConfig, args), resume=args.resume)
    if info:
        best = info.get("best_val")
        print(
            f"{args.out}: {info['step']} steps in {info['wall_s']:.0f} s; best validation {best:.3f}x the "
            f"input's ST-LPIPS (alex) (mean over densities) at step {info['best_step']}"
            if best is not None
            else f"{args.out}: done"
        )
    return 0
