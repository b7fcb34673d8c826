"""Real service processes for the process-level tests: ``python -m app`` on a free port.

Used by the fault, PostgreSQL and load tests (and benchmarks/load_test.py). Traffic goes
to 127.0.0.1 only.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """One ``python -m app`` subprocess; ``start()`` waits for /api/health."""

    def __init__(self, data_dir: Path, *, database_url: str | None = None, port: int | None = None,
                 env: dict[str, str] | None = None, log: Path | None = None) -> None:
        self.data_dir = Path(data_dir)
        self.database_url = database_url
        self.port = port or free_port()
        self.extra_env = dict(env or {})
        self.log = log or (self.data_dir.parent / f"server-{self.port}.log")
        self.proc: subprocess.Popen | None = None

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, timeout: float = 60.0) -> Server:
        env = {**os.environ, "CAMTRACK_PORT": str(self.port), "CAMTRACK_HOST": "127.0.0.1",
               "CAMTRACK_DATA_DIR": str(self.data_dir), "CAMTRACK_LOG_LEVEL": "warning",
               "CAMTRACK_VIEWER_ENABLED": "false", "CAMTRACK_VIEWER_PORT": str(free_port()), **self.extra_env}
        env.pop("CAMTRACK_DATABASE_URL", None)
        if self.database_url:
            env["CAMTRACK_DATABASE_URL"] = self.database_url
        self.log.parent.mkdir(parents=True, exist_ok=True)
        out = open(self.log, "ab")  # noqa: SIM115 - closed with the process
        self.proc = subprocess.Popen([sys.executable, "-m", "app"], cwd=ROOT, env=env, stdout=out,
                                     stderr=subprocess.STDOUT)
        out.close()
        deadline = time.monotonic() + timeout
        while True:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}: {self.log.read_text()[-2000:]}")
            try:
                if httpx.get(f"{self.base}/api/health", timeout=1).status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                self.kill()
                raise RuntimeError(f"server did not come up within {timeout} s: {self.log.read_text()[-2000:]}")
            time.sleep(0.05)

    def kill9(self) -> None:
        """SIGKILL: no shutdown handlers, no flush, like a power cut for the process."""
        if self.proc is not None and self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGKILL)
            self.proc.wait(10)

    def kill(self) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.kill9()

    def __enter__(self) -> Server:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.kill()
