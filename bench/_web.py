"""Shared by the benchmarks that drive the viewer: serve the built viewer (web/dist, plus any
files) with the real ``pointlift view`` server on a free loopback port and run one of
``web/bench/*.mjs`` (headless Chromium) against it."""

from __future__ import annotations

import subprocess
import threading
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_web_bench(script: str, *args: str, files: list[Path] | None = None, timeout: float = 3600) -> str:
    """stdout of ``node web/bench/SCRIPT URL ARGS...``; a failing script raises with its stderr's tail."""
    from pointlift.serve import Site, default_dist, make_server

    server = make_server(Site(default_dist(), files or []), port=0)
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.1}, daemon=True)
    thread.start()
    try:
        cmd = ["node", str(REPO / "web" / "bench" / script), f"http://127.0.0.1:{server.server_address[1]}/", *args]
        done = subprocess.run(cmd, cwd=REPO / "web", capture_output=True, text=True, timeout=timeout)
        if done.returncode != 0:
            raise RuntimeError(f"{script} failed: {done.stderr.strip()[-2000:]}")
        return done.stdout
    finally:
        server.shutdown()
        server.server_close()
