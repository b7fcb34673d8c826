"""How the kernels run: compiled ahead of time when a build matches the sources, else numba's JIT.

The kernel modules decorate their functions with :func:`kernel` instead of ``numba.njit``.
Importing them does not import numba: a :class:`Kernel` decides what runs at its first call.

- **Ahead of time** (``compiled``). ``python -m camtrack.build_kernels`` (run by ``make``)
  compiles every signature the JIT compiled while planning warm-up tours into one
  extension module beside these sources (numba's ``pycc``; numba is not needed to load it).
  Its manifest names, for each exported function, the argument types it was compiled for,
  and the digest of the kernel sources, numba's version and the CPU it was built on. A
  process uses the module only when all of these match (:func:`compiled_status`), and a call
  goes to it only when its arguments have exactly those types (array dtype, dimensions and
  layout, scalar kinds, the packs' classes), since the compiled wrapper would read other
  types' memory as its own.
- **JIT** (``jit``). Anything else (another argument type, a kernel the build did not export,
  no build, ``CAMTRACK_KERNELS=jit``) imports numba, makes ``numba.njit`` dispatchers of
  every kernel, puts them in the kernel modules' globals (so compiled code calls compiled
  code) and runs there; numba caches on disk (``cache=True``).

Both are the same LLVM compilation of the same source, so plans are identical (the golden
tests run under both). The compiled module releases the GIL like ``nogil`` kernels do.
``CAMTRACK_KERNELS`` = ``auto`` (default), ``compiled`` (the same, but a missing or stale
build is an error) or ``jit``.

Examples
--------
>>> from camtrack.kernels.backend import kernel
>>> @kernel(cache=False)
... def twice(x):
...     return 2.0 * x
>>> twice(1.5)
3.0
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import json
import logging
import os
import sys
import threading
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["MANIFEST", "MODULE_NAME", "Kernel", "compiled_status", "fallbacks", "kernel", "kernels",
           "numba_version", "source_digest", "use_jit"]

log = logging.getLogger("camtrack.kernels")

HERE = Path(__file__).resolve().parent
#: The compiled module's import name and its manifest's path.
MODULE_NAME = "camtrack_kernels_aot"
MANIFEST = HERE / f"{MODULE_NAME}.json"

_REGISTRY: list[Kernel] = []
_LOCK = threading.RLock()
_STATE: dict[str, Any] = {"patched": 0, "compiled": None, "status": None}
#: Kernels that fell back to the JIT while a compiled module was loaded: name -> reason.
_FALLBACKS: dict[str, str] = {}


def _mode() -> str:
    mode = os.environ.get("CAMTRACK_KERNELS", "auto")
    if mode not in ("auto", "compiled", "jit"):
        raise ValueError(f"CAMTRACK_KERNELS={mode!r}: expected auto, compiled or jit")
    return mode


class Kernel:
    """A compiled function: the ahead-of-time build's, or numba's JIT dispatcher.

    Parameters
    ----------
    py_func : callable
        The kernel's Python source (numba's nopython subset).
    options : dict
        ``numba.njit``'s options (``cache``, ``nogil``, ``inline``, ``error_model``...).
    """

    def __init__(self, py_func: Callable, options: dict):
        self.py_func = py_func
        self.options = options
        self.key = f"{py_func.__module__}.{py_func.__qualname__}"
        self.dispatcher = None
        self._call = self._first_call
        functools.update_wrapper(self, py_func)

    def __call__(self, *args):
        return self._call(*args)

    def __repr__(self) -> str:
        return f"<kernel {self.key}>"

    def _first_call(self, *args):
        with _LOCK:
            if self._call == self._first_call:
                variants = _compiled_variants(self.key)
                self._call = _checked(self, variants) if variants else self.jit()
        return self._call(*args)

    def jit(self):
        """This kernel's numba dispatcher (importing numba and making every kernel's)."""
        if self.dispatcher is None:
            use_jit()
        return self.dispatcher


def kernel(**options) -> Callable[[Callable], Kernel]:
    """Decorate a kernel: ``numba.njit(**options)`` when it runs under the JIT."""
    def wrap(py_func: Callable) -> Kernel:
        k = Kernel(py_func, options)
        with _LOCK:
            _REGISTRY.append(k)
        return k
    return wrap


def kernels() -> list[Kernel]:
    """Every kernel of the imported kernel modules."""
    return list(_REGISTRY)


def use_jit() -> None:
    """Make every kernel's numba dispatcher (importing numba) and put the dispatchers in the
    kernel modules' globals; kernels not yet bound to compiled code will run under the JIT."""
    with _LOCK:
        import numba

        for k in _REGISTRY:
            if k.dispatcher is None:
                k.dispatcher = numba.njit(**k.options)(k.py_func)
        if _STATE["patched"] != len(_REGISTRY):  # compiled code must find dispatchers, not kernels
            for name, mod in list(sys.modules.items()):
                if name.startswith("camtrack.kernels.") and mod is not None:
                    space = vars(mod)
                    for attr, value in list(space.items()):
                        if isinstance(value, Kernel):
                            space[attr] = value.dispatcher
            _STATE["patched"] = len(_REGISTRY)


