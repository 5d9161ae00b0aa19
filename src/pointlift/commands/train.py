"""`pointlift train`: train an enhancement network on a pointlift dataset."""
from __future__ import annotations

HELP = "train the enhancement network (fast or paper) on a dataset of splat/target pairs"


def add_arguments(p) -> None:
    from ..nn.losses import DEFAULT_LOSS

    p.add_argument("dataset", help="dataset folder written by `pointlift generate` (manifest.json + PNGs)")
    p.add_argument("--out", required=True, metavar="RUN", help="run directory (checkpoints, log, run.json)")
    p.add_argument("--arch", default="fast", choices=("fast", "paper"), help="network (default fast)")
    p.add_argument("--loss", default=DEFAULT_LOSS,
                   help="loss terms name[:weight] joined by '+' from l1, ssim, stlpips_alex, stlpips_vgg, "
                        f"lpips, vgg, npbg (the last three need ImageNet weights; default {DEFAULT_LOSS})")
    length = p.add_mutually_exclusive_group()
    length.add_argument("--steps", type=int, help="optimiser steps")
    length.add_argument("--epochs", type=float, help="passes over the training views")
    p.add_argument("--batch", type=int, default=8, help="crops per process per step (default 8)")
    p.add_argument("--crop", type=int, default=128, help="crop size in px, a multiple of the stride (default 128)")
    p.add_argument("--lr", type=float, default=1e-3, help="Adam peak learning rate (default 1e-3)")
    p.add_argument("--clip-grad", type=float, default=0.5, metavar="NORM",
                   help="scale gradients down to this global L2 norm when larger (default 0.5)")
    p.add_argument("--schedule", default="cosine", choices=("cosine", "constant"),
                   help="learning rate over the run: cosine (5 %% warm-up, decay to 5 %% of --lr; default) or constant")
    p.add_argument("--val-subjects", metavar="A,B",
                   help="held-out subjects for validation ('none': no hold-out); default ~15%% of subjects")
    p.add_argument("--val-views", type=int, default=16, help="held-out views per validation (default 16)")
    p.add_argument("--save-every", type=int, default=200, help="checkpoint + validate every N steps (default 200)")
    p.add_argument("--resume", action="store_true", help="continue RUN from last.pt (same settings; may extend --steps)")
    p.add_argument("--device", default="auto", choices=("auto", "cpu", "cuda"), help="default: CUDA when present")
    p.add_argument("--seed", type=int, default=0, help="seed of weights, data order and crops (default 0)")
    p.add_argument("--workers", type=int, default=-1, help="data loader processes (default: from CPU count)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from ..errors import PointliftError
    from ..train import TrainConfig, train

    val = None
    if args.val_subjects is not None:
        val = [] if args.val_subjects.strip().lower() == "none" else \
            [v.strip() for v in args.val_subjects.split(",") if v.strip()]
    if not args.resume and args.steps is None and args.epochs is None:
        raise PointliftError("give --steps N or --epochs N")
    for name in ("batch", "crop", "save_every", "val_views"):
        if getattr(args, name) < 1:
            raise PointliftError(f"--{name.replace('_', '-')} must be >= 1")
    if args.steps is not None and args.steps < 1:
        raise PointliftError("--steps must be >= 1")
    cfg = TrainConfig(
        dataset=args.dataset, out=args.out, arch=args.arch, loss=args.loss, steps=args.steps,
        epochs=args.epochs, batch=args.batch, crop=args.crop, lr=args.lr, schedule=args.schedule, clip_grad=args.clip_grad, val_subjects=val,
        val_views=args.val_views, save_every=args.save_every, device=args.device, seed=args.seed,
        workers=args.workers, progress=not args.no_progress)
    info = train(cfg, resume=args.resume)
    if info:
        best = info.get("best_val")
        base = info.get("val_baseline")
        ratio = f" ({best / base:.2f}x the input's {base:.4f})" if best and base else ""
        print(f"{args.out}: {info['step']} steps in {info['wall_s']:.0f} s; best validation ST-LPIPS (alex) "
              f"{best:.4f} at step {info['best_step']}{ratio}" if best is not None else f"{args.out}: done")
    return 0
