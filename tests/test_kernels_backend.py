"""The kernels' two ways to run (:mod:`camtrack.kernels.backend`): the ahead-of-time build
``make`` makes, and numba's JIT. Same plans to the bit; the CLI plans without importing
numba; a call whose argument types the build did not compile, or a stale build, goes to the
JIT and still answers right."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

import camtrack
from camtrack.kernels import backend
from camtrack.kernels.bfp import Heap, heap_fill, heap_pop, new_heap
from camtrack.params import Weights

#: Plans compared between the two: every planner, and the kernels of the guide's search, the
#: slice tables, the DP, BFP's heap, the smoothing and the relaxation.
CASES = [("paper-fig4", "beam", "c"), ("paper-fig4", "bfp", "b"), ("paper-fig4", "optimal", "d"),
         ("aws-bookstore", "optimal", "b"), ("factory", "bfp", "c"), ("museum", "beam", "d")]
WEIGHTS = {"b": dict(time=1000, distance=100, direction=0, movement=0),
           "c": dict(time=1000, distance=0, direction=100, movement=0),
           "d": dict(time=1000, distance=0, direction=0, movement=100)}

PLAN_CASES = f"""
import json, sys
import numpy as np
import camtrack
from camtrack.params import Weights
from camtrack.planner import forget_shared_work
from camtrack.kernels import backend
out = {{}}
for sid, planner, w in {CASES!r}:
    forget_shared_work()
    p = camtrack.plan_tour(camtrack.bundled_scene(sid), planner=planner, weights=Weights(**{WEIGHTS!r}[w]))
    out[f"{{sid}}/{{planner}}/{{w}}"] = [p.status, np.column_stack([p.t, p.target, p.camera]).tobytes().hex(),
                                       p.stats.expanded, p.stats.generated]
print(json.dumps({{"plans": out, "numba": "numba" in sys.modules, "status": backend.compiled_status(),
                  "fallbacks": backend.fallbacks()}}))
