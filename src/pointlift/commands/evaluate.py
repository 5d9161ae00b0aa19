"""`pointlift eval`: Table 3 (baseline vs model, per depth) for a run or an ONNX model."""
from __future__ import annotations

HELP = "evaluate a run or model.onnx (onnxruntime) against the raw input: Table 3 per depth + image grid"


def add_arguments(p) -> None:
    p.add_argument("dataset", help="dataset folder (manifest.json + PNG pairs)")
    p.add_argument("--model", required=True, metavar="RUN|MODEL.onnx",
                   help="a run directory (exported to RUN/model.onnx first; its held-out subjects are used) "
                        "or an ONNX file")
    p.add_argument("--out", metavar="DIR", help="where eval.md, eval.json, grid.png go (default: the run, "
                                                "or MODEL-eval/ next to an ONNX file)")
    p.add_argument("--views", type=int, help="evaluate at most N views, spread over depths (default all)")
    p.add_argument("--subjects", metavar="A,B", help="only these subjects (default: the run's held-out ones, else all)")
    p.add_argument("--metrics", metavar="M,N",
                   help="metrics to report (default l1,ssim,stlpips_alex + lpips,vgg,npbg when their "
                        "ImageNet weights exist)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from ..errors import PointliftError
    from ..evaluate import evaluate
    from ..nn import metrics

    subjects = [s.strip() for s in args.subjects.split(",") if s.strip()] if args.subjects else None
    names = None
    if args.metrics:
        names = [m.strip() for m in args.metrics.split(",") if m.strip()]
        bad = [m for m in names if m not in metrics.METRICS]
        if bad:
            raise PointliftError(f"--metrics: unknown {', '.join(bad)} (choose from {', '.join(metrics.METRICS)})")
    if args.views is not None and args.views < 1:
        raise PointliftError("--views must be >= 1")
    result = evaluate(args.dataset, args.model, out=args.out, views=args.views, subjects=subjects,
                      metric_names=names, progress=not args.no_progress)
    print((__import__("pathlib").Path(result["out"]) / "eval.md").read_text())
    print(f"wrote {result['out']}/eval.md, eval.json, grid.png")
    return 0
