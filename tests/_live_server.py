"""A real ``python -m app`` server in a subprocess, on free ports (browser and viewer tests)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent
ARTIFACTS = ROOT / "artifacts"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update", "--no-first-run",
                 "--disable-sync"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class LiveServer:
    proc: subprocess.Popen
    base: str
    viewer_port: int
    log_path: Path

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)


def start_server(data_dir: Path, *, timeout: float = 60.0) -> LiveServer:
    port, vport = free_port(), free_port()
    while vport == port:
        vport = free_port()
    env = {**os.environ, "CAMTRACK_HOST": "127.0.0.1", "CAMTRACK_PORT": str(port),
           "CAMTRACK_VIEWER_PORT": str(vport), "CAMTRACK_DATA_DIR": str(data_dir), "CAMTRACK_LOG_LEVEL": "warning"}
    data_dir.mkdir(parents=True, exist_ok=True)
    log_path = data_dir / "server.log"
    log = open(log_path, "wb")  # noqa: SIM115 - closed with the process
    proc = subprocess.Popen([sys.executable, "-m", "app"], cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    end = time.monotonic() + timeout
    while True:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited early:\n{log_path.read_text(errors='replace')}")
        try:
            r = httpx.get(f"{base}/api/viewer", timeout=2)
            if r.status_code == 200 and r.json().get("port"):
                return LiveServer(proc, base, int(r.json()["port"]), log_path)
        except httpx.HTTPError:
            pass
        if time.monotonic() > end:
            proc.kill()
            raise RuntimeError(f"server did not start in {timeout} s:\n{log_path.read_text(errors='replace')}")
        time.sleep(0.1)


def wait_for(cond, timeout: float = 30.0, interval: float = 0.05, what: str = "condition"):
    """Poll ``cond()`` until it returns a truthy value; return it (or fail after ``timeout``)."""
    end = time.monotonic() + timeout
    while True:
        v = cond()
        if v:
            return v
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(interval)


def image_variance(path: Path) -> float:
    from PIL import Image, ImageStat

    with Image.open(path) as im:
        stat = ImageStat.Stat(im.convert("L"))
    return float(stat.var[0])
