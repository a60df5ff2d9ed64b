"""From an export name and ``KEY=VALUE`` options to a controller object and its block."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from webtension.errors import ParameterError
from webtension.export.plc._model import FunctionBlock

__all__ = ["PLC_BLOCKS", "SAFEGUARD_KEYS", "BlockSpec", "block_for", "make_exported"]

#: Flat option names of :class:`webtension.control.robust.Safeguards` accepted as ``--param``.
SAFEGUARD_KEYS = ("output_min", "output_max", "rate_limit", "stale_samples", "stale_tolerance",
                  "divergence_window", "divergence_ratio", "divergence_windows",
                  "divergence_floor", "error_limit")


@dataclass(frozen=True)
class BlockSpec:
    """What one export name builds.

    Parameters
    ----------
    name : str
        Export name (``--controller``).
    load : callable
        Returns the class built from the options (imported on first use).
    law : str
        One line saying what the block computes.
    safeguards : bool
        The class takes ``safeguards=Safeguards(...)`` (else only ``output_min/max`` for the PI).
    """

    name: str
    load: Callable[[], type]
    law: str
    safeguards: bool


def _registered(name: str) -> Callable[[], type]:
    """The loader of a law through the controllers' registry (no class named here)."""
    def load() -> type:
        from webtension.control.registry import plc_law_class

        return plc_law_class(name)
    return load


def _taper() -> type:
    from webtension.control.taper import TaperSpec
    return TaperSpec


def _diameter() -> type:
    from webtension.control.diameter import DiameterOptions
    return DiameterOptions


_SPECS = (
    BlockSpec("pi", _registered("pi"),
              "the paper's PI, eq. (24), limits and conditional integration", False),
    BlockSpec("pi-industrial", _registered("pi-industrial"),
              "velocity-form PI with output and rate limits", True),
    BlockSpec("imc", _registered("imc"),
              "the paper's IMC at a fixed frequency, eqs. (26)-(27)", True),
    BlockSpec("harmonic-imc", _registered("harmonic-imc"),
              "IMC whose internal models follow the line speed", True),
    BlockSpec("repetitive", _registered("repetitive"),
              "plug-in repetitive controller on a velocity-form PI base", True),
    BlockSpec("dancer-trim", _registered("dancer-trim"),
              "dancer-position PID trim of a driven roller's speed", True),
    BlockSpec("load-cell-pi", _registered("load-cell-pi"),
              "load-cell tension PI trimming a driven roller's speed", True),
    BlockSpec("taper", _taper,
              "taper tension set point from the roll diameter", False),
    BlockSpec("diameter", _diameter,
              "roll diameter from v/omega, rate limited and monotone", False),
)

#: Export names of the blocks ``webtension export plc`` writes, in a stable order.
PLC_BLOCKS: dict[str, BlockSpec] = {s.name: s for s in _SPECS}


def _spec(name: str) -> BlockSpec:
    """The block of an export name, or of a controller registered since (a plug-in): the
    block its class declares (``Capabilities.plc_block``) renders it."""
    from webtension.control.registry import capabilities, controller_names

    if isinstance(name, str) and name in PLC_BLOCKS:
        return PLC_BLOCKS[name]
    if not (isinstance(name, str) and name in controller_names()):
        raise ParameterError("--controller", name, "one of " + ", ".join(PLC_BLOCKS))
    block = capabilities(name).plc_block
    if block not in PLC_BLOCKS:
        raise ParameterError("--controller", name, "a controller whose declared PLC block is "
                             f"one export plc generates ({', '.join(PLC_BLOCKS)}); {name} "
                             f"declares {block!r}")
    return replace(PLC_BLOCKS[block], load=_registered(name))


def _int_option(key: str, value: Any) -> int:
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ParameterError(key, value, "an integer") from None
    if not (isinstance(value, int | float) and math.isfinite(value) and value == int(value)):
        raise ParameterError(key, value, "an integer")
    return int(value)


