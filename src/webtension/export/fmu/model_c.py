"""The C model of one line: its tables, the translated physics and controller, the loop.

:func:`model_source` fills ``templates/runtime.c`` (the sampled-data loop of
:func:`webtension.sim.loop.run_kernel`: controller sample, line-speed input, RK4 stages,
divergence checks) with

- the line's tables (:class:`~webtension.sim.physics.LineTables`), operating point and
  wiring (:class:`~webtension.sim.loop.LoopConfig`) as C arrays and macros, every table
  column the loop reads taken from :mod:`webtension.sim.physics`'s own constants;
- the kernels run_kernel's Runge-Kutta stages call (``web_speed_kernel`` ... ``dancer_kernel``
  of :mod:`webtension.sim.physics`, with what they call), read from run_kernel's source
  (:mod:`webtension.export.fmu.loop_source`), and the controller's kernel step, translated
  by :class:`~webtension.export.fmu.ctranslate.CTranslator` from their Python source;
- the table of FMU variables (:mod:`webtension.export.fmu.variables`).
"""

from __future__ import annotations

from importlib import resources
from typing import Any

import numpy as np

from webtension.core import contract
from webtension.export.fmu.ckinds import SCALAR_FLOAT, SCALAR_INT, ArrayType, CType, c_float
from webtension.export.fmu.ctranslate import CTranslator
from webtension.export.fmu.loop_source import (
    STAGE_ARGUMENTS,
    check_loop_mirrored,
    stage_calls,
    work_size,
)
from webtension.export.fmu.variables import FmuVariable
from webtension.sim import friction as fr
from webtension.sim import loop
from webtension.sim import physics as ph
from webtension.sim.line import CompiledLine
from webtension.sim.loop import LoopConfig

__all__ = ["model_source", "template"]

_F1, _F2, _I2 = ArrayType("f", 1), ArrayType("f", 2), ArrayType("i", 2)

def template(name: str) -> str:
    """The text of one file of ``webtension/export/fmu/templates``.

    Parameters
    ----------
    name : str
        File name (``runtime.c``, ``model.h``, ``fmi3.c``, ``fmi2.c``).

    Returns
    -------
    str
    """
    return resources.files("webtension.export.fmu").joinpath("templates", name).read_text(
        encoding="utf-8")


def _array(ctype: str, name: str, values: Any) -> str:
    flat = np.ravel(np.asarray(values))
    if ctype == "double":
        items = [c_float(float(v)) for v in flat]
    else:
        items = [f"{int(v)}LL" for v in flat]
    body = ", ".join(items) if items else "0"
    size = max(1, len(items))
    return f"static const {ctype} {name}[{size}] = {{{body}}};"


def _strings(name: str, values: tuple[str, ...]) -> str:
    items = ", ".join('"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"' for v in values)
    return f"static const char *{name}[] = {{{items or '0'}}};"


