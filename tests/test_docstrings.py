"""Meta-test (as python-control does): every public callable documents each of its arguments.

Walks every module of the package; for each public function, and each public class's
``__init__``, the numpydoc ``Parameters`` section must name every argument.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import webtension

SKIP_MODULE_PREFIXES = ("webtension.cli", "webtension.app.static")


def _modules() -> list[str]:
    names = []
    for info in pkgutil.walk_packages(webtension.__path__, "webtension."):
        if info.name.startswith(SKIP_MODULE_PREFIXES) or "._" in info.name:
            continue
        names.append(info.name)
    return sorted(names)


def _documented(doc: str) -> set[str]:
    found: set[str] = set()
    for match in re.finditer(r"^\s*([\w*, ]+?)\s*:(?!:)", doc, flags=re.MULTILINE):
        for name in match.group(1).split(","):
            found.add(name.strip().lstrip("*"))
    return found


def _undocumented(obj: object, doc: str | None) -> list[str]:
    try:
        signature = inspect.signature(obj)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return []
    params = [p for p in signature.parameters.values() if p.name not in ("self", "cls")
              and not p.name.startswith("_")]
    if not params:
        return []
    if not doc:
        return [p.name for p in params]
    documented = _documented(doc)
    return [p.name for p in params if p.name not in documented]


def _public_callables() -> list[tuple[str, object, str | None]]:
    items = []
    for module_name in _modules():
        module = importlib.import_module(module_name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module_name:
                continue
            if inspect.isclass(obj) and getattr(obj, "_is_protocol", False):
                continue  # typing.Protocol: its methods are documented on the implementations
            if inspect.isclass(obj):
                doc = (obj.__doc__ or "") + "\n" + (obj.__init__.__doc__ or "")
                items.append((f"{module_name}.{name}", obj, doc))
            elif hasattr(obj, "py_func"):  # a numba dispatcher: check the Python function
                obj = obj.py_func
            if inspect.isfunction(obj) and not inspect.isclass(obj):
                if obj.__name__.endswith("_step") or obj.__name__.endswith("_kernel"):
                    continue  # compiled kernels: documented by their module's contract
                items.append((f"{module_name}.{name}", obj, obj.__doc__))
    return items


@pytest.mark.parametrize(("qualname", "obj", "doc"), _public_callables(),
                         ids=lambda v: v if isinstance(v, str) and v.startswith("webtension")
                         else "")
def test_every_argument_is_documented(qualname: str, obj: object, doc: str | None) -> None:
    missing = _undocumented(obj, doc)
    assert not missing, f"{qualname}: arguments not in its docstring: {missing}"