def _bool_option(key: str, value: Any) -> bool:
    text = str(value).strip().lower()
    if text in ("1", "1.0", "true", "yes", "on"):
        return True
    if text in ("0", "0.0", "false", "no", "off"):
        return False
    raise ParameterError(key, value, "true or false")


def _list_option(key: str, value: Any, integer: bool) -> tuple[Any, ...]:
    items = str(value).replace(";", ",").split(",") if isinstance(value, str) else [value]
    try:
        numbers = [float(x) for x in items if str(x).strip()]
    except ValueError:
        raise ParameterError(key, value, "numbers separated by commas, e.g. 1,2") from None
    if not numbers:
        raise ParameterError(key, value, "at least one number")
    if integer:
        return tuple(_int_option(key, x) for x in numbers)
    return tuple(numbers)


def _profile_option(value: Any) -> tuple[tuple[float, float], ...]:
    points = []
    for item in str(value).split(","):
        d, sep, t = item.partition(":")
        try:
            points.append((float(d), float(t)))
        except ValueError:
            raise ParameterError("profile", value, "DIAMETER:TENSION pairs separated by "
                                 "commas, e.g. 0.1:50,0.3:40 (m:N)") from None
        if not sep:
            raise ParameterError("profile", value, "DIAMETER:TENSION pairs, e.g. 0.1:50,0.3:40")
    return tuple(points)


_INT_KEYS = {"stale_samples", "divergence_windows", "direction", "period_samples", "lead"}
_LIST_KEYS = {"harmonics": True, "gains": False, "table_freq": False, "table_phase": False,
              "table_gain": False}
_BOOL_KEYS = {"speed_proportional", "winding"}


def make_exported(name: str, options: dict[str, Any], *,
                  sample_period: float | None = None) -> Any:
    """Build the object behind export ``name`` from flat ``options`` (``--param`` values).

    Parameters
    ----------
    name : str
        One of :data:`PLC_BLOCKS`.
    options : dict
        Constructor options of the class; for the loop controllers also the flat safeguard
        keys :data:`SAFEGUARD_KEYS` (``output_min``, ``rate_limit``...).
    sample_period : float, optional
        T_s, s (``sample_period`` of the controllers, the sample period of the diameter
        calculation); an explicit ``sample_period`` option wins.
    """
    from webtension.control.robust import Safeguards

    spec = _spec(name)
    opts = dict(options)
    for key in list(opts):
        if key in _INT_KEYS:
            opts[key] = _int_option(key, opts[key])
        elif key in _BOOL_KEYS:
            opts[key] = _bool_option(key, opts[key])
        elif key in _LIST_KEYS and spec.name == "harmonic-imc":
            opts[key] = _list_option(key, opts[key], _LIST_KEYS[key])
        elif key in ("q_taps", "learning_b", "learning_a") and spec.name == "repetitive":
            opts[key] = _list_option(key, opts[key], False)
        elif key == "profile" and spec.name == "taper":
            opts[key] = _profile_option(opts[key])
    if spec.name == "repetitive" and ("learning_b" in opts or "learning_a" in opts):
        opts["learning_filter"] = (opts.pop("learning_b", (1.0,)), opts.pop("learning_a", (1.0,)))
    low = opts.pop("output_min", -math.inf)
    high = opts.pop("output_max", math.inf)
    for key, value in (("output_min", low), ("output_max", high)):
        if not isinstance(value, int | float):
            raise ParameterError(key, value, "a number")
    guard = {k: opts.pop(k) for k in SAFEGUARD_KEYS[2:] if k in opts}
    cls = spec.load()
    if name in ("taper", "diameter"):
        if guard or (low, high) != (-math.inf, math.inf):
            raise ParameterError("--param", sorted(guard), f"options of {name} (it has no "
                                 "controller safeguards)")
        dt = opts.pop("sample_period", sample_period)
        initial = opts.pop("initial", None)
        obj = _construct(cls, name, opts)
        return _RollCalc(name, obj, dt, initial)
    if sample_period is not None:
        opts.setdefault("sample_period", sample_period)
    if spec.safeguards:
        opts["safeguards"] = Safeguards(output_limits=(float(low), float(high)), **guard)
    else:
        if guard:
            raise ParameterError("--param", sorted(guard), f"options of {name} (only "
                                 "output_min and output_max limit it)")
        opts["output_limits"] = (float(low), float(high))
    return _construct(cls, name, opts)


