"""Compile the kernels ahead of time: ``python -m camtrack.build_kernels``.

Plans small tours with every planner under numba's JIT, then compiles every signature the
JIT compiled or loaded from its disk cache (every kernel called from Python, with those
argument types; with a cold cache also the kernels called only from other kernels, which
are compiled into their callers either way) with numba's ``pycc`` into one extension module
beside the sources, for this machine's CPU, with each
kernel's ``njit`` options (``nogil`` releases the GIL, ``error_model``), and writes the
manifest :mod:`camtrack.kernels.backend` checks before using it. Signatures pycc cannot
export (BFP's typed-list heap) stay with the JIT. Written to a temporary directory and
moved into place, manifest last, so a process never loads half a build.

``make`` runs it after installing (``--if-stale``: only when the sources, numba, Python or
the CPU changed); a failed build leaves the JIT in charge (exit 1, the reason on stderr).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import pkgutil
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["exercise", "main", "type_spec"]


def type_spec(t) -> list | None:
    """A numba type as the manifest's argument spec (what :mod:`~camtrack.kernels.backend`
    checks a call against), or None for a type the compiled module cannot take or return."""
    from numba.core import types

    if isinstance(t, types.Array):
        return ["array", str(t.dtype), t.ndim, t.layout]
    if isinstance(t, types.Boolean):
        return ["scalar", "bool"]
    if isinstance(t, (types.Integer, types.Float)):
        return ["scalar", str(t)]
    if isinstance(t, types.NoneType):
        return ["none"]
    if isinstance(t, types.BaseNamedTuple):
        items = [type_spec(x) for x in t.types]
        cls = t.instance_class
        return None if None in items else ["namedtuple", f"{cls.__module__}:{cls.__qualname__}", items]
    if isinstance(t, types.BaseTuple):
        items = [type_spec(x) for x in t.types]
        return None if None in items else ["tuple", items]
    return None


def exercise() -> None:
    """Run what a user's first commands run: the service's warm-up tours with every planner,
    and ``camtrack plan`` / ``camtrack validate`` of a bundled scene with each planner; and
    pop OPEN's heap from Python (as tools and tests do; the planners pop it in compiled code)."""
    import contextlib
    import io

    import numpy as np

    from camtrack.cli import main as cli
    from camtrack.kernels.bfp import heap_fill, heap_pop, new_heap
    from camtrack.planner import PLANNERS, warm_up

    warm_up()
    heap_pop(heap_fill(new_heap(1), True, 0, np.zeros(2), np.arange(2, dtype=np.int64)))
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stderr(io.StringIO()), \
            contextlib.redirect_stdout(io.StringIO()):
        for planner in PLANNERS:
            out = str(Path(tmp) / f"{planner}.json")
            cli(["plan", "paper-fig4", "--planner", planner, "--out", out, "--quiet"])
            cli(["validate", "paper-fig4", out])


def _compile(entries: list, out_dir: Path) -> Path:
    """pycc-compile ``entries`` [(symbol, kernel, signature)] into ``out_dir``."""
    import numba.pycc.compiler as pycc_compiler
    from numba.pycc import CC

    from camtrack.kernels.backend import MODULE_NAME

    options = {k.py_func: k.options for _, k, _ in entries}
    compile_extra = pycc_compiler.compile_extra

    def with_options(typingctx, targetctx, func, args, return_type, flags, locals, **kws):
        flags = flags.copy()
        opts = options.get(func, {})
        flags.release_gil = bool(opts.get("nogil", False))
        flags.error_model = opts.get("error_model", "python")
        return compile_extra(typingctx, targetctx, func, args, return_type, flags, locals, **kws)

    cc = CC(MODULE_NAME)
    cc.output_dir = str(out_dir)
    cc.target_cpu = "host"
    for symbol, k, sig in entries:
        cc.export(symbol, sig)(k.py_func)
    pycc_compiler.compile_extra = with_options
    try:
        cc.compile()
    finally:
        pycc_compiler.compile_extra = compile_extra
    built = [p for p in out_dir.iterdir() if p.name.startswith(MODULE_NAME) and p.suffix in (".so", ".pyd")]
    if len(built) != 1:
        raise RuntimeError(f"pycc made {[p.name for p in out_dir.iterdir()]}")
    return built[0]


def _write_whole(target: Path, data: bytes) -> None:
    """Write ``target`` through a part file of this process: a reader, or a build racing this
    one, sees the old file or the new one whole."""
    part = target.with_name(f".{target.name}.{os.getpid()}.part")
    part.write_bytes(data)
    os.replace(part, target)


def build(verbose: bool = True) -> dict:
    """Record, compile and install the module; returns the manifest."""
    os.environ["CAMTRACK_KERNELS"] = "jit"
    from camtrack.kernels import backend

    t0 = time.perf_counter()
    if verbose:
        print("camtrack: compiling the planning kernels ahead of time for this machine (once; about a minute "
              "on a fresh install)...", file=sys.stderr, flush=True)
    for info in pkgutil.iter_modules([str(backend.HERE)]):  # every kernel, before recording
        importlib.import_module(f"camtrack.kernels.{info.name}")
    backend.use_jit()
    exercise()
    entries, exports, skipped = [], {}, []
    for k in backend.kernels():  # every signature compiled or loaded from the cache
        for j, sig in enumerate(k.dispatcher.nopython_signatures):
            spec = [type_spec(a) for a in sig.args]
            if None in spec or type_spec(sig.return_type) is None:
                skipped.append(f"{k.key}{tuple(str(a) for a in sig.args)}")
                continue
            symbol = f"{k.key.replace('.', '_')}__{j}"
            entries.append((symbol, k, sig))
            exports.setdefault(k.key, []).append({"symbol": symbol, "args": spec})
    t1 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        built = _compile(entries, Path(tmp))
        target = backend.HERE / built.name
        _write_whole(target, built.read_bytes())
    manifest = {"digest": backend.source_digest(), "numba": backend.numba_version(), "file": target.name,
                "size": target.stat().st_size, "exports": exports, "jit_only": skipped}
    _write_whole(backend.MANIFEST, json.dumps(manifest, indent=1, sort_keys=True).encode())
    if verbose:
        print(f"compiled {len(entries)} signatures of {len(exports)} kernels into {target.name} "
              f"({target.stat().st_size / 1e6:.1f} MB; recorded in {t1 - t0:.1f} s, compiled in "
              f"{time.perf_counter() - t1:.1f} s); left to the JIT: {len(skipped)}", file=sys.stderr)
    return manifest


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m camtrack.build_kernels", description=__doc__.splitlines()[0])
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("--if-stale", action="store_true",
                        help="do nothing if this process could use the compiled kernels already")
    args = parser.parse_args(argv)
    if args.if_stale and os.environ.get("CAMTRACK_KERNELS", "auto") != "jit":
        from camtrack.kernels.backend import compiled_status

        ok, why = compiled_status()
        if ok:
            if not args.quiet:
                print(f"camtrack: {why}: up to date", file=sys.stderr)
            return 0
    try:
        build(verbose=not args.quiet)
    except Exception as exc:  # the JIT stays in charge: say why, do not break the install
        print(f"camtrack: kernels not compiled ahead of time ({type(exc).__name__}: {exc}); "
              "they run under numba's JIT", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
