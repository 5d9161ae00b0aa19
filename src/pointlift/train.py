"""Training: ``pointlift train DATASET --arch fast --loss ... --out RUN``.

A run directory holds::

    run.json     the configuration, the subject split, dataset facts (SplatParams,
                 input density, image size), progress, wall time, hardware
    last.pt      latest checkpoint: model, Adam state, step, RNG states, best so far
    best.pt      checkpoint with the lowest validation ST-LPIPS (alex) so far
    log.csv      one row per logged step (loss terms, speed, validation, monitor)
    loss.png     the loss curve and validation (and monitor) ST-LPIPS over the input's

Design choices:
- Validation is on held-out *subjects* (people the net never sees), full
  views spread over the depths; ``best.pt`` is chosen on it. ``--monitor-subjects``
  are scored the same way at each validation but never choose a checkpoint: the
  curve of both shows whether validation progress predicts held-out people.
  ``--val-data`` / ``--monitor-data`` score them on their own datasets instead, e.g.
  every camera at the model card's four densities. The score is ``density_ratio``
  (``pointlift.validation``): the model card's density table (ST-LPIPS model / input
  per input density) averaged over the densities.
- Tracks count once (frame 0; ``PairDataset(first_frames=True)``) in training,
  validation and monitoring. ``--temporal W`` adds W x ``temporal_loss`` between
  frame 0 and frame 1 of each pair, both through one forward; the image loss
  stays on frame 0, so a W > 0 run sees the same image-loss samples as W = 0 and
  the ablation isolates the temporal term. ``--shift W`` likewise adds W x ``shift_loss``
  between the crop and the same input cut a few pixels off the net's grid (a third
  part of the same forward).
- Data order and crops are pure functions of (seed, global sample position)
  (``pointlift.data.dataset``), so ``--resume`` continues exactly: N steps
  straight equal N/2 steps + resume N/2 steps. Checkpoints are written
  atomically (temp file + rename) every ``--save-every`` steps, at the end, and
  on Ctrl-C (then the run exits with status 130).
- The learning rate follows ``--schedule`` (default cosine: 5 % warm-up, then
  decay to ``LR_FLOOR`` of the peak), a pure function of (step, total steps):
  a resume with the same ``--steps`` continues the very same curve, while
  extending ``--steps`` on resume stretches the rest of it (the remaining
  steps follow the longer run's curve, not the one first planned).
- Under ``torchrun`` each process takes its slice of every global batch (the
  DistributedSampler idea, without its RNG) and gradients are averaged by
  DistributedDataParallel: 2 processes x batch B == 1 process x batch 2B.
  gloo on CPU, nccl on CUDA. AMP (bf16, else fp16 with a scaler) and
  channels-last are used on CUDA only.
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import math
import os
import platform
import signal
import socket
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import IO, Literal, cast

import numpy as np
import torch

from .data.dataset import (
    PARTNER_KEYS,
    SHIFT_KEY,
    CropStream,
    PairDataset,
    StepSampler,
    spread_over_depths,
    subjects_of,
)
from .atomic import atomic_json, atomic_path
from .config_cli import option
from .data.manifest import Manifest
from .errors import PointliftError, fail
from .nn.arch import FastNet, build, count_params, data_channels, rgb_of
from .nn.checkpoint import design_of, init_weights, resume_state, rng_state
from .nn.refit import refit_output, wider_reference
from .nn.losses import DEFAULT_LOSS, EXTRA_TERMS, Loss, outline_loss, shift_loss, temporal_loss
from .splat.params import SplatParams
from .validation import VAL_SCORE, Scored, ratio_curve, scoring_data


def _subject_list(text: str) -> list[str]:
    """``--val-subjects A,B``; ``none`` = no hold-out."""
    return [] if text.strip().lower() == "none" else [v.strip() for v in text.split(",") if v.strip()]


def _json_object(text: str) -> dict:
    """``--arch-kwargs '{"coarse": 0}'``."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not JSON ({exc.msg})") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("expected a JSON object of keyword arguments")
    return value


