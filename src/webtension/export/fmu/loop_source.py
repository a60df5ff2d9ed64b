"""What the FMU's C loop takes from the source of :func:`webtension.sim.loop.run_kernel`.

The sampled-data loop of the FMU (``templates/runtime.c``) is the one part written by hand:
run_kernel's recording has no place in an FMU. What it can follow automatically it reads
from run_kernel's source:

- :func:`stage_calls`: the kernels run_kernel calls in its Runge-Kutta stage loop, with the
  loop variables it passes (``xt``, ``kk``, ``out``, ``work``, the tables, ``u``, ``t``):
  the C right-hand side calls the translations of the same kernels with the same arguments,
  so a part added to the stages or a parameter added to a part follows;
- :func:`work_size`: the size of the scratch ``work`` per element;
- :func:`check_loop_mirrored`: everything else run_kernel calls or allocates must be what the
  template mirrors (:data:`MIRRORED_LOOP`); the export refuses, naming the change, when not.

Examples
--------
>>> [name for name, _ in stage_calls()][:2]
['web_speed_kernel', 'span_kernel']
"""

from __future__ import annotations

import ast
import inspect
import types
from typing import Any

from webtension._jit import python_function
from webtension.export.fmu.ckinds import TranslationError
from webtension.sim import loop

__all__ = ["MIRRORED_LOOP", "STAGE_ARGUMENTS", "check_loop_mirrored", "loop_fingerprint",
           "stage_calls", "work_size"]

#: The loop variables a stage kernel may take, by name in run_kernel -> their C argument
#: (inside ``wt_stage_rhs(m, t, ts, xt, u, dx, aux)`` of the template: ``t`` the step's
#: time, ``ts`` the stage's, t, t + dt/2, t + dt/2, t + dt) and translator type.
STAGE_ARGUMENTS = {
    "t": ("t", "t"), "ts": ("ts", "t"), "xt": ("WT_ARR1(xt, WT_NX)", "f1"),
    # the stage's state: run_kernel passes x itself at stage 0, the C loop its copy in xt
    "xs": ("WT_ARR1(xt, WT_NX)", "f1"),
    "u": ("WT_ARR1(u, WT_NU)", "f1"),
    "kk": ("WT_ARR1(dx, WT_NX)", "f1"), "out": ("WT_ARR1(aux, WT_NAUX)", "f1"),
    "work": ("WT_ARR1(m->work, WT_NWORK)", "f1"), "g": ("WT_ARR1(m->g, WT_NG)", "f1"),
    "ie": ("WT_IARR2(m->ie, WT_NEL, WT_NIE)", "i2"),
    "pe": ("WT_FARR2(m->pe, WT_NEL, WT_NPE)", "f2"),
    "isp": ("WT_IARR2(m->isp, WT_NSP, WT_NIS)", "i2"),
    "psp": ("WT_FARR2(m->psp, WT_NSP, WT_NPS)", "f2"),
    "ilc": ("WT_IARR2(m->ilc, WT_NLC, WT_NILC)", "i2"),
    "plc": ("WT_FARR2(m->plc, WT_NLC, WT_NPLC)", "f2"),
}

#: What ``templates/runtime.c`` mirrors of run_kernel outside the stage calls: the functions
#: it calls (in source order) and the buffers it allocates (``work``: :func:`work_size`).
MIRRORED_LOOP = (
    # spl.*, sl.*: a splice's roll change, its front's arrivals and the first slip of each
    # roller, not in the template: the export refuses lines with an [[event]] or a slip
    # roller (package.export_fmu), where they never run
    ("fr.stick_channels_kernel", "spl.flying_splice_kernel", "ctrl_step",
     "fr.stick_start_kernel", "spl.arrival_kernel", "sl.slip_events_kernel", "_flush",
     "fr.stick_capture_kernel", "sl.slip_relief_kernel", "_flush"),
    ("kk = np.empty(nx)", "acc_k = np.empty(nx)", "xt = np.empty(nx)",
     "aux = np.empty(n_aux)", "aux_t = np.empty(n_aux)", "v_before = np.empty(2 * n_el)",
     "stick_ch = np.empty(6 * n_el)",
     "events = np.empty(n_sp + n_el)",
     "full = np.empty(4 + nx + n_aux + n_sp + n_el)", "block = np.empty(REC_BLOCK * width)"),
)
_PLAIN_CALLS = ("range", "math.", "np.empty", "np.int64")


def _tree(func: Any) -> ast.FunctionDef:
    node = ast.parse(inspect.getsource(python_function(func)).lstrip()).body[0]
    if not isinstance(node, ast.FunctionDef):
        raise TranslationError(f"{func!r} is not a plain function")
    return node


def _stage_loop(tree: ast.FunctionDef) -> ast.For:
    loops = [n for n in ast.walk(tree) if isinstance(n, ast.For)
             and isinstance(n.target, ast.Name) and n.target.id == "stage"]
    if len(loops) != 1:
        raise TranslationError("webtension.sim.loop.run_kernel has no single "
                               "'for stage in ...' loop for the FMU's C loop to follow")
    return loops[0]


