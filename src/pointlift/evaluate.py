"""Evaluation: Table 3 for what ships (the ONNX file, run by onnxruntime).

``evaluate(DATASET, MODEL)`` runs every chosen view through onnxruntime and
scores, against the dense target, both the raw sparse input ("baseline") and
the model's output: L1, 1-SSIM, ST-LPIPS (alex), plus LPIPS / VGG16 / NPBG
when their ImageNet weights exist locally (``pointlift.nn.metrics``). Scores
are given overall, per depth (1, 2, 3, 6 m) and, when the views record their
input ``points``, per density (10k, 30k, ...), with the ratio model/baseline.
On tracks (``ViewRecord.track``) it also scores motion: ``temporal`` (flicker,
consecutive frames of an orbit or walk) and ``stereo`` (left vs right eye),
both with ``twarp``. Writes ``eval.md`` (Markdown tables), ``eval.json``,
``grid.png`` (input | output | target rows of a few views) and, with tracks,
``strip.png`` (a few consecutive frames of one track).

Given a run directory it exports ``RUN/model.onnx`` first and scores only the
run's held-out subjects; given an ONNX file it scores every view (or
``subjects``).
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from .atomic import atomic_path, atomic_write
from .config_cli import option
from .data.dataset import PairDataset, has_levels, spread_over_depths, subject_turns
from .errors import fail
from .export import export_run, run_onnx
from .model_meta import data_channels, validate_model
from .nn import metrics as M
from .nn.arch import crop_to_stride, rgb_of

if TYPE_CHECKING:
    from PIL import Image as PILImage

BASELINE_CACHE = "baseline_scores.json"
"""Where a dataset keeps its raw input's scores (``BaselineCache``)."""
GRID_ROWS = 4
GRID_TILE = 192
STRIP_FRAMES = 6
STRIP_TILE = 128


def _names(text: str) -> list[str]:
    return [s.strip() for s in text.split(",") if s.strip()]


@dataclass
class EvalConfig:
    """``pointlift eval``'s settings (its flags, ``pointlift.config_cli``); ``evaluate`` takes them."""

    dataset: str = option(positional=True)
    """Dataset folder (manifest.json + PNG pairs)."""
    model: str = option(metavar="RUN|MODEL.onnx")
    """A run directory (exported to RUN/model.onnx first; its held-out subjects are used) or an ONNX file."""
    out: str | None = option(None, metavar="DIR")
    """Where eval.md, eval.json, grid.png (and strip.png with tracks) go; default: the run, or MODEL-eval/ next to an ONNX file."""
    views: int | None = option(None, metavar="N")
    """Evaluate about N views spread over depths, default all; tracks (sequences, stereo pairs) are kept whole,
    so with tracks whole tracks are taken until at least N views."""
    subjects: list | None = option(None, metavar="A,B", parse=_names)
    """Only these subjects; default: the run's held-out ones, else all."""
    metrics: list | None = option(None, metavar="M,N", parse=_names)
    """Metrics to report; default l1,ssim,stlpips_alex + lpips,vgg,npbg when their ImageNet weights exist."""
    progress: bool = True
    """Show a progress bar (``--no-progress``: none)."""


def depth_key(d: float) -> str:
    return f"{d:g}m"


def density_key(points: int) -> str:
    """Group label of an input density: 10000 -> "10k", 1500 -> "1.5k", 2000000 -> "2M"."""
    if points >= 1_000_000:
        return f"{points / 1_000_000:g}M"
    if points >= 1000:
        return f"{points / 1000:g}k"
    return str(points)


def twarp(
    x_prev: torch.Tensor, x: torch.Tensor, g_prev: torch.Tensor, g: torch.Tensor, m_prev: torch.Tensor, m: torch.Tensor
) -> float:
    """Temporal warp error of one frame pair: mean over the foreground (union of the two target masks,
    mask > 0.5) and RGB channels of |(x_t - x_{t-1}) - (g_t - g_{t-1})|, g the target. Images CHW (or 1CHW),
    masks 1HW / HW. NaN when neither frame has foreground."""
    fg = ((m_prev > 0.5) | (m > 0.5)).reshape(m.shape[-2:])
    if not bool(fg.any()):
        return float("nan")
    err = ((x - x_prev) - (g - g_prev)).abs().reshape(-1, *fg.shape)  # C, H, W
    return float(err[:, fg].mean())


def _units(views: list) -> list[list[int]]:
    """Indices of ``views`` grouped into tracks (frames in order) and lone views, in first-seen order."""
    units: dict[tuple, list[int]] = {}
    for i, v in enumerate(views):
        units.setdefault((v.subject, v.track) if v.track else ("", v.id), []).append(i)
    return [sorted(u, key=lambda i: (views[i].frame, views[i].id)) for u in units.values()]