@dataclass
class TrainConfig:
    """Everything that defines a run (saved in run.json; ``--resume`` reuses it). The fields are
    the ``pointlift train`` flags (``pointlift.config_cli``)."""

    dataset: str = option(positional=True)
    """Dataset folder written by ``pointlift generate`` (manifest.json + PNG pairs)."""
    out: str = option(metavar="RUN")
    """Run directory (checkpoints, log, run.json)."""
    arch: Literal["fast", "paper"] = "fast"
    """Network."""
    loss: str = DEFAULT_LOSS
    """Loss terms ``name[:weight]`` joined by ``+`` from l1, ssim, stlpips_alex, stlpips_vgg, lpips, vgg, npbg
    (the last three need ImageNet weights)."""
    steps: int | None = option(None, group="length")
    """Optimiser steps (global batches); or give ``--epochs``."""
    epochs: float | None = option(None, group="length")
    """Passes over the training views (converted to steps)."""
    batch: int = 8
    """Crops per process per step."""
    crop: int = 128
    """Training crop size in px, a multiple of the arch stride."""
    lr: float = 1e-3
    """Adam peak learning rate."""
    clip_grad: float = option(0.5, metavar="NORM")
    """Gradients are scaled down to this global L2 norm when larger (the fast net's norm is
    ~0.07 per step on 8 crops of 128², with spikes to 0.3 early)."""
    schedule: Literal["cosine", "constant"] = "cosine"
    """Learning rate over the run: ``cosine``: linear warm-up over the first 5 % of steps, then cosine
    decay to ``lr * LR_FLOOR`` (5 %); ``constant``: ``lr`` throughout."""
    val_subjects: list | None = option(None, metavar="A,B", parse=_subject_list)
    """Held-out subjects for validation (``none``: no hold-out); default about 15 % of subjects
    (at least 1), picked by seed."""
    val_views: int = 16
    """Held-out views per validation (spread over depths and densities)."""
    val_data: str | None = option(None, metavar="DIR")
    """Validate on this dataset (its people must not train) instead of the validation people's views in
    DATASET: e.g. theirs from ``pointlift generate --points-levels 10000,30000,100000,300000``, so every
    density weighs the same."""
    monitor_subjects: list = option(default_factory=list, metavar="A,B", parse=_subject_list)
    """Subjects scored like the validation ones at every validation (log.csv ``monitor_ratio``,
    loss.png) but never used to choose best.pt, nor trained on; default none."""
    monitor_data: str | None = option(None, metavar="DIR")
    """Monitor on this dataset (its people must not train), like ``--val-data``."""
    temporal: float = option(0.0, metavar="W")
    """Weight of the temporal term: W x mean over the foreground of |(out_b - out_a) - (target_b - target_a)|
    for the two frames of each track (a dataset from ``pointlift generate --pair-step 2``); 0 = off."""
    outline: float = option(0.0, metavar="W")
    """Weight of the outline term: W x |out - target| where the input's splats and the target's person
    disagree (spill past the outline and holes) and a few pixels around, averaged over the crop
    (``outline_loss``): those pixels count 1 + W times in an L1 of weight 1; 0 = off."""
    shift: float = option(0.0, metavar="W")
    """Weight of the shift term: W x mean |out(input displaced by (dy, dx) px) - out(input) displaced|
    over the windows' overlap (``shift_loss``; (dy, dx) random, off the net's grid): the same scene a
    pixel further must give the same image, so a moving camera and the two eyes see no shimmer; 0 = off."""
    recolour: float = option(0.0, metavar="P")
    """Fraction of training crops whose RGB channels (input and target alike) are put in another order:
    the clothes a user brings come in any colour, and a net trained on the training people's palette
    shifts colours it never saw (the splat pass does not change a colour, so neither should the net)."""
    init: str | None = option(None, metavar="MODEL.onnx|CKPT")
    """Start from these weights: a pointlift ONNX model or a checkpoint of the same arch (e.g. the
    shipped default, to continue it under other data); default random weights."""
    save_every: int = 200
    """Checkpoint and validate every N steps."""
    log_every: int = option(1, cli=False)
    """Write a log.csv row every this many steps."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """``auto``: CUDA when present."""
    seed: int = 0
    """Seeds the weights, the data order and the crops."""
    workers: int = option(-1, show_default="-1: from the CPU count")
    """DataLoader worker processes."""
    progress: bool = True
    """Show a progress bar (``--no-progress``: none)."""
    arch_kwargs: dict = option(default_factory=dict, metavar="JSON", parse=_json_object)
    """Keyword arguments of the architecture as a JSON object, e.g. ``{"blocks": 1, "coarse": 3}``: the
    fast net with a 1/16 context branch (``pointlift.nn.arch``). Empty with ``--init``: the design that
    model was made with (recorded in its metadata)."""


REFIT_VIEWS = 16
"""Training inputs (whole views, spread over depths) the output layer of a narrowed MLP is refitted on."""

LR_FLOOR = 0.05
"""The cosine schedule ends at this fraction of the peak learning rate."""


def lr_at(cfg: TrainConfig, step: int, total: int) -> float:
    """Learning rate of optimiser step ``step`` (0-based) of ``total``: a pure
    function of the step, so a resumed run follows the same curve."""
    if cfg.schedule == "constant" or total <= 1:
        return cfg.lr
    warm = max(1, total // 20)
    if step < warm:
        return cfg.lr * (step + 1) / warm
    t = (step - warm) / max(1, total - 1 - warm)
    return cfg.lr * (LR_FLOOR + (1 - LR_FLOOR) * 0.5 * (1 + math.cos(math.pi * t)))


# --- helpers --------------------------------------------------------------------
def _save_checkpoint(obj: dict, path: Path) -> None:
    with atomic_path(path) as tmp:
        torch.save(obj, tmp)


def hardware(device: torch.device) -> str:
    """A short description of what ran the training."""
    if device.type == "cuda":
        return f"{torch.cuda.get_device_name(device)} (CUDA {torch.version.cuda})"
    return (
        f"CPU {platform.processor() or platform.machine()}, {os.cpu_count()} cores, {torch.get_num_threads()} threads"
    )


def pick_device(name: str) -> torch.device:
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise PointliftError("--device cuda: no CUDA device is available here")
    if name not in ("cpu", "cuda"):
        raise PointliftError(f"--device {name!r}: expected auto, cpu or cuda")
    if name == "cuda":
        return torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
    return torch.device("cpu")


def split_subjects(
    folder: str | Path, val_subjects: list | None, seed: int, monitor: list | None = None
) -> tuple[list, list]:
    """(train, val) subject names. ``val_subjects`` = [] means no hold-out
    (validation then runs on training views, which run.json records). ``monitor`` subjects are
    neither trained on nor picked for validation."""
    names = subjects_of(folder)
    manifest = Path(folder) / "manifest.json"

    def known(flag: str, wanted: list, have: list) -> None:
        unknown = [w for w in wanted if w not in have]
        if unknown:
            raise fail(manifest, f"{flag}: no subject(s) {', '.join(unknown)} (have: {', '.join(have)})")

    monitor = list(monitor or [])
    known("--monitor-subjects", monitor, names)
    names = [n for n in names if n not in set(monitor)]
    if val_subjects is None:
        if len(names) < 2:
            raise fail(
                manifest,
                "needs at least 2 subjects to hold one out for validation (or pass --val-subjects none)",
            )
        n_val = max(1, round(0.15 * len(names)))
        order = np.random.default_rng(seed).permutation(len(names))
        val = sorted(names[i] for i in order[:n_val])
    else:
        val = list(val_subjects)
        both = [v for v in val if v in set(monitor)]
        if both:
            raise fail(
                manifest,
                f"--val-subjects and --monitor-subjects overlap ({', '.join(both)}): monitor people must stay unseen",
            )
        known("--val-subjects", val, names)
    train = [n for n in names if n not in set(val)]
    if not train:
        raise fail(manifest, "no subjects left for training after the hold-out")
    return train, val


def plot_log(run: Path) -> None:
    """loss.png from log.csv (training loss, smoothed, and validation ST-LPIPS)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(run / "log.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    steps = np.array([int(r["step"]) for r in rows])
    loss = np.array([float(r["loss"]) for r in rows])
    k = max(1, len(loss) // 50)
    smooth = np.convolve(loss, np.ones(k) / k, mode="valid")
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    ax.plot(steps, loss, color="0.8", lw=0.8, label="train loss")
    ax.plot(steps[k - 1 :], smooth, color="C0", lw=1.5, label=f"train loss (mean of {k})")
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    info = json.loads((run / "run.json").read_text())
    curves = {name: ratio_curve(rows, info, name) for name in ("val", "monitor")}
    if curves["val"]:
        # ratios over the input's score, so validation and monitor people share one axis
        ax2 = ax.twinx()
        for (name, pts), colour in zip(curves.items(), ("C3", "C2")):
            if pts:
                xs, ys = zip(*pts)
                ax2.plot(xs, ys, "o-", color=colour, ms=3, label=f"{name} ST-LPIPS (alex) / input")
        ax2.axhline(1.0, color="0.4", ls="--", lw=0.8, label="input")
        ax2.set_ylabel("ST-LPIPS (alex), model / input")
        ax2.legend(loc="upper right", fontsize=8)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(run.name)
    fig.tight_layout()
    with atomic_path(run / "loss.png") as tmp:
        fig.savefig(tmp)
    plt.close(fig)


# --- the loop ---------------------------------------------------------------------
def train(cfg: TrainConfig, resume: bool = False, stop_at: int | None = None) -> dict:
    """Train (or continue) the run ``cfg.out``; returns the final run.json dict.
    ``stop_at``: behave as if Ctrl-C came during that step (save, raise
    KeyboardInterrupt) — a run interrupted mid-schedule, on demand."""
    run = Path(cfg.out)
    if resume:
        if not (run / "last.pt").exists():
            raise fail(run, "nothing to resume (no last.pt)")
        try:
            saved = json.loads((run / "run.json").read_text())["config"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise fail(run / "run.json", f"not the record of a run ({type(exc).__name__}: {exc})") from None
        # the run's own settings win; only its length, device, workers and bar may change
        if cfg.steps is not None or cfg.epochs is not None:
            saved["steps"], saved["epochs"] = cfg.steps, cfg.epochs
        saved.update(device=cfg.device, progress=cfg.progress, workers=cfg.workers)
        cfg = TrainConfig(**saved)
    elif (run / "last.pt").exists():
        raise fail(run, "a run is already there (pass --resume to continue it, or choose another --out)")
    if (cfg.steps is None) == (cfg.epochs is None):
        raise PointliftError("give exactly one of --steps or --epochs")

    # distributed set-up (torchrun sets WORLD_SIZE, RANK, LOCAL_RANK)
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    device = pick_device(cfg.device)
    distributed = world > 1
    if distributed:
        import torch.distributed as dist

        if device.type == "cuda":
            torch.cuda.set_device(device)
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    trainer = None
    try:
        trainer = Trainer(cfg, run, device, rank, world, resume, stop_at)
        info = trainer.run()
        if distributed:
            dist.barrier()  # the other ranks wait for the main one's last save: all leave together
        return info
    finally:
        if distributed:
            # Free the DDP wrapper (it holds the process group) while the interpreter is alive:
            # a gloo group destroyed during interpreter shutdown aborts with a joinable thread.
            del trainer
            gc.collect()
            dist.destroy_process_group()


class Trainer:
    """One process's share of a run: ``setup`` (data, model, optimiser, resumed state, run.json),
    ``step`` (one optimiser step), ``validate_and_checkpoint``, ``log``; ``run`` loops them.

    Construction does the set-up; the order of everything that draws random numbers (weights,
    then the loader) is what makes resume and DDP runs match bit for bit.
    """

    def __init__(
        self,
        cfg: TrainConfig,
        run: Path,
        device: torch.device,
        rank: int = 0,
        world: int = 1,
        resume: bool = False,
        stop_at: int | None = None,
    ) -> None:
        self.cfg, self.run_dir, self.device, self.rank, self.world = cfg, run, device, rank, world
        self.main = rank == 0
        self.stop_at = stop_at
        self.stop = False
        """Set by Ctrl-C (or ``stop_at``): finish the current step, save, exit 130."""
        self.done = 0
        """Optimiser steps taken so far (the global step)."""
        self.best_val = float("inf")
        self.best_step: int | None = None
        self.wall = 0.0
        """Seconds spent in training steps (validation excluded), over every resume."""
        self.info: dict = {}
        """run.json (written by the main process only)."""
        self._log_file: IO[str] | None = None
        self._writer: csv.DictWriter | None = None
        self.setup(resume)

    # --- set-up -----------------------------------------------------------------------
    def setup(self, resume: bool) -> None:
        cfg, device = self.cfg, self.device
        torch.manual_seed(cfg.seed)
        if cfg.init and not cfg.arch_kwargs:  # continue a model in its own design (e.g. its output filter)
            cfg.arch_kwargs = design_of(cfg.init, cfg.arch)
        try:
            self.model = build(cfg.arch, **cfg.arch_kwargs)
        except TypeError as exc:  # an unknown keyword of the architecture
            raise PointliftError(f"--arch-kwargs: {cfg.arch}: {exc}") from None
        self.s = s = cast(int, self.model.stride)  # nn.Module types attributes as tensors
        if cfg.crop % s:
            raise PointliftError(f"--crop {cfg.crop} must be a multiple of {s} (the stride of {cfg.arch})")
        manifest = Manifest.load(cfg.dataset)
        for flag in EXTRA_TERMS:
            if not getattr(cfg, flag) >= 0:
                raise PointliftError(f"--{flag} {getattr(cfg, flag)}: expected a weight >= 0")
        if not 0 <= cfg.recolour <= 1:
            raise PointliftError(f"--recolour {cfg.recolour}: expected a fraction in [0, 1]")
        self.background = tuple(SplatParams.from_dict(manifest.splat).background)  # the splat pass's clear colour
        train_subjects, val_subjects = split_subjects(cfg.dataset, cfg.val_subjects, cfg.seed, cfg.monitor_subjects)
        cfg.val_subjects = val_subjects
        c = data_channels(self.model)  # the net's input channels, and the splat code where its filter reads it
        fill = float(getattr(self.model, "fill", 0.0))  # its hole fill: every input filled as the viewer fills it
        self.pairs = PairDataset(cfg.dataset, train_subjects, first_frames=True, channels=c, fill=fill)
        val_pairs = (
            scoring_data("--val-data", cfg.val_data, manifest, train_subjects + cfg.monitor_subjects, c, fill)
            if cfg.val_data
            else PairDataset(cfg.dataset, val_subjects or train_subjects, first_frames=True, channels=c, fill=fill)
        )
        self.val = Scored(val_pairs, cfg.val_views)
        self.mon: Scored | None = None
        if cfg.monitor_data:
            not_theirs = train_subjects + val_subjects + sorted({v.subject for v in val_pairs.views})
            self.mon = Scored(
                scoring_data("--monitor-data", cfg.monitor_data, manifest, not_theirs, c, fill), cfg.val_views
            )
        elif cfg.monitor_subjects:
            self.mon = Scored(
                PairDataset(cfg.dataset, cfg.monitor_subjects, first_frames=True, channels=c, fill=fill), cfg.val_views
            )
        if cfg.temporal > 0 and not any(self.pairs.partner_of(i) for i in range(len(self.pairs))):
            raise fail(
                Path(cfg.dataset) / "manifest.json",
                f"--temporal {cfg.temporal:g}: no training view has a partner frame (make pairs with "
                "`pointlift generate --pair-step 2`)",
            )
        self.stream = CropStream(
            self.pairs,
            cfg.crop,
            cfg.seed,
            partners=cfg.temporal > 0,
            shift=s if cfg.shift > 0 else 0,
            recolour=cfg.recolour,
        )
        self.per_step = cfg.batch * self.world
        self.total = (
            cfg.steps if cfg.steps is not None else math.ceil((cfg.epochs or 0.0) * len(self.pairs) / self.per_step)
        )

        self.init_from = None
        if cfg.init and not resume:  # (a resumed run has its own weights; the record keeps what it began from)
            self.init_from = init_weights(cfg.init, self.model, cfg.arch)
            # a narrower MLP than the init model's: its output layer as close to that model as least squares gets
            reference = wider_reference(cfg.init, self.model, cfg.arch)
            if reference is not None:
                views = spread_over_depths(self.pairs.views, REFIT_VIEWS)
                model = cast(FastNet, self.model)  # wider_reference found one: a fast net
                refit_output(reference, model, (self.pairs[i]["input"][None] for i in views))
                self.init_from += f"; output layer refitted by least squares on {len(views)} training inputs"
        self.opt = torch.optim.Adam(self.model.parameters(), lr=cfg.lr)
        self.loss_fn = Loss(cfg.loss, device)  # fails early when a weights file is missing
        self.use_amp = device.type == "cuda"
        self.amp_dtype = torch.bfloat16 if self.use_amp and torch.cuda.is_bf16_supported() else torch.float16
        self.scaler = torch.amp.GradScaler("cuda", enabled=self.use_amp and self.amp_dtype == torch.float16)
        if resume:
            self._restore(self.run_dir / "last.pt")
        self.model.to(device)
        for st in self.opt.state.values():  # optimiser moments follow the model to its device
            for k, v in st.items():
                if torch.is_tensor(v) and k != "step":
                    st[k] = v.to(device)
        if device.type == "cuda":
            self.model = self.model.to(memory_format=torch.channels_last)
        self.net: torch.nn.Module = self.model
        if self.world > 1:
            from torch.nn.parallel import DistributedDataParallel as DDP

            self.net = DDP(self.model, device_ids=[device.index] if device.type == "cuda" else None)
        if self.main:
            self._write_run_info(manifest, train_subjects, val_subjects, resume)

    def _restore(self, path: Path) -> None:
        """Model, optimiser, scaler, progress and RNG states of a checkpoint."""
        self.done, self.best_val, self.best_step, self.wall = resume_state(path, self.model, self.opt, self.scaler)

    def _write_run_info(self, manifest: Manifest, train_subjects: list, val_subjects: list, resume: bool) -> None:
        cfg, run = self.cfg, self.run_dir
        run.mkdir(parents=True, exist_ok=True)
        self.info = json.loads((run / "run.json").read_text()) if resume else {}
        if resume and self.info.get("val_score") != VAL_SCORE:  # an older run's best was another score
            self.best_val, self.best_step = float("inf"), None
        self.info["val_score"] = VAL_SCORE
        w, h = manifest.size
        self.info.update(
            {
                "config": asdict(cfg),
                "dataset": str(Path(cfg.dataset).resolve()),
                "arch": cfg.arch,
                "loss": self.loss_fn.spec,
                "steps": self.total,
                "epochs": round(self.total * self.per_step / len(self.pairs), 3),
                "batch": cfg.batch,
                "crop": cfg.crop,
                "lr": cfg.lr,
                "seed": cfg.seed,
                "world_size": self.world,
                "train_subjects": train_subjects,
                "val_subjects": val_subjects,
                "val_split": "subjects" if val_subjects else "none (validation on training views)",
                "train_views": len(self.pairs),
                "val_data": str(Path(cfg.val_data).resolve()) if cfg.val_data else None,
                "val_views": self.val.ids,
                "monitor_subjects": list(cfg.monitor_subjects),
                "monitor_data": str(Path(cfg.monitor_data).resolve()) if cfg.monitor_data else None,
                "monitor_views": self.mon.ids if self.mon else [],
                "temporal": cfg.temporal,
                "init": self.init_from if not resume else self.info.get("init"),
                "splat": manifest.splat,
                "input_points": manifest.input_points,
                "image_size": [w, h],
                "tile": min(w, h) // self.s * self.s,
                "stride": self.s,
                "params": count_params(self.model),
                "hardware": hardware(self.device),
                "torch": torch.__version__,
                "host": socket.gethostname(),
                "status": "running",
                "command": " ".join(sys.argv),
            }
        )
        # the inputs' scores, once per run (a resume reads them back)
        for name, scored in (("val", self.val), ("monitor", self.mon)):
            if scored is not None:
                self.info[f"{name}_baseline"] = scored.baseline(
                    self.model, self.device, self.s, self.info.get(f"{name}_inputs")
                )
                self.info[f"{name}_inputs"] = scored.inputs
        if self.init_from is not None:
            # the weights it starts from are the first candidate: a run that only gets worse on the
            # validation people keeps them as best.pt, and the curves start at step 0
            val = self.val.score(self.model, self.device, self.s)[1]
            mon = self.mon.score(self.model, self.device, self.s)[1] if self.mon else None
            self.info["init_scores"] = {"val": val, "monitor": mon}
            self.best_val, self.best_step = val, 0
            _save_checkpoint(self.checkpoint(), run / "best.pt")
        atomic_json(self.info, run / "run.json")
        _trim_log(run / "log.csv", self.done)

    # --- one step -----------------------------------------------------------------------
    def step(self, batch: dict) -> dict[str, float]:
        """One optimiser step on ``batch``; returns the logged values (averaged over processes)."""
        device, cfg = self.device, self.cfg
        x = batch["input"].to(device, non_blocking=True)
        y = batch["target"].to(device, non_blocking=True)
        pair, n = cfg.temporal > 0, x.shape[0]
        dist = batch["depth"]  # each crop's person distance (a filter whose sigma follows it)
        if pair:  # frame b rides in the same forward (one DDP forward per backward)
            x = torch.cat([x, batch[PARTNER_KEYS["input"]].to(device, non_blocking=True)])
            dist = torch.cat([dist, dist])
        if cfg.shift > 0:  # so does the shifted window, last
            x = torch.cat([x, batch[SHIFT_KEY].to(device, non_blocking=True)])
            dist = torch.cat([dist, batch["depth"]])
        if device.type == "cuda":
            x = x.contiguous(memory_format=torch.channels_last)
            y = y.contiguous(memory_format=torch.channels_last)
        with torch.autocast(device.type, dtype=self.amp_dtype, enabled=self.use_amp):
            out = rgb_of(self.net(x, dist)).float()
            loss, parts = self.loss_fn(out[:n], y)
            if pair:
                t = temporal_loss(
                    out[:n],
                    out[n : 2 * n],
                    y,
                    batch[PARTNER_KEYS["target"]].to(device),
                    batch["mask"].to(device),
                    batch[PARTNER_KEYS["mask"]].to(device),
                    batch["paired"].to(device),
                )
                parts["temporal"] = t
                loss = loss + cfg.temporal * t
            if cfg.outline > 0:
                o = outline_loss(out[:n], y, x[:n, :3], batch["mask"].to(device), self.background)
                parts["outline"] = o
                loss = loss + cfg.outline * o
            if cfg.shift > 0:
                t = shift_loss(out[:n], out[-n:], batch["shift"])
                parts["shift"] = t
                loss = loss + cfg.shift * t
        self.opt.zero_grad(set_to_none=True)
        for group in self.opt.param_groups:
            group["lr"] = lr_at(cfg, self.done, self.total)
        self.scaler.scale(loss).backward()
        self.scaler.unscale_(self.opt)
        # a norm-free net has no brake of its own: one bad batch must not undo the run
        grad_norm = torch.nn.utils.clip_grad_norm_(self.model.parameters(), cfg.clip_grad)
        self.scaler.step(self.opt)
        self.scaler.update()
        self.done += 1
        if self.done == self.stop_at:
            self.stop = True
        values = {
            "loss": float(loss.detach()),
            **{k: float(v.detach()) for k, v in parts.items()},
            "grad_norm": float(grad_norm),
            "lr": self.opt.param_groups[0]["lr"],
        }
        if self.world > 1:
            values = _mean_across(values, device)
            self.stop = _any_across(self.stop, device)
        return values

    # --- validation, checkpoints, log ---------------------------------------------------
    def checkpoint(self) -> dict:
        return {
            "arch": self.cfg.arch,
            "arch_kwargs": self.cfg.arch_kwargs,
            "model": self.model.state_dict(),
            "optimizer": self.opt.state_dict(),
            "scaler": self.scaler.state_dict() if self.scaler.is_enabled() else None,
            "step": self.done,
            "best_val": self.best_val,
            "best_step": self.best_step,
            "wall_s": self.wall,
            "rng": rng_state(),
            "config": asdict(self.cfg),
        }

    def save(self, status: str) -> None:
        """last.pt, run.json and loss.png as of now."""
        _save_checkpoint(self.checkpoint(), self.run_dir / "last.pt")
        self.info.update(
            {
                "status": status,
                "step": self.done,
                "wall_s": round(self.wall, 1),
                "best_step": self.best_step,
                "best_val": self.best_val if self.best_step is not None else None,
            }
        )
        atomic_json(self.info, self.run_dir / "run.json")
        if (self.run_dir / "log.csv").exists():
            plot_log(self.run_dir)

    def validate_and_checkpoint(self) -> tuple[tuple[float, float], tuple[float, float] | None] | None:
        """Main process, every ``save_every`` steps and at the end: validate, keep best.pt (chosen on
        the validation ``density_ratio`` alone), score the monitor subjects; returns ((mean, ratio) of
        validation, of the monitor or None), else None."""
        if not self.main or not (self.done % self.cfg.save_every == 0 or self.done == self.total):
            return None
        val = self.val.score(self.model, self.device, self.s)
        if val[1] < self.best_val:
            self.best_val, self.best_step = val[1], self.done
            _save_checkpoint(self.checkpoint(), self.run_dir / "best.pt")
        mon = self.mon.score(self.model, self.device, self.s) if self.mon else None
        return val, mon

    def log(self, values: dict[str, float], scores: tuple | None, dt: float) -> None:
        """A log.csv row (every ``log_every`` steps, at validations and at the end)."""
        if self._log_file is None:
            return
        cfg, step = self.cfg, self.done
        if not (step % cfg.log_every == 0 or scores is not None or step == self.total):
            return
        val, mon = scores if scores is not None else (None, None)
        row: dict[str, object] = {
            "step": step,
            "epoch": round(step * self.per_step / len(self.pairs), 4),
            **values,
            "samples_per_s": round(self.per_step / max(dt, 1e-9), 3),
            "wall_s": round(self.wall, 2),
        }
        # raw mean ST-LPIPS and density_ratio (the score best.pt is chosen on); monitor columns only in
        # runs that monitor
        for name, score in (("val", val), ("monitor", mon)):
            if name == "val" or self.mon is not None:
                row[f"{name}_stlpips_alex"] = "" if score is None else round(score[0], 6)
                row[f"{name}_ratio"] = "" if score is None else round(score[1], 6)
        if self._writer is None:
            if self._log_file.tell() == 0:
                self._writer = csv.DictWriter(self._log_file, fieldnames=list(row))
                self._writer.writeheader()
            else:  # a resumed run keeps its log's columns
                with open(self.run_dir / "log.csv", newline="") as f:
                    header = next(csv.reader(f))
                self._writer = csv.DictWriter(self._log_file, fieldnames=header, extrasaction="ignore")
        self._writer.writerow(row)
        self._log_file.flush()

    # --- the loop -----------------------------------------------------------------------
    def _loader(self) -> torch.utils.data.DataLoader:
        cfg = self.cfg
        cpus = os.cpu_count() or 1
        workers = cfg.workers if cfg.workers >= 0 else (0 if cpus <= 2 else min(6, cpus // 2))
        return torch.utils.data.DataLoader(
            self.stream,
            batch_size=cfg.batch,
            sampler=StepSampler(self.done, self.total, cfg.batch, self.rank, self.world),
            num_workers=workers,
            pin_memory=self.device.type == "cuda",
            persistent_workers=False,
        )

    def run(self) -> dict:
        """Steps until the total (or a Ctrl-C); saves; returns run.json's dict."""
        cfg, run = self.cfg, self.run_dir
        old_handler = None
        if threading_main():
            old_handler = signal.signal(signal.SIGINT, self._on_sigint)
        loader = self._loader()
        bar = None
        if self.main and cfg.progress:
            from tqdm import tqdm

            bar = tqdm(total=self.total, initial=self.done, desc=f"train {cfg.arch}", unit="step", dynamic_ncols=True)
        self._log_file = open(run / "log.csv", "a", newline="") if self.main else None  # noqa: SIM115
        self.net.train()
        t_last = time.perf_counter()
        try:
            it = iter(loader)
            while self.done < self.total:
                try:
                    batch = next(it)
                except (RuntimeError, StopIteration):
                    if self.stop:
                        break  # a worker died of the same Ctrl-C
                    raise
                values = self.step(batch)
                now = time.perf_counter()
                dt, t_last = now - t_last, now
                self.wall += dt
                scores = self.validate_and_checkpoint()
                if scores is not None:
                    t_last = time.perf_counter()  # validation time is not training speed
                if self.main:
                    self.log(values, scores, dt)
                    if bar is not None:
                        bar.update(1)
                        post = {"loss": f"{values['loss']:.4f}"}
                        if self.best_step is not None:
                            post["val"] = f"{self.best_val:.4f}"
                        bar.set_postfix(post)
                    if self.done % cfg.save_every == 0 and self.done < self.total and not self.stop:
                        self.save("running")
                if self.stop:
                    break
        finally:
            if bar is not None:
                bar.close()
            if self._log_file is not None:
                self._log_file.close()
                self._log_file, self._writer = None, None
            if old_handler is not None:
                signal.signal(signal.SIGINT, old_handler)
        interrupted = self.stop and self.done < self.total
        if self.main:
            self.save("interrupted" if interrupted else "done")
            if self.best_step is None:  # no validation happened yet: the latest is the best we know
                _save_checkpoint(self.checkpoint(), run / "best.pt")
        if interrupted:
            if self.main:
                print(f"saved {run / 'last.pt'} at step {self.done}; continue with --resume", file=sys.stderr)
            raise KeyboardInterrupt
        return self.info

    def _on_sigint(self, *_: object) -> None:
        self.stop = True


def threading_main() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _mean_across(values: dict, device: torch.device) -> dict:
    import torch.distributed as dist

    keys = sorted(values)
    t = torch.tensor([values[k] for k in keys], dtype=torch.float64, device=device)
    dist.all_reduce(t)
    t /= dist.get_world_size()
    return {k: float(v) for k, v in zip(keys, t.tolist())} | {"loss": float(t[keys.index("loss")])}


def _any_across(flag: bool, device: torch.device) -> bool:
    import torch.distributed as dist

    t = torch.tensor([1.0 if flag else 0.0], device=device)
    dist.all_reduce(t, op=dist.ReduceOp.MAX)
    return bool(t.item() > 0)


def _trim_log(path: Path, step: int) -> None:
    """Drop log rows past ``step`` (written after the checkpoint we resume from)."""
    if not path.exists():
        return
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return
    keep = [r for r in rows if int(r["step"]) <= step]
    if len(keep) == len(rows):
        return
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(keep)
