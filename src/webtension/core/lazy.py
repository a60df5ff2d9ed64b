"""Names of a package loaded on first use (PEP 562), with one rule that keeps them loadable.

``webtension``, ``webtension.model``, ``webtension.control`` and ``webtension.sim`` import their
public names only when they are first looked up, so ``webtension --help`` or a command that only
needs the engine does not load python-control, scipy.signal or every controller. Each package
keeps its own plain import statements (one function from a submodule's name to the module, which
readers, IDEs, mypy and ``tests/test_architecture.py`` follow); :func:`attach` supplies the rest.

The rule: **no lazy name is also the name of one of the package's submodules.** ``from
webtension.sim import linearize`` once looked the attribute up on the package first, found
nothing, called the package's ``__getattr__``, whose loader ran ``from webtension.sim import
linearize`` for the submodule of the same name: a ``RecursionError`` on the first line of the
linearization guide. :func:`attach` refuses such a table when the package is imported.
"""

from __future__ import annotations

from types import ModuleType

# Only for annotations, and not imported at run time: ``import webtension`` runs before the
# console script's signal guard (see webtension/__init__.py).
TYPE_CHECKING = False
if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Callable, Mapping, MutableMapping
    from typing import Any


def attach(namespace: MutableMapping[str, Any], table: Mapping[str, str],
           load: Callable[[str], ModuleType]) -> tuple[Callable[[str], Any],
                                                       Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of a package whose names load on first use.

    Parameters
    ----------
    namespace : dict
        The package's ``globals()``: a loaded name is stored there, so later look-ups do not
        reach ``__getattr__``; ``__all__`` is read from it for ``dir()``.
    table : mapping of str to str
        Public name -> the submodule that defines it (its name inside the package).
    load : callable
        Submodule name -> the imported module, written with plain import statements.

    Returns
    -------
    getattr : callable
        The package's ``__getattr__``.
    dir : callable
        The package's ``__dir__``.

    Raises
    ------
    ImportError
        When a public name is also one of the table's submodule names.

    Examples
    --------
    >>> import math
    >>> ns = {"__name__": "demo", "__all__": ["sqrt"]}
    >>> getattr_, dir_ = attach(ns, {"sqrt": "math"}, lambda name: math)
    >>> getattr_("sqrt")(4.0), "sqrt" in ns
    (2.0, True)
    """
    package = str(namespace["__name__"])
    clash = sorted(set(table) & set(table.values()))
    if clash:
        raise ImportError(f"{package}: lazy names {clash} are also names of its submodules; "
                          "from-imports would recurse (rename the submodule)")

    def __getattr__(name: str) -> Any:  # noqa: N807 - the module hook's own name
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(load(module), name)
        namespace[name] = value  # later look-ups skip this function
        return value

    def __dir__() -> list[str]:  # noqa: N807
        return sorted(set(namespace) | set(namespace.get("__all__", ())))

    return __getattr__, __dir__
