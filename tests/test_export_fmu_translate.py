"""The Python-to-C translator of the FMU export (webtension.export.fmu.ctranslate).

Each supported construct is translated, compiled with the machine's C compiler and called
through ctypes on inputs where Python's and C's rules differ (negative floor division and
modulo, NaN in min/max, loop bounds evaluated once, tuple swaps); the C result must equal the
Python function's exactly. Constructs outside the subset must be refused with the function,
the line and the construct named.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from webtension.export.fmu.ckinds import (
    SCALAR_FLOAT,
    SCALAR_INT,
    ArrayType,
    TranslationError,
    TupleType,
)
from webtension.export.fmu.ctranslate import CTranslator
from webtension.sim import physics as ph  # the fakes' ph (stage_calls resolves it here)

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")

F1, I1, F2 = ArrayType("f", 1), ArrayType("i", 1), ArrayType("f", 2)
LIMIT = 4


def arith(a, b, k):
    return (a * b - a / b + 2.0 ** b) * (k // 3) + k % 3 + abs(a) - min(a, b) + max(b, k)


def maths(a, b):
    return math.sin(a) * math.cos(b) + math.tanh(a / b) - math.sqrt(b * b) + math.atan2(a, b) \
        + math.exp(-a * a) + math.floor(a) + math.pi


def branches(a, k):
    if a > 1.0 and k >= 2:
        out = 1.0
    elif a < -1.0 or not k:
        out = -1.0 if k > 0 else -2.0
    else:
        out = 0.0
    if 0.0 < a < 0.5:
        out += 10.0
    return out + (3.0 if a != a else 0.0)


def loops(x, n):
    total = 0.0
    for i in range(n):
        n = 0  # Python evaluates range(n) once: this does not stop the loop
        if x[i] < 0.0:
            continue
        total += x[i]
    for i in range(LIMIT - 1, -1, -1):
        total = total * 0.5 + i
    j = 0
    while True:
        j += 1
        if j >= 5:
            break
    return total + j


def matrix(m, v, out):
    a, b = m.shape[0], m.shape[1]
    for i in range(a):
        acc = 0.0
        for j in range(b):
            acc += m[i, j] * v[j]
        out[i] = acc
    lo, hi = out[0], out[a - 1]
    lo, hi = hi, lo  # a swap: both values are read first
    return lo - hi


def helper(x, k):
    x[k] = x[k] * 2.0 + 1.0
    return x[k] > 3.0


def caller(x, n):
    hits = 0
    for k in range(n):
        if helper(x, k):
            hits += 1
    return float(hits)


def int_ops(k, j):
    return (k // j) * 1000 + (k % j) * 100 + ((k | 5) ^ (j & 3)) + (-k // j)


def _compile(t: CTranslator, wrapper: str, tmp_path: Path) -> ctypes.CDLL:
    src = tmp_path / "f.c"
    src.write_text(t.source() + wrapper)
    lib = tmp_path / "f.so"
    subprocess.run(["cc", "-std=c99", "-O2", "-shared", "-fPIC", "-ffp-contract=off",
                    "-o", str(lib), str(src), "-lm"], check=True, capture_output=True)
    return ctypes.CDLL(str(lib))


def _dbl(*values: float) -> list[ctypes.c_double]:
    return [ctypes.c_double(v) for v in values]


def test_arithmetic_and_math_match_python_to_the_last_bit(tmp_path: Path) -> None:
    t = CTranslator()
    fa = t.function(arith, (SCALAR_FLOAT, SCALAR_FLOAT, SCALAR_INT))
    fm = t.function(maths, (SCALAR_FLOAT, SCALAR_FLOAT))
    fi = t.function(int_ops, (SCALAR_INT, SCALAR_INT))
    lib = _compile(t, f"double ca(double a, double b, int64_t k) {{ return {fa}(a, b, k); }}\n"
                      f"double cm(double a, double b) {{ return {fm}(a, b); }}\n"
                      f"int64_t ci(int64_t k, int64_t j) {{ return {fi}(k, j); }}\n", tmp_path)
    lib.ca.restype = lib.cm.restype = ctypes.c_double
    lib.ci.restype = ctypes.c_int64
    rng = np.random.default_rng(5)
    for a, b in rng.normal(0.0, 3.0, (200, 2)):
        b = abs(b) + 0.1
        for k in (-7, -1, 0, 4, 11):
            assert lib.ca(*_dbl(a, b), ctypes.c_int64(k)) == arith(a, b, k)
        assert lib.cm(*_dbl(a, b)) == pytest.approx(maths(a, b), rel=1e-15, abs=1e-15)
    for k in (-17, -3, 0, 5, 22):
        for j in (-4, -1, 3, 7):
            assert lib.ci(ctypes.c_int64(k), ctypes.c_int64(j)) == int_ops(k, j), (k, j)


def test_branches_loops_arrays_and_calls_match_python(tmp_path: Path) -> None:
    t = CTranslator()
    fb = t.function(branches, (SCALAR_FLOAT, SCALAR_INT))
    fl = t.function(loops, (F1, SCALAR_INT))
    fx = t.function(matrix, (F2, F1, F1))
    fc = t.function(caller, (F1, SCALAR_INT))
    lib = _compile(t, f"double cb(double a, int64_t k) {{ return {fb}(a, k); }}\n"
                      f"double cl(double *x, int64_t n) {{ return {fl}((wt_f1){{x, n}}, n); }}\n"
                      f"double cx(double *m, int64_t a, int64_t b, double *v, double *o) {{\n"
                      f"  return {fx}((wt_f2){{m, a, b}}, (wt_f1){{v, b}}, (wt_f1){{o, a}}); }}\n"
                      f"double cc(double *x, int64_t n) {{ return {fc}((wt_f1){{x, n}}, n); }}\n",
                   tmp_path)
    for f in (lib.cb, lib.cl, lib.cx, lib.cc):
        f.restype = ctypes.c_double
    for a in (-3.0, -1.0, 0.25, 0.75, 2.0, math.nan):
        for k in (0, 1, 3):
            got = lib.cb(ctypes.c_double(a), ctypes.c_int64(k))
            assert got == branches(a, k), (a, k)
    ptr = ctypes.POINTER(ctypes.c_double)
    x = np.array([1.0, -2.0, 3.5, 0.0, 4.0])
    assert lib.cl(x.ctypes.data_as(ptr), ctypes.c_int64(5)) == loops(x.copy(), 5)
    m = np.arange(12.0).reshape(3, 4) - 5.0
    v = np.array([0.5, -1.0, 2.0, 0.25])
    out_c, out_py = np.zeros(3), np.zeros(3)
    got = lib.cx(m.ctypes.data_as(ptr), ctypes.c_int64(3), ctypes.c_int64(4),
                 v.ctypes.data_as(ptr), out_c.ctypes.data_as(ptr))
    assert got == matrix(m, v, out_py)
    assert np.array_equal(out_c, out_py)
    xc, xp = np.array([0.5, 1.5, 2.0, -1.0]), np.array([0.5, 1.5, 2.0, -1.0])
    assert lib.cc(xc.ctypes.data_as(ptr), ctypes.c_int64(4)) == caller(xp, 4)
    assert np.array_equal(xc, xp)  # the callee wrote through the array


def unpack(tables, k):
    a, b = tables
    return a[k] + b[k] * tables.b[0]


def test_tuples_of_arrays_unpack_and_expose_fields(tmp_path: Path) -> None:
    pair = TupleType("wt_pair", (("a", F1), ("b", F1)))
    t = CTranslator()
    name = t.function(unpack, (pair, SCALAR_INT))
    lib = _compile(t, "double cu(double *a, double *b, int64_t k) {\n"
                      f"  wt_pair p = {{{{a, 3}}, {{b, 3}}}}; return {name}(p, k); }}\n",
                   tmp_path)
    lib.cu.restype = ctypes.c_double
    a, b = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0])
    ptr = ctypes.POINTER(ctypes.c_double)
    assert lib.cu(a.ctypes.data_as(ptr), b.ctypes.data_as(ptr), ctypes.c_int64(2)) == \
        3.0 + 6.0 * 4.0
    assert "typedef struct { wt_f1 a; wt_f1 b; } wt_pair;" in t.source()


def uses_slice(x):
    return x[1:2] + 1.0


def uses_comprehension(x, n):
    return sum([x[i] for i in range(n)])


def uses_try(x):
    try:
        return x[0]
    except IndexError:
        return 0.0


def uses_list_loop(x):
    total = 0.0
    for v in (1.0, 2.0):
        total += v
    return total


def uses_keywords(x):
    return helper(x, k=0)


def uses_string(x):
    return len("abc") + x[0]


def uses_unknown(x):
    return x[0] * UNDEFINED_CONSTANT  # noqa: F821


def uses_float_index(x):
    return x[0.5 * 2]


def uses_recursion(x, k):
    return uses_recursion(x, k - 1) if k > 0 else x[0]


def uses_while_else(x):
    while x[0] > 0.0:
        x[0] -= 1.0
    else:
        x[0] = 0.0
    return x[0]


@pytest.mark.parametrize(("func", "types", "what"), [
    (uses_slice, (F1,), "a slice"),
    (uses_comprehension, (F1, SCALAR_INT), "ListComp"),
    (uses_try, (F1,), "Try"),
    (uses_list_loop, (F1,), "range(...)"),
    (uses_keywords, (F1,), "keyword arguments"),
    (uses_string, (F1,), "the constant 'abc'"),
    (uses_unknown, (F1,), "UNDEFINED_CONSTANT"),
    (uses_float_index, (F1,), "a float index"),
    (uses_recursion, (F1, SCALAR_INT), "recursion"),
    (uses_while_else, (F1,), "while ... else"),
])
def test_unsupported_constructs_are_refused_naming_function_and_line(func, types, what) -> None:
    with pytest.raises(TranslationError) as info:
        CTranslator().function(func, types)
    message = str(info.value)
    assert what in message
    assert func.__name__ in message and "(line " in message


def test_the_line_physics_translates_and_the_unit_is_self_contained(tmp_path: Path) -> None:
    from webtension.sim import physics as ph

    t = CTranslator()
    i2 = ArrayType("i", 2)
    name = t.function(ph.line_rhs_kernel, (SCALAR_FLOAT, F1, F1, i2, F2, i2, F2, i2, F2, F1,
                                           F1, F1, F1))
    text = t.source()
    # every part of the right-hand side and both actuators, from their Python source
    for part in ("web_speed_kernel", "span_kernel", "load_cell_kernel", "roller_kernel",
                 "dancer_kernel", "electro_mechanical_kernel", "electro_hydraulic_kernel"):
        assert f"wt_{part}(" in text
    _compile(t, f"void entry(void) {{ (void){name}; }}\n", tmp_path)


def loop_with_a_splice(x, n_el):
    work = np.empty(6 * n_el)  # noqa: F841 - its source is what is compared
    sp.splice_kernel(x)  # noqa: F821
    for stage in range(4):  # noqa: B007
        ph.web_speed_kernel(xt, ie, pe, isp, g, kk, out, work)  # noqa: F821
        ph.span_kernel(t, xt, ie, pe, isp, psp, g, kk, out, work)  # noqa: F821


def loop_with_unknown_argument(x, n_el):
    work = np.empty(4 * n_el)  # noqa: F841
    for stage in range(4):  # noqa: B007
        ph.span_kernel(xt, v_before, kk)  # noqa: F821


def test_the_c_loop_refuses_a_run_kernel_it_does_not_mirror() -> None:
    from webtension.export.fmu.loop_source import check_loop_mirrored

    check_loop_mirrored()  # the tree as it is: the template mirrors it
    with pytest.raises(TranslationError) as info:
        check_loop_mirrored(loop_with_a_splice)
    message = str(info.value)
    assert "sp.splice_kernel" in message and "runtime.c" in message
    assert "ctrl_step" in message  # and what the fake lost is named as gone


def test_the_stage_calls_and_work_size_are_read_from_run_kernel() -> None:
    from webtension.export.fmu.loop_source import stage_calls, work_size
    from webtension.sim import physics

    calls = stage_calls()
    assert [name for name, _ in calls] == ["web_speed_kernel", "span_kernel",
                                          "load_cell_kernel", "roller_kernel", "dancer_kernel"]
    assert calls[0][1][0] is physics.web_speed_kernel
    assert work_size(7) == physics.N_WORK * 7  # run_kernel: np.empty(ph.N_WORK * n_el)
    assert work_size(7, loop_with_a_splice) == 6 * 7
    # an argument the C loop has no buffer for is refused, naming it
    with pytest.raises(TranslationError, match="v_before"):
        stage_calls(loop_with_unknown_argument)
