"""A tiny synthetic pointlift dataset for the network tests: real PNG files and a
real manifest.json (via Manifest.save), no rendering.

Each subject is a few smooth coloured blobs on a white background ("target");
the "input" is that target seen through sparse square dots, like a splat
render of a thin cloud (denser and smaller dots farther away); the mask is the
blob coverage.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from pointlift.data.generate import png_bytes
from pointlift.data.manifest import DENSITY_KEY, Manifest, SubjectRecord, ViewRecord
from pointlift.splat.params import SplatParams

DEPTHS = (1.0, 2.0, 3.0, 6.0)


def _blobs(rng, size, scale):
    h = w = size
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    img = np.ones((h, w, 3), np.float32)
    mask = np.zeros((h, w), np.float32)
    for _ in range(3):
        cy, cx = rng.uniform(0.3, 0.7, 2) * size
        ry, rx = rng.uniform(0.12, 0.3, 2) * size * scale
        d = ((yy - cy) / ry) ** 2 + ((xx - cx) / rx) ** 2
        inside = d < 1
        colour = rng.uniform(0.1, 0.9, 3)
        shade = (1 - 0.4 * d)[..., None]  # smooth shading inside each blob
        img[inside] = (colour * shade)[inside]
        mask[inside] = 1
    return img, mask


def _dots(rng, target, mask, depth, cover=0.25):
    _h, _w = mask.shape
    out = np.ones((*target.shape[:2], 4), np.float32)
    out[..., 3] = 0
    dot = max(1, int(round(3 / depth)))
    n = int(mask.sum() * cover / (dot * dot))
    ys, xs = np.nonzero(mask)
    pick = rng.integers(0, len(ys), size=max(n, 1))
    for y, x in zip(ys[pick], xs[pick]):
        out[y : y + dot, x : x + dot, :3] = target[y, x]
        out[y : y + dot, x : x + dot, 3] = 0.8  # a splat code: covered (1 at the point, 0.6 at its edge)
    return out


def _png(path, arr, text: dict[str, str] | None = None):
    Path(path).write_bytes(png_bytes(np.clip(arr * 255 + 0.5, 0, 255).astype(np.uint8), text))


def make_dataset(
    folder,
    subjects=("ann", "bob", "cid"),
    views_per_depth=2,
    size=64,
    seed=0,
    cast: bool = False,
    pairs: bool = False,
    code: bool = False,
    levels: tuple[int, ...] = (),
) -> Path:
    """Write the dataset to ``folder`` and return it. ``cast``: the input is the target
    under a grey colour cast instead of dots (a trivially learnable task). ``pairs``: every
    view is a two-frame track (like ``generate --pair-step``): frame 1 (id ``..._b``) is frame 0
    with input, target and mask all shifted 2 px to the right (a small, consistent motion).
    ``code``: inputs keep an alpha channel, a splat code (0 off the dots), and say their density scale
    (1), as generated inputs do.
    ``levels``: every camera at these input point counts (like ``generate --points-levels``; ids end
    ``_p<points>``), more points covering more of the target."""
    folder = Path(folder)
    density = {DENSITY_KEY: "1"}
    for sub in ("input", "target", "mask"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    points = {"levels": list(levels)} if levels else {"fraction": 0.1}
    man = Manifest(splat=SplatParams().to_dict(), size=[size, size], fov_y_deg=50.0, input_points=points, seed=seed)
    f = size / 2 / np.tan(np.radians(25))
    for name in subjects:
        man.subjects.append(SubjectRecord(name=name, source=f"synthetic:{name}", kind="mesh", licence="CC0-1.0"))
        for depth in DEPTHS:
            for j in range(views_per_depth):
                target, mask = _blobs(rng, size, scale=min(1.0, 1.5 / depth))
                for level in levels or [None]:
                    cover = 0.25 * level / max(levels) if level else 0.25
                    inp = (
                        np.dstack([0.6 * target + 0.2, np.ones_like(mask)])
                        if cast
                        else _dots(rng, target, mask, depth, cover)
                    )
                    inp = inp if code else inp[..., :3]
                    frames = [("", 0)] + ([("_b", 2)] if pairs else [])
                    base = f"{name}_{int(depth)}m_{j}" + (f"_p{level}" if level else "")
                    for frame, (suffix, shift) in enumerate(frames):
                        vid = base + suffix
                        _png(folder / "target" / f"{vid}.png", np.roll(target, shift, axis=1))
                        _png(folder / "input" / f"{vid}.png", np.roll(inp, shift, axis=1), density if code else None)
                        m = (np.roll(mask, shift, axis=1) * 255).astype(np.uint8)
                        Image.fromarray(m).save(folder / "mask" / f"{vid}.png")
                        man.views.append(
                            ViewRecord(
                                id=vid,
                                subject=name,
                                depth=depth,
                                azimuth=float(j * 90),
                                elevation=0.0,
                                intrinsics=[[f, 0, size / 2], [0, f, size / 2], [0, 0, 1]],
                                extrinsics=np.eye(4).tolist(),
                                input=f"input/{vid}.png",
                                target=f"target/{vid}.png",
                                mask=f"mask/{vid}.png",
                                track=base if pairs else "",
                                frame=frame,
                                points=level,
                            )
                        )
    man.save(folder)
    return folder


def run_weights(run):
    """The last checkpoint's weights (cloned) and the checkpoint of a training run folder."""
    from pointlift.export import load_checkpoint

    model, ckpt = load_checkpoint(run, "last")
    return {k: v.clone() for k, v in model.state_dict().items()}, ckpt


def log_rows(run):
    """The rows of a training run's log.csv."""
    import csv

    with open(Path(run) / "log.csv") as f:
        return list(csv.DictReader(f))


def small_train_config(data, out, **kw):
    """A TrainConfig of a few quick CPU steps on a synthetic dataset (``kw`` overrides any field)."""
    from pointlift.train import TrainConfig

    base = {"dataset": str(data), "out": str(out), "steps": 4, "batch": 2, "crop": 32, "lr": 3e-3, "loss": "l1",
            "save_every": 2, "val_views": 2, "progress": False, "workers": 0, "val_subjects": ["bob"]}  # fmt: skip
    return TrainConfig(**{**base, **kw})
