"""``make bench``: the CLI's wall time, process start included, against a minimal pure-Python BFP.

Runs each command ``--repeats`` times (after one warm-up run, so that files are in the page
cache and numba's JIT cache is on disk, as after ``make``; ``make`` also writes camtrack's
bytecode, which Python itself does not under ``PYTHONDONTWRITEBYTECODE``) and reports the median and range
of the wall time: ``python -c pass`` (the interpreter), ``python -c "import numpy,
shapely"`` (the floor of any process that plans with camtrack's geometry), the reference
(``reference_bfp.py``: a few dozen lines of standard-library BFP on the same scene and
tour), ``camtrack plan paper-fig4`` with the default planner and with BFP on the kernels
compiled ahead of time (``make kernels``), and the default again under numba's JIT
(``CAMTRACK_KERNELS=jit``: what runs without the build). Writes benchmarks/results/cli.json.

Usage: python benchmarks/bench_cli.py [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = HERE / "results"
CAMTRACK = [sys.executable, "-m", "camtrack.cli"]
COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "import numpy, shapely": [sys.executable, "-c", "import numpy, shapely"],
    "reference BFP (pure Python)": [sys.executable, str(HERE / "reference_bfp.py"), str(ROOT / "scenes" / "paper-fig4.json")],
    "camtrack plan paper-fig4": CAMTRACK + ["plan", "paper-fig4", "--quiet", "--out", "/dev/null"],
    "camtrack plan paper-fig4 --planner bfp": CAMTRACK + ["plan", "paper-fig4", "--planner", "bfp", "--quiet",
                                                          "--out", "/dev/null"],
    "camtrack plan paper-fig4, JIT kernels": ["env", "CAMTRACK_KERNELS=jit"] + CAMTRACK + [
        "plan", "paper-fig4", "--quiet", "--out", "/dev/null"],
}


def wall(cmd: list[str]) -> float:
    """Seconds from process start to exit (the command must succeed)."""
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=ROOT)
    return time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    rows = []
    for name, cmd in COMMANDS.items():
        wall(cmd)  # kernels compiled and cached, files in the page cache
        ts = [wall(cmd) for _ in range(args.repeats)]
        rows.append({"command": name, "median_s": statistics.median(ts), "min_s": min(ts), "max_s": max(ts)})
        print(f"[bench_cli] {name}: {statistics.median(ts):.2f} s", file=sys.stderr, flush=True)
    ref = next(r for r in rows if r["command"].startswith("reference"))["median_s"]
    for r in rows:
        r["vs_reference"] = r["median_s"] / ref
    OUT.mkdir(exist_ok=True)
    (OUT / "cli.json").write_text(json.dumps({"repeats": args.repeats, "rows": rows}, indent=2) + "\n")
    print(f"\nCLI wall time, process start included (median of {args.repeats}, range; target: camtrack <= 3x the reference)")
    print(f"{'command':42s} {'median s':>9s} {'range s':>13s} {'x ref':>6s}")
    for r in rows:
        print(f"{r['command']:42s} {r['median_s']:9.2f} {r['min_s']:6.2f}-{r['max_s']:<6.2f} {r['vs_reference']:6.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