def choose_units(views: list, n: int | None, levels: bool = False) -> list[list[int]]:
    """Whole tracks (and lone views) to evaluate: all when ``n`` is None, else taken round-robin over depths
    and, within a depth, over subjects until at least ``n`` views (exactly ``spread_over_depths`` when
    there are no tracks, over densities too with ``levels``), so a sequence or stereo pair is never
    scored in part."""
    units = _units(views)
    if all(len(u) == 1 for u in units):
        return [[i] for i in spread_over_depths(views, n, levels)]
    if n is None:
        return units
    by_depth: dict[float, list[list[int]]] = {}
    seen: dict[tuple[float, str], int] = {}
    rank: dict[int, int] = {}
    for u in units:
        v = views[u[0]]
        rank[u[0]] = seen.get((v.depth, v.subject), 0)
        seen[(v.depth, v.subject)] = rank[u[0]] + 1
        by_depth.setdefault(v.depth, []).append(u)
    turn = subject_turns([v.subject for v in views])  # each depth's queue of people turned by one more
    lists = [
        sorted(by_depth[d], key=lambda u: (rank[u[0]], turn(views[u[0]].subject, k), u[0]))
        for k, d in enumerate(sorted(by_depth))
    ]
    out: list[list[int]] = []
    while sum(len(u) for u in out) < n and any(lists):
        for lst in lists:
            if lst and sum(len(u) for u in out) < n:
                out.append(lst.pop(0))
    return sorted(out, key=lambda u: u[0])


def resolve_model(model: str | Path, dataset: str | Path) -> tuple[Path, Path | None, list | None]:
    """(onnx path, run dir or None, held-out subjects of the run or None)."""
    model = Path(model)
    if model.is_dir():
        info = json.loads((model / "run.json").read_text()) if (model / "run.json").exists() else {}
        onnx_path = model / "model.onnx"
        export_run(model, onnx_path)
        val = info.get("val_subjects") or None
        return onnx_path, model, val
    if not model.exists():
        raise fail(model, "no such model (give a run directory or a .onnx file)")
    if model.suffix != ".onnx":
        raise fail(model, "not an ONNX file or run directory")
    return model, None, None


def _score(fn: Callable[[torch.Tensor, torch.Tensor], torch.Tensor], x: torch.Tensor, y: torch.Tensor) -> float:
    return float(fn(x, y)[0])


class BaselineCache:
    """The raw input's scores depend on the dataset alone (and the size its views are cropped to
    for the model's stride), not on the model: they are kept in ``DATASET/BASELINE_CACHE`` and
    reused by every later evaluation there (ST-LPIPS of one 720² view costs seconds on a CPU).
    The file is keyed by the manifest's bytes and the cropped size (720² views are scored whole
    for a stride of 8 and of 16 alike), so a changed dataset starts afresh; a folder that cannot
    be written keeps the scores in memory only."""

    def __init__(self, dataset: Path, size: tuple[int, int]) -> None:
        import hashlib

        self.path = dataset / BASELINE_CACHE
        digest = hashlib.sha256((dataset / "manifest.json").read_bytes()).hexdigest()[:16]
        self.key = f"{digest}:{size[0]}x{size[1]}"
        self.scores: dict[str, float] = {}
        self.dirty = False
        try:
            data = json.loads(self.path.read_text())
            if isinstance(data, dict) and data.get("key") == self.key and isinstance(data.get("scores"), dict):
                self.scores = {k: float(v) for k, v in data["scores"].items()}
        except (OSError, ValueError, TypeError):
            pass

    def get(self, view: str, metric: str, compute: Callable[[], float]) -> float:
        k = f"{metric}:{view}"
        if k not in self.scores:
            self.scores[k] = compute()
            self.dirty = True
        return self.scores[k]

    def save(self) -> None:
        if self.dirty:
            with contextlib.suppress(OSError):
                atomic_write(self.path, json.dumps({"key": self.key, "scores": self.scores}, sort_keys=True) + "\n")