def stage_calls(func: Any = None) -> list[tuple[str, tuple[Any, list[str]]]]:
    """The kernels the stage loop calls, in order: ``(name, (function, argument names))``.

    Parameters
    ----------
    func : callable, optional
        The loop (default :func:`webtension.sim.loop.run_kernel`).

    Returns
    -------
    list

    Raises
    ------
    TranslationError
        When a stage call passes something other than a loop variable of
        :data:`STAGE_ARGUMENTS`, or calls something that is not a module's function.
    """
    func = loop.run_kernel if func is None else func
    scope = python_function(func).__globals__
    out = []
    for node in ast.walk(_stage_loop(_tree(func))):
        if not isinstance(node, ast.Call) or ast.unparse(node.func).startswith(_PLAIN_CALLS):
            continue
        f = node.func
        module = scope.get(f.value.id) if isinstance(f, ast.Attribute) and isinstance(
            f.value, ast.Name) else None
        if not isinstance(f, ast.Attribute) or not isinstance(module, types.ModuleType) \
                or not callable(getattr(module, f.attr, None)):
            raise TranslationError(f"run_kernel's stage loop calls {ast.unparse(f)}, not a "
                                   "module's kernel: the FMU's loop cannot follow it")
        names = []
        for arg in node.args:
            if not isinstance(arg, ast.Name) or arg.id not in STAGE_ARGUMENTS or node.keywords:
                raise TranslationError(f"run_kernel's stage loop passes {ast.unparse(arg)} "
                                       f"to {ast.unparse(f)}: the FMU's loop knows only "
                                       f"{sorted(STAGE_ARGUMENTS)}")
            names.append(arg.id)
        out.append((f.attr, (getattr(module, f.attr), names)))
    return out


def work_size(n_el: int, func: Any = None) -> int:
    """Floats of run_kernel's scratch ``work`` for ``n_el`` elements (``np.empty(k * n_el)``).

    Parameters
    ----------
    n_el : int
        Number of elements.
    func : callable, optional
        The loop (default :func:`webtension.sim.loop.run_kernel`).

    Returns
    -------
    int
    """
    func = loop.run_kernel if func is None else func
    scope = python_function(func).__globals__

    def value(node: ast.expr) -> int:
        if isinstance(node, ast.Constant) and isinstance(node.value, int):
            return node.value
        if isinstance(node, ast.Name) and node.id == "n_el":
            return n_el
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            found = getattr(scope.get(node.value.id), node.attr, None)
            if isinstance(found, int):
                return found
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult | ast.Add):
            a, b = value(node.left), value(node.right)
            return a * b if isinstance(node.op, ast.Mult) else a + b
        raise TranslationError(f"run_kernel sizes work as {ast.unparse(node)}: the FMU's "
                               "loop reads only products and sums of n_el and constants")

    for node in ast.walk(_tree(func)):
        if isinstance(node, ast.Assign) and ast.unparse(node.targets[0]) == "work" \
                and isinstance(node.value, ast.Call) and node.value.args:
            return max(1, value(node.value.args[0]))
    raise TranslationError("run_kernel allocates no work array the FMU's loop can size")


def loop_fingerprint(func: Any) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The calls (in source order) and the allocations of a loop, its stage loop and
    ``work`` aside.

    Parameters
    ----------
    func : callable
        :func:`webtension.sim.loop.run_kernel` (or a function to compare with it).

    Returns
    -------
    calls, allocations : tuple of str
        Called names other than ``range``, ``math.*`` and ``np.empty`` outside the stage
        loop; the ``np.empty`` assignments but ``work``'s.
    """
    tree = _tree(func)
    stages = {id(n) for n in ast.walk(_stage_loop(tree))} if any(
        isinstance(n, ast.For) and isinstance(n.target, ast.Name) and n.target.id == "stage"
        for n in ast.walk(tree)) else set()
    nodes = sorted((n for n in ast.walk(tree) if id(n) not in stages),
                   key=lambda n: (getattr(n, "lineno", 0), getattr(n, "col_offset", 0)))
    calls = tuple(ast.unparse(n.func) for n in nodes if isinstance(n, ast.Call)
                  and not ast.unparse(n.func).startswith(_PLAIN_CALLS))
    allocations = tuple(ast.unparse(n) for n in nodes if isinstance(n, ast.Assign)
                        and isinstance(n.value, ast.Call)
                        and ast.unparse(n.value.func) == "np.empty"
                        and ast.unparse(n.targets[0]) != "work")
    return calls, allocations


def check_loop_mirrored(func: Any = None) -> None:
    """Refuse to export when run_kernel no longer matches what the C loop mirrors.

    Parameters
    ----------
    func : callable, optional
        The loop to check (default :func:`webtension.sim.loop.run_kernel`).

    Raises
    ------
    TranslationError
        Naming what changed.
    """
    found = loop_fingerprint(loop.run_kernel if func is None else func)
    if found != MIRRORED_LOOP:
        new = [c for part, old in zip(found, MIRRORED_LOOP, strict=True) for c in part
               if c not in old]
        gone = [c for part, now in zip(MIRRORED_LOOP, found, strict=True) for c in part
                if c not in now]
        raise TranslationError(
            "webtension.sim.loop.run_kernel changed since the FMU's loop "
            f"(export/fmu/templates/runtime.c) was written: new {new or 'order'}, gone "
            f"{gone or 'none'}; update the template and MIRRORED_LOOP in "
            "webtension.export.fmu.loop_source")
