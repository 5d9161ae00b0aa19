"""Headset cost model: predicted ms per 720² tile and per frame (both eyes) of the browser
gl engine on a Quest 3-class GPU (Adreno 740) and on the H100, from the engine's own plan.

The plan comes from the TypeScript engine itself (bench/headset/plan.ts, bundled and run
under node: web/src/nn/onnx.ts decodes the model, graph.ts plans it, gl/tensor.ts lays out
the textures), so it cannot drift from what the browser runs. Per pass:

    time = max(compute, memory) + overhead
    compute = shader multiply-adds x 2 / peak FLOP/s of the precision
    memory  = (activation texels read + texels written) x bytes per texel + weight texels x 16 B,
              over the memory bandwidth (each source texel read once: the caches hold the reuse)

A roofline: a lower bound on time at 100 % of peak, plus a fixed cost per pass (draw call,
render-target switch). `fp32` = RGBA32F activations (the `gl` engine), `fp16` = RGBA16F
activations and double-rate ALUs (`gl16`). When the GPU script has replayed the engine's own
passes on the H100 (bench/gpu/gl_engine.py -> bench/results/gpu/gl_engine.json), the ratio
measured / predicted on the H100 for the same network and precision is reported and applied to
every device as a calibrated column (see the notes for its limits).
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
WEB = REPO / "web"
BUNDLE = REPO / ".cache" / "headset" / "plan.mjs"
TILE = 720
FRAME_HZ = 72
EYES = 2  # one tile per eye for one person in view
FILL_RADIUS = 7
"""The hole fill's closing radius planned: 0.2 x the splat's edge at 1 m and 10 k points (34.7 px at 720² in the
model card's views), the widest those views use; the roofline does not depend on it, only the grows' fetches do."""

# peak FLOP/s (fp32, fp16), memory bytes/s, fixed ms per pass; sources in SOURCES
DEVICES = {
    "Quest 3 (Adreno 740, XR2 Gen 2)": {
        "fp32": 3.0e12,
        "fp16": 6.0e12,
        "bw": 51.2e9,
        "pass_ms": 0.05,
        "max_texture": 16384,
    },
    "Adreno 740 (Snapdragon 8 Gen 2 phone)": {
        "fp32": 3.7e12,
        "fp16": 7.4e12,
        "bw": 64.0e9,
        "pass_ms": 0.05,
        "max_texture": 16384,
    },
    "H100 SXM": {"fp32": 66.9e12, "fp16": 133.8e12, "bw": 3.35e12, "pass_ms": 0.01, "max_texture": 16384},
}
SOURCES = [
    "Quest 3: Qualcomm's XR2 Gen 2 announcement (Sept 2023) gives its GPU 2.5x the peak of the XR2 Gen 1, whose "
    "Adreno 650 is listed at 1.2 TFLOPS fp32 (UploadVR's Adreno table): 3.0 TFLOPS fp32 assumed, fp16 at 2:1; "
    "memory assumed LPDDR5-6400 on a 64-bit bus = 51.2 GB/s (Quest 3 has LPDDR5; the bus width is not published)",
    "Adreno 740 phone: GPU-database figures (e.g. the TechPowerUp-style entry reproduced at primua.com/adreno-740): "
    "3.7 TFLOPS fp32, 7.4 fp16, LPDDR5X-4200 128-bit 64 GB/s; Qualcomm publishes no TFLOPS, other tables give "
    "~2.2 TFLOPS for the Adreno 730: read the Adreno rows as optimistic",
    "H100 SXM5: NVIDIA H100 Tensor Core GPU whitepaper / datasheet, non-tensor FP32 66.9 TFLOPS, FP16 133.8 TFLOPS, "
    "HBM3 3.35 TB/s (a device-to-device copy measured about 3.0 TB/s on the H100 machine lent here); fragment "
    "shaders use the CUDA cores, not the tensor cores",
    "per-pass overhead: 0.05 ms on the Adreno (draw + render-target switch + resolve on a tiler), 0.01 ms on the "
    "H100: assumptions until a headset / the GPU script measures them",
]


def bundle(name: str = "plan") -> Path:
    """bench/headset/NAME.ts -> one ESM file node runs (rolldown from web/node_modules; types are stripped)."""
    src = REPO / "bench" / "headset" / f"{name}.ts"
    out = BUNDLE.with_name(f"{name}.mjs")
    deps = [src, *(WEB / "src" / "nn").rglob("*.ts")]
    if out.exists() and out.stat().st_mtime >= max(p.stat().st_mtime for p in deps):
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    rolldown = WEB / "node_modules" / ".bin" / "rolldown"
    if not rolldown.exists():
        raise RuntimeError(f"{rolldown} not found: run `npm ci` in web/ (make setup-web)")
    subprocess.run(
        [str(rolldown), str(src), "--format", "esm", "--platform", "node", "-o", str(out)],
        cwd=WEB,
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    return out


def trace(model: Path, size: int, precision: str, fill_radius: int = 0) -> dict:
    """The gl engine's own draws for ``model`` at size² (bench/headset/trace.ts), for a GPU replay; with
    ``fill_radius`` the hole fill's draws first, at that closing radius, for a model that has one."""
    out = subprocess.run(
        ["node", str(bundle("trace")), str(model), str(size), precision, *([str(fill_radius)] if fill_radius else [])],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    return json.loads(out.stdout)


def plan(model: Path, size: int = TILE, max_texture: int = 16384, fill_radius: int = 1) -> dict:
    """The gl engine's passes for ``model`` at size² (see bench/headset/plan.ts), and under "fill" the hole
    fill's at closing radius ``fill_radius`` for a model with one (none: an empty list)."""
    out = subprocess.run(
        ["node", str(bundle()), str(model), str(size), str(max_texture), str(fill_radius)],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    return json.loads(out.stdout)


def pass_ms(p: dict, dev: dict, precision: str) -> dict:
    bpt = 16 if precision == "fp32" else 8
    compute = 2 * p["shaderMacs"] / dev[precision] * 1e3
    # activations in the precision's format; weights, and the fill's masks and pyramid, in fixed ones
    moved = (p["srcTexels"] + p.get("outTexels", p["texels"])) * bpt + p["constTexels"] * 16 + p.get("fixedBytes", 0)
    memory = moved / dev["bw"] * 1e3
    return {
        "compute": compute,
        "memory": memory,
        "overhead": dev["pass_ms"],
        "bytes": moved,
        "ms": max(compute, memory) + dev["pass_ms"],
    }


def predict(pl: dict, dev: dict, precision: str) -> dict:
    """The network's passes and its hole fill's (the plan's "fill", run first) on ``dev``: totals, and
    "fill ms" the fill's share."""
    per = [pass_ms(p, dev, precision) for p in pl.get("fill", []) + pl["passes"]]
    total = {k: sum(x[k] for x in per) for k in ("compute", "memory", "overhead", "bytes", "ms")}
    bound = {
        "compute": sum(x["ms"] for x in per if x["compute"] >= x["memory"]),
        "memory": sum(x["ms"] for x in per if x["compute"] < x["memory"]),
    }
    total["bound"] = max(bound, key=bound.get) if max(bound.values()) > total["overhead"] else "overhead"
    total["per_pass"] = per
    total["fill ms"] = sum(x["ms"] for x in per[: len(pl.get("fill", []))])
    return total


GL_ENGINE_RESULT = REPO / "bench" / "results" / "gpu" / "gl_engine.json"


def measured_h100(path: Path = GL_ENGINE_RESULT) -> dict[tuple[str, str], float]:
    """ms per 720² tile of the gl engine's own passes replayed on an H100 by the GPU script."""
    if not path.exists():
        return {}
    res = json.loads(path.read_text())
    if res.get("dry_run") or "H100" not in str(res.get("machine", {}).get("gpu")):
        return {}
    prec = {"float32": "fp32", "float16": "fp16"}
    return {
        (r["network"], prec[r["precision"]]): r["ms per tile"]
        for r in res.get("rows", [])
        if r.get("ms per tile") and r.get("precision") in prec
    }


def networks() -> dict[str, Path]:
    # the same exported paper net as the browser benchmark, imported by path: another module named
    # web_nn (tests/fixtures) may already be on sys.path under a test run
    spec = importlib.util.spec_from_file_location("bench_web_nn", REPO / "bench" / "web_nn.py")
    assert spec is not None and spec.loader is not None
    web_nn = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(web_nn)
    _models = web_nn._models

    return {"fast": REPO / "models" / "default" / "model.onnx", "paper": Path(_models()["paper"])}


def run() -> dict:
    plans = {name: plan(path, fill_radius=FILL_RADIUS) for name, path in networks().items()}
    measured = measured_h100()
    budget = 1000 / FRAME_HZ
    rows, calib = [], {}
    for (name, precision), ms in measured.items():
        if name in plans:
            # the replay runs the network's passes alone (trace.ts without a fill radius): so does its prediction
            network = {**plans[name], "fill": []}
            calib[(name, precision)] = ms / predict(network, DEVICES["H100 SXM"], precision)["ms"]
    for name, pl in plans.items():
        macs = sum(p["macs"] for p in pl["passes"])
        shader = sum(p["shaderMacs"] for p in pl["passes"])
        fetches = sum(p["fetchAct"] + p["fetchConst"] for p in pl["passes"])
        for dev_name, dev in DEVICES.items():
            for precision in ("fp32", "fp16"):
                t = predict(pl, dev, precision)
                frame = EYES * t["ms"]
                row = {
                    "network": name,
                    "device": dev_name,
                    "precision": precision,
                    "passes": len(pl["passes"]),
                    "fill passes": len(pl["fill"]),
                    "GMAC": round(macs / 1e9, 3),
                    "shader GMAC": round(shader / 1e9, 3),
                    "G fetches": round(fetches / 1e9, 3),
                    "MB moved": round(t["bytes"] / 1e6, 1),
                    "compute ms": round(t["compute"], 3),
                    "memory ms": round(t["memory"], 3),
                    "overhead ms": round(t["overhead"], 2),
                    "fill ms": round(t["fill ms"], 3),
                    "ms per tile": round(t["ms"], 3),
                    "bound": t["bound"],
                    "frame ms (2 eyes)": round(frame, 2),
                    f"share of {FRAME_HZ} Hz frame": f"{100 * frame / budget:.0f} %",
                    f"holds {FRAME_HZ} Hz": "yes" if frame <= budget else "no",
                }
                if (name, precision) in calib:
                    row["calibrated frame ms"] = round(frame * calib[(name, precision)], 2)
                rows.append(row)
    quest = "Quest 3 (Adreno 740, XR2 Gen 2)"
    holds = [
        f"{r['network']} {r['precision']}" for r in rows if r["device"] == quest and r[f"holds {FRAME_HZ} Hz"] == "yes"
    ]
    half = [
        f"{r['network']} {r['precision']}"
        for r in rows
        if r["device"] == quest and r["frame ms (2 eyes)"] <= budget / 2
    ]
    notes = [
        f"per frame = {EYES} tiles of {TILE}² (one per eye, one person in view); {FRAME_HZ} Hz = {budget:.1f} ms per "
        "frame for everything (splats, network, composite, the compositor's own work)",
        "ms per tile includes the model's hole fill (metadata fill: web/src/nn/fill.ts, run on each crop before the "
        f"network; 'fill ms' its share, 'fill passes' its draws) at closing radius {FILL_RADIUS} px; paper, a fresh "
        "export, has none; its masks are R8 and its pull-push levels RGBA32F whatever the precision",
        f"on the Quest 3 estimate, within the whole {FRAME_HZ} Hz frame: {', '.join(holds) or 'none'}; within half of "
        f"it (leaving the other half for splatting and compositing): {', '.join(half) or 'none'}",
        "roofline at 100 % of peak: real fragment-shader convolutions reach a fraction of it, so these are lower "
        "bounds; 'G fetches' (texelFetch calls, weights included) is a third limit the model does not convert to "
        "time: no texture rate for the Adreno 740 is published",
        "fast = models/default/model.onnx, paper = a fresh export of Table 1 (bench/web_nn.py); the plan is "
        "web/src/nn's own (bench/headset/plan.ts), conv weights in textures (the engine's default)",
        *SOURCES,
    ]
    if calib:
        notes.append(
            "calibration: the engine's passes replayed on the H100 (bench/results/gpu/gl_engine.json) / "
            "this model's H100 prediction = "
            + ", ".join(f"{n} {p} {v:.2f}x" for (n, p), v in calib.items())
            + "; applied to every device as 'calibrated frame ms' (how far real fragment shaders fall "
            "short of the roofline on the H100; an Adreno, a tiler, can fall short by another factor)"
        )
    else:
        notes.append(
            "not calibrated yet: no H100 replay of the engine's passes in bench/results/gpu/gl_engine.json "
            "(bench/gpu.sh, bench/README.md)"
        )
    fast_q = predict(plans["fast"], DEVICES[quest], "fp16")
    per_pass = [
        {
            "label": p["label"],
            "out": f"{p['out']['c']}x{p['out']['h']}x{p['out']['w']}",
            "ms": round(x["ms"], 4),
            "compute ms": round(x["compute"], 4),
            "memory ms": round(x["memory"], 4),
        }
        for p, x in zip(plans["fast"]["fill"] + plans["fast"]["passes"], fast_q["per_pass"], strict=True)
    ]
    return {
        "name": "headset_cost",
        "title": f"Headset cost model: gl engine ms per {TILE}² tile and per frame "
        "(roofline from the engine's own plan)",
        "rows": rows,
        "notes": notes,
        "devices": DEVICES,
        "calibration": {f"{n} {p}": v for (n, p), v in calib.items()},
        "fast_quest3_fp16_passes": per_pass,
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