def _construct(cls: Any, name: str, opts: dict[str, Any]) -> Any:
    try:
        return cls(**opts)
    except TypeError as exc:
        raise ParameterError("--param", sorted(opts), f"parameters of {name} ({exc})") from None


@dataclass(frozen=True)
class _RollCalc:
    """A taper or diameter calculation with its sample period and initial value."""

    name: str
    spec: Any
    sample_period: float | None
    initial: Any


def block_for(obj: Any) -> FunctionBlock:
    """The function block (LREAL) for an object built by :func:`make_exported`.

    Every block has a ``Reset`` input and checks its retunable inputs every scan
    (``webtension.export.plc._hmi``).

    Parameters
    ----------
    obj : Any
        A controller of ``webtension.control`` or a taper/diameter calculation.
    """
    from webtension.export.plc._hmi import with_checked_inputs, with_reset

    return with_checked_inputs(with_reset(_law_block(obj)))


def _law_block(obj: Any) -> FunctionBlock:
    """The block of the law itself (without the HMI safeguards)."""
    from webtension.control.registry import class_capabilities

    if not isinstance(obj, _RollCalc):
        # The block the object's class declares, not the class, picks the generator.
        block = class_capabilities(type(obj)).plc_block
        generator = _GENERATORS.get(block or "")
        if generator is not None:
            return generator(obj)
    if isinstance(obj, _RollCalc):
        from webtension.export.plc import _roll

        if obj.name == "taper":
            return _roll.taper_block(obj.spec)
        return _roll.diameter_block(obj.spec, obj.sample_period, obj.initial)
    # The block the object's class declares, not its class, picks the generator.
    generator = _GENERATORS.get(class_capabilities(type(obj)).plc_block or "")
    if generator is not None:
        return generator(obj)
    raise ParameterError("controller", type(obj).__name__,
                         "one of the exported controllers: " + ", ".join(PLC_BLOCKS))


def _pi_block(obj: Any) -> FunctionBlock:
    from webtension.export.plc._loops import paper_pi_block

    return paper_pi_block(obj)


def _industrial_pi_block(obj: Any) -> FunctionBlock:
    from webtension.export.plc._loops import industrial_pi_block

    return industrial_pi_block(obj)


def _imc_block(obj: Any) -> FunctionBlock:
    from webtension.export.plc._loops import imc_block

    return imc_block(obj)


def _trim_block(obj: Any) -> FunctionBlock:
    from webtension.export.plc._loops import trim_block

    return trim_block(obj)


def _harmonic_block(obj: Any) -> FunctionBlock:
    from webtension.export.plc._harmonic import harmonic_imc_block

    return harmonic_imc_block(obj)


def _repetitive_block(obj: Any) -> FunctionBlock:
    from webtension.export.plc._repetitive import repetitive_block

    return repetitive_block(obj)


#: Declared PLC block (``Capabilities.plc_block``) -> its generator (imported on first use).
_GENERATORS: dict[str, Callable[[Any], FunctionBlock]] = {
    "pi": _pi_block, "pi-industrial": _industrial_pi_block, "imc": _imc_block,
    "harmonic-imc": _harmonic_block, "repetitive": _repetitive_block,
    "dancer-trim": _trim_block, "load-cell-pi": _trim_block,
}