def evaluate(
    dataset: str | Path,
    model: str | Path,
    out: str | Path | None = None,
    views: int | None = None,
    subjects: list | None = None,
    metric_names: list | None = None,
    progress: bool = True,
) -> dict:
    """Score ``model`` (run dir or .onnx) on ``dataset``; write eval.md/json, grid.png
    and (with tracks) strip.png to ``out``; return the eval.json dict."""
    import onnxruntime as ort

    onnx_path, run, run_val = resolve_model(model, dataset)
    meta = validate_model(onnx_path)  # parses, checks, metadata present: else one line
    if subjects is None:
        subjects = run_val
    # the splat code too where the filter or the fill reads it; each input filled as the viewer fills it
    pairs = PairDataset(dataset, subjects, channels=data_channels(meta), fill=meta.get("fill", {}).get("close", 0.0))
    if len(pairs) == 0:
        raise fail(Path(dataset) / "manifest.json", "no views to evaluate")
    levels = has_levels(pairs.manifest)
    units = choose_units(pairs.views, views, levels)
    idx = [i for u in units for i in u]
    try:
        sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    except Exception as exc:
        raise fail(onnx_path, f"onnxruntime cannot load it ({str(exc).splitlines()[0]})") from None
    s = int(meta.get("stride", 1))
    names = list(metric_names or M.default_metrics())
    fns = {n: M.get(n) for n in names}
    w, h = pairs.manifest.size
    cache = BaselineCache(Path(dataset), (w // s * s, h // s * s))

    scores: dict[str, dict[str, list[float]]] = {"baseline": {n: [] for n in names}, "model": {n: [] for n in names}}
    seen_depths: list[float] = []
    seen_points: list[int | None] = []
    grid_pick = {idx[k] for k in spread_over_depths([pairs.views[i] for i in idx], GRID_ROWS, levels)}
    grid = []
    # motion pairs: (kind, depth, twarp(input), twarp(output)); kind "temporal" (eye 0) or "stereo"
    motion: list[tuple[str, float, float, float]] = []
    strip_unit = _strip_unit(pairs.views, units)
    strip: list[tuple[int, torch.Tensor, torch.Tensor, torch.Tensor]] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(idx), desc="eval", unit="view", dynamic_ncols=True)
    with torch.no_grad():
        for u in units:
            kind = "stereo" if any(pairs.views[i].eye != 0 for i in u) else "temporal"
            prev = None
            for i in u:  # every frame once, in order: each consecutive pair scored from what is at hand
                sample = pairs[i]
                x_in = crop_to_stride(sample["input"], s)[None]  # what the model takes (RGB or RGB + code)
                x = rgb_of(crop_to_stride(sample["raw"], s)[None])  # the raw input: the baseline
                y = crop_to_stride(sample["target"], s)[None]
                m = crop_to_stride(sample["mask"], s)
                out_img = rgb_of(run_onnx(sess, x_in, meta, sample["depth"]))
                for n, fn in fns.items():
                    scores["baseline"][n].append(cache.get(sample["id"], n, partial(_score, fn, x, y)))
                    scores["model"][n].append(float(fn(out_img, y)[0]))
                seen_depths.append(sample["depth"])
                seen_points.append(pairs.views[i].points)
                if i in grid_pick:
                    grid.append((sample["id"], sample["depth"], x[0], out_img[0], y[0]))
                if u is strip_unit and len(strip) < STRIP_FRAMES:
                    strip.append((pairs.views[i].frame, x[0], out_img[0], y[0]))
                if prev is not None:
                    px, po, py, pm = prev
                    motion.append((kind, sample["depth"], twarp(px, x, py, y, pm, m), twarp(po, out_img, py, y, pm, m)))
                prev = (x, out_img, y, m)
                if bar is not None:
                    bar.update()
    if bar is not None:
        bar.close()
    cache.save()

    depths = np.array(seen_depths)
    groups = {"all": np.ones(len(depths), bool)}
    for d in sorted(set(depths.tolist())):
        groups[depth_key(d)] = depths == d
    density: dict[str, dict] = {}
    if any(p is not None for p in seen_points):
        pts = np.array([-1 if p is None else p for p in seen_points])
        for p in sorted({p for p in seen_points if p is not None}):
            groups[density_key(p)] = pts == p
            density[density_key(p)] = {"points": int(p), "views": int((pts == p).sum())}
    table: dict[str, dict] = {"baseline": {}, "model": {}, "ratio": {}}
    counts = {}
    for g, sel in groups.items():
        counts[g] = int(sel.sum())
        for row in ("baseline", "model"):
            table[row][g] = {n: float(np.mean(np.array(scores[row][n])[sel])) for n in names}
        table["ratio"][g] = {n: _ratio(table["model"][g][n], table["baseline"][g][n]) for n in names}
    for g, d in density.items():
        d.update({row: table[row][g] for row in ("baseline", "model", "ratio")})
    result = {
        "dataset": str(Path(dataset).resolve()),
        "model": str(onnx_path),
        "arch": meta.get("arch"),
        "subjects": sorted({pairs.views[i].subject for i in idx}),
        "views": len(idx),
        "counts": counts,
        "metrics": names,
        "labels": {n: M.LABELS[n] for n in names},
        "table": table,
        "density": density,
        "temporal": _motion_table([mo for mo in motion if mo[0] == "temporal"], "flicker"),
        "stereo": _motion_table([mo for mo in motion if mo[0] == "stereo"], "ratio"),
        "runtime": f"onnxruntime {ort.__version__} CPUExecutionProvider",
    }
    result["summary"] = _summary(result)
    out = Path(out) if out is not None else (run if run is not None else onnx_path.with_name(onnx_path.stem + "-eval"))
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "eval.json", json.dumps(result, indent=1, sort_keys=True) + "\n")
    atomic_write(out / "eval.md", markdown(result))
    save_grid(grid, out / "grid.png")
    if strip:
        save_strip(strip, strip_unit_name(pairs.views, strip_unit), out / "strip.png")
    result["out"] = str(out)
    return result