def fallbacks() -> dict[str, str]:
    """Kernels that ran under the JIT although a compiled module was loaded, and why."""
    return dict(_FALLBACKS)


# ---------------------------------------------------------------------- the compiled module
def source_digest() -> str:
    """Digest of what the compiled module depends on: the kernel sources, numba's and
    Python's versions, and this machine's CPU (the build targets the host's instructions)."""
    h = hashlib.sha256()
    for path in sorted(HERE.glob("*.py")):
        if path.name != "backend.py":
            h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    h.update(_cpu_id().encode())
    h.update(sys.version.encode())
    return h.hexdigest()


def _cpu_id() -> str:
    """The machine and its first CPU's model and instruction-set flags (Linux), else the machine."""
    machine = os.uname().machine if hasattr(os, "uname") else sys.platform
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            lines = [ln for ln in f.read().splitlines() if ln.startswith(("model name", "flags"))][:2]
    except OSError:
        lines = []
    return machine + "|" + "|".join(lines)


def numba_version() -> str | None:
    """The installed numba's version (None without numba), without importing it: from the
    name of its ``numba-<version>.dist-info`` beside the package (``importlib.metadata``
    would take 14 ms to import, a twentieth of a CLI plan)."""
    spec = importlib.util.find_spec("numba")
    if spec is None or not spec.submodule_search_locations:
        return None
    site = Path(next(iter(spec.submodule_search_locations))).parent
    for name in sorted(os.listdir(site)):
        if name.startswith("numba-") and name.endswith(".dist-info"):
            return name[len("numba-"):-len(".dist-info")]
    return None


def compiled_status() -> tuple[bool, str]:
    """Whether this process can use the compiled module, and why (or why not)."""
    with _LOCK:
        if _STATE["status"] is None:
            _STATE["status"] = (False, "CAMTRACK_KERNELS=jit") if _mode() == "jit" else _open_manifest()
        return _STATE["status"]


