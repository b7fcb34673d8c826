"""A real uvicorn process (``python -m app``) on a free port: plan, then read it back."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parent.parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def server(tmp_path):
    port = free_port()
    env = {**os.environ, "CAMTRACK_PORT": str(port), "CAMTRACK_HOST": "127.0.0.1",
           "CAMTRACK_DATA_DIR": str(tmp_path / "data"), "CAMTRACK_LOG_LEVEL": "warning"}
    env.pop("CAMTRACK_DATABASE_URL", None)
    proc = subprocess.Popen([sys.executable, "-m", "app"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 30
        while True:
            if proc.poll() is not None:
                pytest.fail(f"server exited: {proc.stdout.read()}")
            try:
                if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                pytest.fail("server did not come up within 30 s")
            time.sleep(0.1)
        yield base, proc, tmp_path / "data"
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_post_a_plan_then_get_it_back(server):
    base, proc, data = server
    with httpx.Client(base_url=base, timeout=30) as c:
        r = c.post("/api/plans", json={"scene_id": "paper-fig4"})
        assert r.status_code == 201, r.text
        plan = r.json()
        assert plan["status"] == "ok" and len(plan["samples"]) == 515
        got = c.get(f"/api/plans/{plan['id']}")
        assert got.status_code == 200 and got.json() == plan
        assert c.get("/openapi.json").json()["paths"]["/api/plans"]["post"]
    assert (data / "camtrack.db").is_file()
    proc.terminate()
    out, _ = proc.communicate(timeout=10)
    assert f"{base}/docs" in out and f"{base}/api/health" in out