def _ratio(model: float, baseline: float) -> float:
    return model / baseline if baseline > 0 else float("nan")


def _motion_table(pairs: list[tuple[str, float, float, float]], ratio_key: str) -> dict:
    """Per depth group ("all" first): the number of frame pairs, the mean twarp of input and output over
    those pairs (pairs without foreground left out) and output/input under ``ratio_key``; {} without pairs."""
    ok = [p for p in pairs if np.isfinite(p[2]) and np.isfinite(p[3])]
    if not ok:
        return {}
    groups = {"all": ok}
    for d in sorted({p[1] for p in ok}):
        groups[depth_key(d)] = [p for p in ok if p[1] == d]
    table = {}
    for g, sel in groups.items():
        tin, tout = float(np.mean([p[2] for p in sel])), float(np.mean([p[3] for p in sel]))
        table[g] = {"pairs": len(sel), "input": tin, "output": tout, ratio_key: _ratio(tout, tin)}
    return table


def _strip_unit(views: list, units: list[list[int]]) -> list[int] | None:
    """The track the strip shows: the longest temporal one (else the longest stereo pair), first on ties."""
    tracks = [u for u in units if len(u) >= 2]
    if not tracks:
        return None
    return max(tracks, key=lambda u: (all(views[i].eye == 0 for i in u), len(u)))


def strip_unit_name(views: list, unit: list[int] | None) -> str:
    if not unit:
        return ""
    v = views[unit[0]]
    return f"{v.track} ({v.depth:g} m)"


def _summary(result: dict) -> dict:
    """The compact figures that go into the model's metadata."""

    def r(v):
        return float(f"{v:.5g}")

    return {
        "views": result["views"],
        "subjects": result["subjects"],
        "counts": result["counts"],
        **{
            row: {g: {n: r(v) for n, v in vals.items()} for g, vals in result["table"][row].items()}
            for row in ("baseline", "model", "ratio")
        },
        **(
            {"density": {g: {n: r(v) for n, v in d["ratio"].items()} for g, d in result["density"].items()}}
            if result["density"]
            else {}
        ),
        **({"flicker": {g: r(t["flicker"]) for g, t in result["temporal"].items()}} if result["temporal"] else {}),
        **({"stereo": {g: r(t["ratio"]) for g, t in result["stereo"].items()}} if result["stereo"] else {}),
    }


def _block(result: dict, groups: list[str], first: str) -> list[str]:
    """Table 3 layout: one block of rows (baseline, model, model/baseline) per group."""
    names = result["metrics"]
    lines = [
        f"| {first} | views | | " + " | ".join(f"{result['labels'][n]} ↓" for n in names) + " |",
        "|" + "---|" * (3 + len(names)),
    ]
    label = {"baseline": "baseline (input)", "model": "model", "ratio": "model / baseline"}
    for g in groups:
        for row in ("baseline", "model", "ratio"):
            vals = result["table"][row][g]
            cells = " | ".join((f"{vals[n]:.3f}×" if row == "ratio" else f"{vals[n]:.4f}") for n in names)
            lines.append(f"| {g} | {result['counts'][g]} | {label[row]} | {cells} |")
    return lines


def _motion_block(table: dict, ratio_key: str, ratio_label: str) -> list[str]:
    lines = [f"| depth | pairs | twarp(input) | twarp(output) | {ratio_label} |", "|---|---|---|---|---|"]
    for g, t in table.items():
        lines.append(f"| {g} | {t['pairs']} | {t['input']:.4f} | {t['output']:.4f} | {t[ratio_key]:.3f}× |")
    return lines