def _open_manifest() -> tuple[bool, str]:
    try:
        manifest = json.loads(MANIFEST.read_text())
    except (OSError, ValueError):
        return False, "no compiled kernels (python -m camtrack.build_kernels makes them)"
    path = HERE / manifest.get("file", "")
    if manifest.get("digest") != source_digest():
        return False, "the compiled kernels are stale (sources, Python or CPU changed)"
    if manifest.get("numba") != numba_version():
        return False, f"the compiled kernels were built with numba {manifest.get('numba')}"
    if not path.is_file() or path.stat().st_size != manifest.get("size"):
        return False, f"{path.name} is missing or not the one built"
    loader = importlib.machinery.ExtensionFileLoader(MODULE_NAME, str(path))
    spec = importlib.util.spec_from_file_location(MODULE_NAME, str(path), loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    _STATE["compiled"] = (module, manifest["exports"])
    return True, f"compiled kernels ({len(manifest['exports'])} kernels, {path.name})"


def _compiled_variants(key: str) -> list[tuple[Callable, Callable]]:
    ok, why = compiled_status()
    if not ok:
        if _mode() == "compiled":
            raise RuntimeError(f"CAMTRACK_KERNELS=compiled but {why}: run `python -m camtrack.build_kernels`")
        return []
    module, exports = _STATE["compiled"]
    variants = []
    for entry in exports.get(key, []):
        check = _checker(entry["args"])
        if check is not None:
            variants.append((getattr(module, entry["symbol"]), check))
    if not variants:
        _FALLBACKS[key] = "not in the compiled module"
        log.warning("kernel %s runs under numba's JIT: not in the compiled module", key)
    return variants


def _checked(k: Kernel, variants: list[tuple[Callable, Callable]]) -> Callable:
    """A call that goes to the compiled variant whose argument types match exactly, else
    to the JIT (noted in :func:`fallbacks`)."""
    def call(*args):
        for fn, check in variants:
            if check(args):
                return fn(*args)
        return _fallback(k, args)
    return call


def _fallback(k: Kernel, args: tuple):
    if k.key not in _FALLBACKS:
        _FALLBACKS[k.key] = why = "argument types " + ", ".join(_describe(a) for a in args)
        log.warning("kernel %s runs under numba's JIT: the compiled module has no variant for %s", k.key, why)
    return k.jit()(*args)


def _describe(a: Any) -> str:
    if isinstance(a, np.ndarray):
        return f"{a.dtype}[{a.ndim}d{',C' if a.flags.c_contiguous else ''}]"
    if isinstance(a, tuple):
        return f"{type(a).__name__}(" + ", ".join(_describe(x) for x in a) + ")"
    return type(a).__name__


# ---------------------------------------------------------------------- argument checks
def _checker(spec: list) -> Callable[[tuple], bool] | None:
    """``check(args) -> bool`` for a manifest's argument specs (see
    :func:`camtrack.build_kernels.type_spec`): the arguments are checked as one tuple; None
    if a spec names a class this process cannot import."""
    try:
        return _check_one(["tuple", spec])
    except (ImportError, AttributeError):
        return None


_SCALARS = {"int64": (int, np.int64), "float64": (float, np.float64), "bool": (bool, np.bool_)}


def _check_one(spec: list) -> Callable[[Any], bool]:
    kind = spec[0]
    if kind == "array":
        dtype, ndim, layout = np.dtype(spec[1]), spec[2], spec[3]
        if layout == "C":
            return lambda a: type(a) is np.ndarray and a.dtype == dtype and a.ndim == ndim and a.flags.c_contiguous
        if layout == "F":
            return lambda a: (type(a) is np.ndarray and a.dtype == dtype and a.ndim == ndim and a.flags.f_contiguous
                              and not a.flags.c_contiguous)
        return lambda a: type(a) is np.ndarray and a.dtype == dtype and a.ndim == ndim
    if kind == "scalar":
        name = spec[1]
        if name in _SCALARS:
            py, np_type = _SCALARS[name]
            return lambda a: type(a) is py or type(a) is np_type
        np_type = np.dtype(name).type
        return lambda a: type(a) is np_type
    if kind == "none":
        return lambda a: a is None
    items = [_check_one(s) for s in spec[-1]]
    n = len(items)
    if kind == "tuple":
        cls = tuple
    else:  # namedtuple: ["namedtuple", "module:qualname", [fields]]
        module, _, qualname = spec[1].partition(":")
        cls = functools.reduce(getattr, qualname.split("."), importlib.import_module(module))

    def check(a: Any) -> bool:
        if type(a) is not cls or len(a) != n:
            return False
        for c, x in zip(items, a):
            if not c(x):
                return False
        return True
    return check