def model_source(plant: CompiledLine, cfg: LoopConfig, step: Any, c_state: Any,
                 c_params: Any, variables: list[FmuVariable], token: str) -> str:
    """The C text of the model (``sources/model.c`` of the FMU).

    Parameters
    ----------
    plant : CompiledLine
        The compiled line.
    cfg : LoopConfig
        Wiring and step of the loop (:func:`webtension.sim.engine.loop_config`).
    step : callable or None
        The controller's kernel step to translate, or None: the command is the FMU's input
        of the controlled actuator.
    c_state, c_params : array_like
        The controller's initial state and parameters.
    variables : list of FmuVariable
        The FMU's variables; value reference = position.
    token : str
        Instantiation token (GUID) the FMI functions check.

    Returns
    -------
    str

    Raises
    ------
    TranslationError
        When a kernel uses a construct the translator does not support.
    """
    check_loop_mirrored()
    ie, pe, isp, psp, ilc, plc, g = plant.tables
    nx, nu = plant.n_states, len(plant.u0)
    n_el, n_sp, n_lc = ie.shape[0], isp.shape[0], ilc.shape[0]
    n_aux = 2 * n_sp + 3 * n_el
    cs, cp = np.atleast_1d(np.asarray(c_state, float)), np.atleast_1d(np.asarray(c_params, float))
    sensor_lc = 0
    if cfg.sensor_state >= 0:
        sensor_lc = int(np.flatnonzero(ilc[:, ph.ILC_STATE] == cfg.sensor_state)[0])
    ints = {"WT_NX": nx, "WT_NU": nu, "WT_NAUX": n_aux, "WT_NEL": n_el, "WT_NSP": n_sp,
            "WT_NLC": n_lc, "WT_NCS": len(cs), "WT_NCP": len(cp),
            "WT_NIE": ie.shape[1], "WT_NPE": pe.shape[1], "WT_NIS": isp.shape[1],
            "WT_NPS": psp.shape[1], "WT_NILC": ilc.shape[1], "WT_NPLC": plc.shape[1],
            "WT_NG": g.shape[0], "WT_NSIG": contract.N_SIGNALS, "WT_NVARS": len(variables),
            "WT_CTRL_EVERY": cfg.ctrl_every, "WT_SENSOR": cfg.sensor_state,
            "WT_SENSOR_LC": sensor_lc, "WT_COMMAND": cfg.command_input,
            "WT_POSITION": cfg.position_state, "WT_MASTER": cfg.master,
            "WT_ST_NAN": loop.ST_NAN, "WT_ST_RUNAWAY": loop.ST_RUNAWAY,
            "WT_ST_BAD_COMMAND": loop.ST_BAD_COMMAND, "WT_NWORK": work_size(n_el)}
    for name in ("IE_OMEGA", "IE_DRIVE", "IE_DRIVE_INPUT", "IE_X", "PE_R", "PE_VREF",
                 "PE_XMAX", "PE_XMIN", "PLC_RES", "DRIVE_SPEED", "G_STICK", "IE_STICK_V",
                 "PE_VSTICK", "PE_WSTICK"):
        ints[f"WT_{name}"] = getattr(ph, name)
    for name in ("MEASUREMENT", "REFERENCE", "FEEDFORWARD", "TIME", "ENABLED",
                 "DANCER_POSITION", "LINE_SPEED"):
        ints[f"WT_SIG_{name}"] = getattr(contract, name)
    lines = [f"#define {k} {int(v)}" for k, v in ints.items()]
    for k in ("WT_NX", "WT_NU", "WT_NLC", "WT_NCS", "WT_NCP"):
        lines.append(f"#define {k}_ {max(1, ints[k])}")
    lines += [f"#define WT_DT {c_float(cfg.dt)}",
              f"#define WT_LINE_SPEED {c_float(cfg.line_speed)}",
              f"#define WT_REFERENCE {c_float(cfg.reference)}",
              f"#define WT_MAX_TENSION {c_float(cfg.max_tension)}",
              "const double WT_STEP_SIZE = WT_DT;", f'const char WT_TOKEN[] = "{token}";']
    lines += [_array("double", "WT_X0", plant.x0), _array("double", "WT_U0", plant.u0),
              _array("double", "WT_CS0", cs), _array("double", "WT_CP0", cp),
              _array("int64_t", "WT_IE0", ie), _array("int64_t", "WT_ISP0", isp),
              _array("int64_t", "WT_ILC0", ilc), _array("double", "WT_PE0", pe),
              _array("double", "WT_PSP0", psp), _array("double", "WT_PLC0", plc),
              _array("double", "WT_G0", g),
              _strings("WT_STATE_NAMES", plant.state_names),
              _strings("WT_SPAN_NAMES", plant.span_names)]
    rows = [f"    {{{v.kind}, {v.index}, {v.inverse}, {int(v.variability == 'tunable')}}},"
            f"  /* {vr}: {v.name} */" for vr, v in enumerate(variables)]
    lines += ["static const wt_var WT_VARS[] = {", *rows, "};"]

    translator = CTranslator()
    kinds: dict[str, CType] = {"t": SCALAR_FLOAT, "f1": _F1, "f2": _F2, "i2": _I2}
    calls = []
    for _, (func, names) in stage_calls():
        c_name = translator.function(func, tuple(kinds[STAGE_ARGUMENTS[n][1]] for n in names))
        calls.append(f"    {c_name}({', '.join(STAGE_ARGUMENTS[n][0] for n in names)});")
    stages = ("static void wt_stage_rhs(wt_model *m, double t, double ts, double *xt, "
              "double *u, double *dx, double *aux) {\n    (void)t; (void)ts;\n"
              + "\n".join(calls) + "\n}\n")
    start = translator.function(fr.stick_start_kernel, (_F1, _I2, _F2, SCALAR_INT, SCALAR_INT,
                                                        SCALAR_INT, _F1, _F1, SCALAR_INT))
    capture = translator.function(fr.stick_capture_kernel, (_F1, _I2, _F2, SCALAR_INT,
                                                            SCALAR_INT, SCALAR_INT, _F1))
    args = ("WT_ARR1(m->x, WT_NX), WT_IARR2(m->ie, WT_NEL, WT_NIE), "
            "WT_FARR2(m->pe, WT_NEL, WT_NPE), WT_IE_STICK_V, WT_PE_VSTICK, WT_PE_WSTICK, "
            "WT_ARR1(before, 2 * WT_NEL)")
    stages += (f"static void wt_stick_start(wt_model *m, double *before) {{\n    {start}("
               f"{args}, WT_ARR1(m->work, WT_NWORK), 4 * WT_NEL);\n}}\n"
               f"static void wt_stick_capture(wt_model *m, double *before) {{\n    "
               f"{capture}({args});\n}}\n")
    if step is not None:
        name = translator.function(step, (_F1, _F1, _F1))
        glue = (f"    return {name}(WT_ARR1(cs, WT_NCS), WT_ARR1(m->cp, WT_NCP), "
                "WT_ARR1(sig, WT_NSIG));")
    else:
        glue = ("    (void)sig; cs[0] = 0.0;\n"
                "    return WT_COMMAND >= 0 ? m->in_u[WT_COMMAND >= 0 ? WT_COMMAND : 0] : 0.0;")
    code = (translator.source() + stages + "\nstatic double wt_controller(wt_model *m, double *cs, "
            "double *sig) {\n" + glue + "\n}\n")
    return template("runtime.c").replace("@DATA@", "\n".join(lines)).replace("@CODE@", code)
