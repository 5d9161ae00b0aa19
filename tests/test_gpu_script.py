"""bench/gpu.sh --dry-run: the GPU script's every stage on this CPU at tiny sizes, so the
script cannot rot while no GPU machine is at hand (issue 15). Figures are not checked,
only that each stage ran its code paths and wrote a complete result."""

import json
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
STAGES = ("egl", "gl_engine", "train_speed", "latency", "train_default")


def gpu_sh(out: Path, *args: str, env_extra=None) -> subprocess.CompletedProcess:
    import os

    env = {**os.environ, **(env_extra or {})}
    env.pop("OUT", None)
    return subprocess.run(
        ["bash", str(REPO / "bench/gpu.sh"), "--dry-run", "--out", str(out), *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )


@pytest.fixture(scope="module")
def dry(tmp_path_factory, humans):
    out = tmp_path_factory.mktemp("gpu-dry")
    proc = gpu_sh(out, env_extra={"POINTLIFT_HUMANS": str(humans)})
    return out, proc


def test_dry_run_writes_every_stage_ok(dry):
    out, proc = dry
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["dry_run"] is True
    assert {k: v["status"] for k, v in summary["stages"].items()} == dict.fromkeys(STAGES, "ok")
    for stage in STAGES:
        result = json.loads((out / f"{stage}.json").read_text())
        assert result["status"] == "ok" and result["errors"] == [], result["errors"]
        assert result["rows"], stage
        assert result["name"] == f"gpu_{stage}" and result["dry_run"] is True
        assert "gpu" in result["machine"] and result["machine"]["cpus"] >= 1
    # at most 8 files come back from the GPU machine, none in sub-folders
    files = sorted(p.name for p in out.iterdir())
    assert len(files) <= 8 and all((out / f).is_file() for f in files), files


def test_dry_run_stage_contents(dry):
    out, _ = dry
    egl = json.loads((out / "egl.json").read_text())
    assert egl["gl_renderer"] and egl["pytest"]["exit"] == 0 and egl["pytest"]["passed"] >= 2
    assert {r["workers"] for r in egl["rows"]} == {1, 2}
    assert "MakeHuman person" in egl["pairs_subject"]  # the human assets reached bench/pairs.py
    speed = json.loads((out / "train_speed.json").read_text())
    got = {(r["network"], r["precision"], r["channels-last"]) for r in speed["rows"]}
    assert got == {(a, p, c) for a in ("fast", "paper") for p in ("fp32", "bf16") for c in ("yes", "no")}
    assert all(r["steps/s"] > 0 for r in speed["rows"])
    gle = json.loads((out / "gl_engine.json").read_text())
    assert {(r["network"], r["precision"]) for r in gle["rows"]} == {
        (n, p) for n in ("fast", "paper") for p in ("float32", "float16")
    }
    assert all(
        r["ms per tile"] > 0 and r["passes"] == len(gle["per_pass"][f"{r['network']}_{r['precision']}"])
        for r in gle["rows"]
    )
    lat = json.loads((out / "latency.json").read_text())
    runtimes = {(r["network"], r["runtime"]) for r in lat["rows"]}
    for arch in ("fast", "paper"):
        assert any(a == arch and "compile" in rt for a, rt in runtimes)
        assert (arch, "onnxruntime CPU (host I/O)") in runtimes
    train = json.loads((out / "train_default.json").read_text())
    assert train["rows"][0]["steps done"] >= 1 and train["rows"][0]["status"] == "interrupted"  # SIGINT at budget
    assert train["train_exit"] == 130
    assert train["walkers"] == ["walker0.glb"]  # a walking person trained beside the people, as on the CPU
    with tarfile.open(out / "train_run.tar") as tar:
        names = set(tar.getnames())
        info = json.load(tar.extractfile("run/run.json"))
        evaluated = json.load(tar.extractfile("run/eval_new/eval.json"))
    assert {"run/last.pt", "run/run.json", "run/model.onnx", "run/eval_new/eval.json"} <= names
    # validated and scored as the CPU script: the people's own cameras at the card's four densities
    assert info["val_data"].endswith("val-density_64") and info["monitor_data"].endswith("test-density_64")
    assert set(evaluated["density"]) == {"10k", "30k", "100k", "300k"}


def test_collect_copies_results_and_unpacks_the_run(dry, tmp_path):
    out, _ = dry
    results, run_dir = tmp_path / "results", tmp_path / "run"
    cmd = [
        sys.executable,
        str(REPO / "bench/gpu/collect.py"),
        str(out),
        "--results",
        str(results),
        "--run-dir",
        str(run_dir),
    ]
    refused = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert refused.returncode != 0 and "dry run" in refused.stderr  # dry figures never land in results
    subprocess.run(cmd + ["--allow-dry"], check=True, capture_output=True, text=True)
    assert sorted(p.name for p in (results / "gpu").iterdir()) == sorted(f"{s}.json" for s in STAGES)
    index = (results / "README.md").read_text()
    assert "## GPU: training steps per second" in index and "bench/gpu.sh --only latency" in index
    assert (run_dir / "last.pt").is_file() and (run_dir / "run.json").is_file()


def test_a_failing_stage_is_recorded_and_the_next_runs(tmp_path):
    out = tmp_path / "out"
    # no people to train on: train_default fails; egl after it still runs
    proc = gpu_sh(out, "--only", "train_default,egl", env_extra={"POINTLIFT_HUMANS": str(tmp_path / "nobody")})
    assert proc.returncode == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stages"]["train_default"]["status"] == "error"
    assert summary["stages"]["egl"]["status"] == "ok"
    failed = json.loads((out / "train_default.json").read_text())
    assert failed["status"] == "error" and "needs training, validation" in failed["errors"][0]


def test_unknown_stage_is_refused(tmp_path):
    proc = gpu_sh(tmp_path, "--only", "nope")
    assert proc.returncode == 2 and "unknown stage" in proc.stderr


# --- the headset cost model (bench/headset_cost.py) reads the browser engine's own plan -----------------
def _headset():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_headset_cost", REPO / "bench/headset_cost.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("arch", ["fast", "paper"])
def test_headset_plan_has_the_networks_multiply_adds(tmp_path, arch):
    import torch

    from pointlift.export import export_model
    from pointlift.nn.arch import build, count_macs

    size = 96
    torch.manual_seed(0)
    net = build(arch)
    path = tmp_path / f"{arch}.onnx"
    export_model(net, path, {"tile": size, "splat": {}, "input_points": {}, "eval": {}, "training": {}})
    plan = _headset().plan(path, size)
    conv = [p for p in plan["passes"] if p["label"].startswith("Conv")]
    assert sum(p["macs"] for p in conv) == count_macs(net, size, size)
    # the shader does whole 4-lane groups: never less work than the network's own
    assert all(p["shaderMacs"] >= p["macs"] for p in conv)
    if arch == "paper":  # InstanceNorm runs as block-sum chains down to 1x1, then the apply pass
        assert any(p["label"] == "ReduceVar" for p in plan["passes"])
        assert sum(p["label"] == "InstanceNormalization" for p in plan["passes"]) == sum(
            isinstance(m, torch.nn.InstanceNorm2d) for m in net.modules()
        )


def test_headset_plan_is_the_engines_own_passes():
    """plan.ts counts passes like GlEngine.passesFor and FillPasses.run: the traced engine and hole fill
    (trace.ts) draw the same ones, the fill's first, for the model that has one (the default)."""
    hc = _headset()
    fills = {}
    for name, model in hc.networks().items():
        plan, trace = hc.plan(model, 64, fill_radius=3), hc.trace(model, 64, "float32", fill_radius=3)
        passes = plan["fill"] + plan["passes"]
        assert [p["texels"] for p in passes] == [d["viewport"][2] * d["viewport"][3] for d in trace["draws"]]
        fills[name] = len(plan["fill"])
    assert fills == {"fast": 3 + 2 * 8, "paper": 0}  # 3 grows, LEVELS pulls and LEVELS - 1 pushes, the apply


def test_headset_fill_counts_its_own_formats():
    """The fill's masks are R8 and its levels RGBA32F at either precision: only its crop and output follow it."""
    hc = _headset()
    fill = hc.plan(hc.networks()["fast"], 64, fill_radius=2)["fill"]
    dev = {"fp32": 1e12, "fp16": 2e12, "bw": 1e9, "pass_ms": 0.0}
    grow, apply = fill[0], fill[-1]
    assert hc.pass_ms(grow, dev, "fp32")["bytes"] == 64 * 64 * (16 + 1)  # reads the crop, writes a mask
    assert hc.pass_ms(grow, dev, "fp16")["bytes"] == 64 * 64 * (8 + 1)
    assert grow["fetchAct"] == 64 * 64 * 5  # 2r + 1 taps at most
    assert hc.pass_ms(apply, dev, "fp32")["bytes"] == 64 * 64 * (16 + 16 + 1) + 32 * 32 * 16


def test_headset_roofline_per_pass():
    hc = _headset()
    p = {"shaderMacs": 1e9, "srcTexels": 1e6, "texels": 1e6, "constTexels": 1e3}
    dev = {"fp32": 1e12, "fp16": 2e12, "bw": 1e11, "pass_ms": 0.1}
    f32, f16 = hc.pass_ms(p, dev, "fp32"), hc.pass_ms(p, dev, "fp16")
    assert f32["compute"] == pytest.approx(2.0) and f16["compute"] == pytest.approx(1.0)
    assert f32["bytes"] == 2e6 * 16 + 1e3 * 16 and f16["bytes"] == 2e6 * 8 + 1e3 * 16  # weights stay RGBA32F
    assert f32["ms"] == pytest.approx(max(f32["compute"], f32["memory"]) + 0.1)


def test_headset_calibration_reads_only_h100_replays(tmp_path):
    hc = _headset()
    rows = [{"network": "fast", "precision": "float16", "ms per tile": 0.5}]
    path = tmp_path / "gl_engine.json"
    path.write_text(json.dumps({"rows": rows, "dry_run": False, "machine": {"gpu": "NVIDIA H100 80GB HBM3"}}))
    assert hc.measured_h100(path) == {("fast", "fp16"): 0.5}
    for machine, dry in (({"gpu": None}, False), ({"gpu": "NVIDIA H100 80GB HBM3"}, True)):
        path.write_text(json.dumps({"rows": rows, "dry_run": dry, "machine": machine}))
        assert hc.measured_h100(path) == {}  # llvmpipe or a dry run never calibrates the headset