"""


def _run(code: str, **env) -> dict:
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                         env=dict(os.environ, **env))
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_make_built_the_kernels_for_this_machine():
    """``make`` ran ``python -m camtrack.build_kernels``: this process loads its module."""
    ok, why = backend.compiled_status()
    assert ok, why
    manifest = json.loads(backend.MANIFEST.read_text())
    assert manifest["jit_only"] == []  # every kernel Python calls is compiled
    assert "camtrack.kernels.bfp.bfp_kernel" in manifest["exports"]


def test_compiled_and_jit_kernels_plan_the_same_to_the_bit():
    compiled = _run(PLAN_CASES, CAMTRACK_KERNELS="compiled")
    jit = _run(PLAN_CASES, CAMTRACK_KERNELS="jit")
    assert compiled["status"][0] and not compiled["numba"] and compiled["fallbacks"] == {}
    assert not jit["status"][0] and jit["numba"]
    assert compiled["plans"].keys() == jit["plans"].keys()
    for case, want in jit["plans"].items():
        assert compiled["plans"][case] == want, case
        assert want[0] == "ok", case


def test_the_cli_plans_without_numba():
    """``camtrack plan`` and ``camtrack validate``: nothing imports numba, nothing falls back."""
    code = (
        "import json, sys, tempfile, contextlib, io\n"
        "from camtrack.cli import main\n"
        "from camtrack.kernels import backend\n"
        "f = tempfile.mktemp(suffix='.json')\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):\n"
        "    rcs = [main(['plan', 'paper-fig4', '--out', f, '--quiet']), main(['validate', 'paper-fig4', f]),\n"
        "           main(['plan', 'factory', '--planner', 'bfp', '--out', f, '--quiet'])]\n"
        "print(json.dumps({'rcs': rcs, 'numba': 'numba' in sys.modules, 'fallbacks': backend.fallbacks()}))\n"
    )
    res = _run(code)
    assert res == {"rcs": [0, 0, 0], "numba": False, "fallbacks": {}}


def test_a_stale_build_is_left_to_the_jit():
    """Sources changed since the build (here: the digest says so): the JIT plans, the same plan."""
    code = ("from camtrack.kernels import backend\n"
            "backend.source_digest = lambda: 'not the build'\n") + PLAN_CASES.replace(
        f"{CASES!r}", repr(CASES[:1]))
    stale = _run(code)
    assert stale["numba"] and not stale["status"][0] and "stale" in stale["status"][1]
    fresh = _run(PLAN_CASES.replace(f"{CASES!r}", repr(CASES[:1])))
    assert not fresh["numba"]
    assert stale["plans"] == fresh["plans"]


def test_arguments_of_other_types_go_to_the_jit():
    """The compiled wrapper would read an int32 or strided array as int64 / contiguous memory:
    such a call runs under the JIT instead, answers what the compiled kernel answers for the
    converted arguments, and is noted."""
    code = (
        "import json, sys, numpy as np\n"
        "from camtrack.kernels import backend\n"
        "from camtrack.kernels.bfp import heap_fill, heap_pop, new_heap\n"
        "def pops(h):\n"
        "    return [tuple(float(x) for x in heap_pop(h)) for _ in range(int(h.size[0]))]\n"
        "costs = np.array([3.0, 1.0, 2.0, 1.0, 0.5, 9.0])\n"
        "nodes = np.array([10, 11, 12, 13, 14, 15])\n"
        "want = pops(heap_fill(new_heap(2), False, 1, costs, nodes))\n"
        "before = 'numba' in sys.modules\n"
        "got32 = pops(heap_fill(new_heap(2), False, 1, costs, nodes.astype(np.int32)))\n"
        "wide = np.repeat(costs, 2)[::2]\n"
        "got_strided = pops(heap_fill(new_heap(2), False, 1, wide, nodes))\n"
        "print(json.dumps({'want': want, 'int32': got32, 'strided': got_strided, 'before': before,\n"
        "                  'after': 'numba' in sys.modules, 'fallbacks': backend.fallbacks()}))\n"
    )
    res = _run(code, CAMTRACK_KERNELS="compiled")
    assert res["want"] == [[0.5, 0, 4, 14], [1.0, 0, 1, 11], [1.0, 0, 3, 13], [2.0, 0, 2, 12], [3.0, 0, 0, 10],
                           [9.0, 0, 5, 15]]
    assert res["int32"] == res["want"] and res["strided"] == res["want"]
    assert not res["before"] and res["after"]
    assert "int32" in res["fallbacks"]["camtrack.kernels.bfp.heap_fill"]


def test_the_array_heap_pops_in_tuple_order():
    """OPEN's heap (BFP): random entries, many ties in both keys, pushed past its capacity,
    pop in Python's tuple order (what heapq on tuples gave)."""
    rng = np.random.default_rng(7)
    for capacity in (1, 3, 64):
        costs = rng.integers(0, 5, 300).astype(float)
        nodes = rng.integers(0, 40, 300)
        h = heap_fill(new_heap(capacity), True, 4, costs, nodes)
        assert isinstance(h, Heap) and h.keys.shape[0] >= 300 and int(h.size[0]) == 300
        got = [heap_pop(h) for _ in range(300)]
        want = sorted((-4.0, float(c), a, int(n)) for a, (c, n) in enumerate(zip(costs, nodes)))
        assert [tuple(g) for g in got] == want
        assert int(h.size[0]) == 0


def test_type_specs_of_the_manifest():
    """What the build writes for numba's types, and what it cannot export."""
    import numba

    from camtrack.build_kernels import type_spec

    assert type_spec(numba.typeof(np.zeros((2, 3)))) == ["array", "float64", 2, "C"]
    assert type_spec(numba.typeof(np.zeros((4, 4), np.int8)[:, 1])) == ["array", "int8", 1, "A"]
    assert type_spec(numba.typeof(1.5)) == ["scalar", "float64"]
    assert type_spec(numba.typeof(True)) == ["scalar", "bool"]
    spec = type_spec(numba.typeof(new_heap(4)))
    assert spec == ["namedtuple", "camtrack.kernels.bfp:Heap", [["array", "float64", 2, "C"],
                                                                 ["array", "int64", 2, "C"], ["array", "int64", 1, "C"]]]
    assert type_spec(numba.typeof(numba.typed.List.empty_list(numba.types.int64))) is None


def test_plans_in_this_process_use_the_compiled_kernels():
    """The suite itself plans with the build (the golden plans are checked on it): a plan
    with each planner sends no kernel call to the JIT."""
    assert backend.compiled_status()[0]
    before = backend.fallbacks()
    for planner in ("beam", "bfp", "optimal"):
        assert camtrack.plan_tour(camtrack.bundled_scene("paper-fig4"), planner=planner,
                                  weights=Weights(**WEIGHTS["c"])).ok
    assert backend.fallbacks() == before