TWARP_DEF = (
    "twarp(x) = mean over the foreground (union of both frames' target masks) and RGB of "
    "|(x_t − x_{t−1}) − (g_t − g_{t−1})|, g the target"
)


def markdown(result: dict) -> str:
    """The depth table, then Density / Temporal (flicker) / Stereo sections where they apply."""
    density = result.get("density") or {}
    lines = [
        f"Evaluation of `{Path(result['model']).name}` ({result['arch']}) on {result['views']} views of "
        f"{', '.join(result['subjects'])} — {result['runtime']}.",
        "",
        *_block(result, [g for g in result["counts"] if g not in density], "depth"),
        "",
    ]
    if density:
        lines += [
            "## Density",
            "",
            "The same scores grouped by the number of input points of each view.",
            "",
            *_block(result, list(density), "points"),
            "",
        ]
    if result.get("temporal"):
        lines += [
            "## Temporal (flicker)",
            "",
            f"Consecutive frames t−1, t of each sequence (orbit or walk); {TWARP_DEF}; flicker = "
            "twarp(output) / twarp(input); each figure the mean over all frame pairs of the group.",
            "",
            *_motion_block(result["temporal"], "flicker", "flicker"),
            "",
        ]
    if result.get("stereo"):
        lines += [
            "## Stereo",
            "",
            f"Left and right eye of each stereo pair as the two frames; {TWARP_DEF}; ratio = "
            "stereo(output) / stereo(input); each figure the mean over the pairs of the group.",
            "",
            *_motion_block(result["stereo"], "ratio", "output / input"),
            "",
        ]
    return "\n".join(lines)


def _tile(t: torch.Tensor, height: int) -> PILImage.Image:
    """CHW [0,1] tensor -> PIL image at most ``height`` px high."""
    from PIL import Image

    arr = (t.clamp(0, 1).permute(1, 2, 0).numpy() * 255 + 0.5).astype(np.uint8)
    im = Image.fromarray(arr)
    scale = height / max(im.height, 1)
    if scale < 1:
        im = im.resize((max(1, round(im.width * scale)), height), Image.Resampling.BILINEAR)
    return im


def save_strip(frames: list, caption: str, path: Path) -> None:
    """Consecutive frames of one track as columns; rows input / output / target, labelled."""
    from PIL import Image, ImageDraw

    cols = [[_tile(t, STRIP_TILE) for t in imgs] for _, *imgs in frames]
    head, left, gap = 16, 56, 4
    tw, th = cols[0][0].width, cols[0][0].height
    canvas = Image.new("RGB", (left + len(cols) * (tw + gap), 2 * head + 3 * (th + gap)), (40, 40, 40))
    draw = ImageDraw.Draw(canvas)
    draw.text((4, 2), caption, fill=(255, 255, 255))
    for c, ((frame, *_), col) in enumerate(zip(frames, cols)):
        x = left + c * (tw + gap)
        draw.text((x + 2, head + 2), f"frame {frame}", fill=(220, 220, 220))
        for r, im in enumerate(col):
            canvas.paste(im, (x, 2 * head + r * (th + gap)))
    for r, name in enumerate(("input", "output", "target")):
        draw.text((4, 2 * head + r * (th + gap) + th // 2), name, fill=(255, 255, 255))
    with atomic_path(path) as tmp:
        canvas.save(tmp)


def save_grid(grid: list, path: Path) -> None:
    """Rows of input | output | target, each tile at most GRID_TILE px high."""
    from PIL import Image, ImageDraw

    if not grid:
        return
    tiles = []
    for vid, depth, *imgs in grid:
        row = [_tile(t, GRID_TILE) for t in imgs]
        tiles.append((f"{vid} ({depth:g} m)", row))
    head = 16
    w = sum(im.width for im in tiles[0][1]) + 2 * 4
    h = sum(r[0].height + head for _, r in tiles) + head
    canvas = Image.new("RGB", (w, h), (40, 40, 40))
    draw = ImageDraw.Draw(canvas)
    x = 0
    for name, im in zip(("input", "output", "target"), tiles[0][1]):
        draw.text((x + 4, 2), name, fill=(255, 255, 255))
        x += im.width + 4
    y = head
    for caption, row in tiles:
        draw.text((4, y + 2), caption, fill=(220, 220, 220))
        y += head
        x = 0
        for im in row:
            canvas.paste(im, (x, y))
            x += im.width + 4
        y += row[0].height
    with atomic_path(path) as tmp:
        canvas.save(tmp)
