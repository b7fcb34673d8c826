"""``python -m app.viewer.ready --pid PID``: wait until the service answers, then print the
page's address and the viewer's real port (``make run``; viser moves to the next port when
its own is taken, so only the running server knows it)."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import urllib.request

__all__ = ["main", "wait_ready"]


def _alive(pid: int | None) -> bool:
    if pid is None:
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def wait_ready(port: int, *, pid: int | None = None, timeout: float = 300.0) -> dict | None:
    """``GET /api/viewer`` once it answers (None: the server died or never answered)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and _alive(pid):
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/viewer", timeout=2) as r:
                return json.load(r)
        except (OSError, ValueError):
            time.sleep(0.3)
    return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--pid", type=int, help="the server's process: stop waiting when it exits")
    ap.add_argument("--port", type=int, default=int(os.environ.get("CAMTRACK_PORT", "8000")))
    args = ap.parse_args(argv)
    info = wait_ready(args.port, pid=args.pid)
    if info is None:
        print("camtrack: the server did not answer", file=sys.stderr, flush=True)
        return 1
    viewer = f"the 3D viewer on port {info['port']}" if info.get("enabled") else "the 3D viewer is off"
    print(f"camtrack: open the page at http://localhost:{args.port}/  ({viewer})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
