"""Translate numba-subset Python kernels into C99, so the FMU runs the simulator's own physics.

The FMU's C is not a second copy of the physics: :class:`CTranslator` reads the source of the
very functions the numba kernels compile (``inspect.getsource``), parses it with :mod:`ast`
and writes one C function per Python function, following calls into the functions they use.
It accepts the subset the kernels are written in:

- scalar ``int``/``float``/``bool`` arithmetic (``+ - * / // % **``, bit operations on
  integers), comparisons (chained too), ``and``/``or``/``not``, conditional expressions;
- ``math`` functions and constants, ``abs``/``min``/``max``/``float``/``int``;
- 1-d and 2-d arrays of float64 or int64 (``a[i]``, ``a[i, j]``, ``a.shape[k]``), passed as
  small C structs, and tuples of arrays (:class:`TupleType`: unpacking, attribute access);
- module constants (read from the function's globals at translation time);
- ``if``/``elif``/``else``, ``for ... in range(...)`` (constant step), ``while``, ``break``,
  ``continue``, ``return``, assignments (also to tuples), augmented assignments.

Anything else (slices, comprehensions, ``try``, ``with``, strings, keyword arguments, a loop
over something that is not ``range``, ...) raises :class:`TranslationError` naming the
function, the line and the construct: a kernel that grows beyond the subset stops the export
instead of producing a wrong model.

Types are inferred per function: a local is ``double`` if any assignment gives it a float,
``int64_t`` otherwise (numba unifies the same way). Every binary operation is parenthesized,
so C evaluates in Python's order, and no fast-math flag is used: the C agrees with the numba
kernel to the last bits where the C library's ``sin``/``cos``/``tanh`` do.

Examples
--------
>>> def scale(x, k):
...     return 2.0 * x[k] + 1
>>> t = CTranslator()
>>> name = t.function(scale, (ArrayType("f", 1), SCALAR_INT))
>>> print(t.source().splitlines()[-3])
    return (double)((2.0 * x.d[k]) + 1LL);
"""

from __future__ import annotations

import ast
import inspect
import textwrap
import types
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NoReturn

from webtension._jit import python_function
from webtension.export.fmu.cexpr import MISSING, statement_lines, typed_expression
from webtension.export.fmu.ckinds import (
    SCALAR_BOOL,
    SCALAR_FLOAT,
    SCALAR_INT,
    ArrayType,
    CType,
    ScalarType,
    TranslationError,
    TupleType,
    UnknownName,
    c_type_name,
    unify,
)

__all__ = ["SCALAR_BOOL", "SCALAR_FLOAT", "SCALAR_INT", "ArrayType", "CTranslator", "CType",
           "TranslationError", "TupleType", "array_header"]


def array_header() -> str:
    """C declarations of the array structs the translated functions take.

    Returns
    -------
    str
    """
    return (
        "#include <math.h>\n#include <stdint.h>\n"
        "typedef struct { double *d; int64_t n0; } wt_f1;\n"
        "typedef struct { int64_t *d; int64_t n0; } wt_i1;\n"
        "typedef struct { double *d; int64_t n0, n1; } wt_f2;\n"
        "typedef struct { int64_t *d; int64_t n0, n1; } wt_i2;\n"
        "static inline int64_t wt_floordiv(int64_t a, int64_t b) {\n"
        "    int64_t q = a / b; return (q * b != a && ((a < 0) != (b < 0))) ? q - 1 : q; }\n"
        "static inline int64_t wt_imod(int64_t a, int64_t b) {\n"
        "    int64_t r = a % b; return (r != 0 && ((r < 0) != (b < 0))) ? r + b : r; }\n"
        "static inline double wt_fmod(double a, double b) {\n"
        "    double r = fmod(a, b); return (r != 0.0 && ((r < 0.0) != (b < 0.0))) ? r + b : r; }\n"
    )


_C_KEYWORDS = {"auto", "case", "char", "const", "default", "do", "double", "enum", "extern",
               "float", "goto", "int", "long", "register", "short", "signed", "sizeof",
               "static", "struct", "switch", "typedef", "union", "unsigned", "void",
               "volatile", "main", "inline", "restrict", "NAN", "INFINITY"}

@dataclass
class _Function:
    """One translated function: its C name, return type and text."""

    c_name: str
    returns: ScalarType | None
    text: str
    prototype: str


class CTranslator:
    """Translates Python functions (and the functions they call) into one C translation unit.

    Parameters
    ----------
    prefix : str
        Prefix of the C function names.

    See Also
    --------
    webtension.export.fmu.model_c : uses it for the line's physics and the controller.

    Examples
    --------
    >>> import math
    >>> def hyp(a, b):
    ...     return math.sqrt(a * a + b * b)
    >>> t = CTranslator()
    >>> t.function(hyp, (SCALAR_FLOAT, SCALAR_FLOAT))
    'wt_hyp'
    """

    def __init__(self, prefix: str = "wt_") -> None:
        self.prefix = prefix
        self.done: dict[tuple[Any, tuple[CType, ...]], _Function] = {}
        self.order: list[_Function] = []
        self.structs: dict[str, TupleType] = {}
        self._names: set[str] = set()

    def function(self, func: Callable[..., Any], arg_types: tuple[CType, ...]) -> str:
        """Translate ``func`` for these argument types; returns its C name.

        Parameters
        ----------
        func : callable
            A Python function (or a numba dispatcher: its ``py_func`` is read).
        arg_types : tuple of CType
            The type of each positional parameter.

        Returns
        -------
        str
            The C function's name.

        Raises
        ------
        TranslationError
            For a construct outside the supported subset.
        """
        return self._translate(python_function(func), tuple(arg_types)).c_name

    def returns(self, c_name: str) -> ScalarType | None:
        """Return type of a translated function (None: void).

        Parameters
        ----------
        c_name : str
            Name returned by :meth:`function`.

        Returns
        -------
        ScalarType or None
        """
        return next(f.returns for f in self.order if f.c_name == c_name)

    def source(self) -> str:
        """The C text: array structs, tuple structs, prototypes, then every function.

        Returns
        -------
        str
        """
        parts = [array_header()]
        for tt in self.structs.values():
            fields = " ".join(f"{c_type_name(t)} {n};" for n, t in tt.fields)
            parts.append(f"typedef struct {{ {fields} }} {tt.name};")
        parts += [f.prototype + ";" for f in self.order]
        parts += [f.text for f in self.order]
        return "\n".join(parts) + "\n"

    # ------------------------------------------------------------------ translation
    def _translate(self, func: Callable[..., Any], arg_types: tuple[CType, ...]) -> _Function:
        key = (func, arg_types)
        if key in self.done:
            return self.done[key]
        if not isinstance(func, types.FunctionType):
            raise TranslationError(f"{func!r} is not a Python function the translator can read")
        for t in arg_types:
            if isinstance(t, TupleType):
                self.structs[t.name] = t
        body = _FunctionBody(self, func, arg_types)
        self.done[key] = body.result
        self.order.append(body.result)
        return body.result

    def _unique(self, base: str) -> str:
        name = self.prefix + base
        k = 2
        while name in self._names:
            name = f"{self.prefix}{base}_{k}"
            k += 1
        self._names.add(name)
        return name


class _FunctionBody:
    """The translation of one function body (type inference, then emission)."""

    def __init__(self, owner: CTranslator, func: types.FunctionType,
                 arg_types: tuple[CType, ...]) -> None:
        self.owner = owner
        self.func = func
        self.where = f"{func.__module__}.{func.__qualname__}"
        lines, self.first_line = inspect.getsourcelines(func)
        tree = ast.parse(textwrap.dedent("".join(lines)))
        node = tree.body[0]
        if not isinstance(node, ast.FunctionDef):
            raise TranslationError(f"{self.where}: not a plain function definition")
        self.node = node
        a = node.args
        if a.vararg or a.kwarg or a.kwonlyargs or a.defaults or a.posonlyargs:
            self.fail(node, "default, keyword-only or variadic parameters")
        params = [p.arg for p in a.args]
        if len(params) != len(arg_types):
            raise TranslationError(f"{self.where}: {len(params)} parameters, "
                                   f"{len(arg_types)} argument types given")
        self.env: dict[str, CType] = dict(zip(params, arg_types, strict=True))
        self.params = params
        self.tmp = 0
        self._infer()
        ret = self._return_type()
        c_name = owner._unique(func.__name__)
        self.result = _Function(c_name, ret, "", "")  # visible to recursive lookups
        args = ", ".join(f"{c_type_name(t)} {self.cname(p)}" for p, t in
                         zip(params, arg_types, strict=True)) or "void"
        proto = f"static {'void' if ret is None else c_type_name(ret)} {c_name}({args})"
        decls = [f"    {c_type_name(t)} {self.cname(n)}"
                 + (" = 0;" if isinstance(t, ScalarType) else ";")
                 for n, t in self.env.items() if n not in params]
        body = self.block(self._statements(), 1)
        self.result.text = proto + " {\n" + "\n".join(decls + body) + "\n}\n"
        self.result.prototype = proto

    # ------------------------------------------------------------------ helpers
    def fail(self, node: ast.AST, what: str) -> NoReturn:
        line = self.first_line + getattr(node, "lineno", 1) - 1
        raise TranslationError(f"{self.where} (line {line}): {what} is not supported by the "
                               "C translator (see webtension.export.fmu.ctranslate)")

    def cname(self, name: str) -> str:
        return name + "_" if name in _C_KEYWORDS or name.startswith("wt_") else name

    def _statements(self) -> list[ast.stmt]:
        body = list(self.node.body)
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                and isinstance(body[0].value.value, str):
            body = body[1:]  # the docstring
        return body

    def global_value(self, node: ast.AST) -> Any:
        """The value a Name or dotted Attribute refers to in the function's globals."""
        if isinstance(node, ast.Name):
            if node.id in self.func.__globals__:
                return self.func.__globals__[node.id]
            builtins = self.func.__globals__.get("__builtins__", {})
            if isinstance(builtins, dict) and node.id in builtins:
                return builtins[node.id]
            return getattr(builtins, node.id, MISSING)
        if isinstance(node, ast.Attribute):
            base = self.global_value(node.value)
            if isinstance(base, types.ModuleType):
                return getattr(base, node.attr, MISSING)
        return MISSING

    # ------------------------------------------------------------------ inference
    def _infer(self) -> None:
        for _ in range(20):
            before = dict(self.env)
            for stmt in ast.walk(ast.Module(body=self._statements(), type_ignores=[])):
                self._infer_stmt(stmt)
            if before == self.env:
                return
        self.fail(self.node, "a type that does not settle")

    def _assign(self, name: str, t: CType | None) -> None:
        if t is None:
            return
        old = self.env.get(name)
        if old is None:
            self.env[name] = t
        elif isinstance(old, ScalarType) and isinstance(t, ScalarType):
            self.env[name] = unify(old, t)
        elif old != t:
            raise TranslationError(f"{self.where}: {name} changes type ({old} and {t})")

    def _try_type(self, node: ast.expr) -> CType | None:
        try:
            return self.type_of(node)
        except UnknownName:
            return None

    def _infer_stmt(self, stmt: ast.AST) -> None:
        if isinstance(stmt, ast.Assign | ast.AnnAssign):
            targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target]
            if stmt.value is None:
                return
            for target in targets:
                if isinstance(target, ast.Name):
                    self._assign(target.id, self._try_type(stmt.value))
                elif isinstance(target, ast.Tuple):
                    for name, t in self._unpacked(target, stmt.value):
                        self._assign(name, t)
        elif isinstance(stmt, ast.AugAssign) and isinstance(stmt.target, ast.Name):
            t = self._try_type(ast.BinOp(stmt.target, stmt.op, stmt.value))
            self._assign(stmt.target.id, t)
        elif isinstance(stmt, ast.For) and isinstance(stmt.target, ast.Name):
            self._assign(stmt.target.id, SCALAR_INT)

    def _unpacked(self, target: ast.Tuple, value: ast.expr) -> list[tuple[str, CType | None]]:
        names = []
        for elt in target.elts:
            if not isinstance(elt, ast.Name):
                self.fail(target, "unpacking into something other than names")
            names.append(elt.id)
        if isinstance(value, ast.Tuple):
            if len(value.elts) != len(names):
                self.fail(target, "unpacking a tuple of another length")
            return [(n, self._try_type(v)) for n, v in zip(names, value.elts, strict=True)]
        t = self._try_type(value)
        if t is None:
            return [(n, None) for n in names]
        if not isinstance(t, TupleType) or len(t.fields) != len(names):
            self.fail(target, "unpacking a value that is not a tuple of arrays of that length")
        return [(n, ft) for n, (_, ft) in zip(names, t.fields, strict=True)]  # type: ignore

    def _return_type(self) -> ScalarType | None:
        found: ScalarType | None = None
        for node in ast.walk(self.node):
            if isinstance(node, ast.Return) and node.value is not None:
                t = self.type_of(node.value)
                if not isinstance(t, ScalarType):
                    self.fail(node, "returning an array")
                found = t if found is None else unify(found, t)
        return found

    def type_of(self, node: ast.expr) -> CType:
        """The type of an expression (raises UnknownName for a name not yet typed)."""
        return typed_expression(self, node)[0]

    # ------------------------------------------------------------------ emission
    def block(self, stmts: list[ast.stmt], depth: int) -> list[str]:
        out: list[str] = []
        for stmt in stmts:
            out += statement_lines(self, stmt, depth)
        return out

    def call_function(self, func: Any, node: ast.Call, arg_types: tuple[CType, ...]
                      ) -> _Function:
        target = python_function(func)
        if not isinstance(target, types.FunctionType):
            self.fail(node, f"calling {getattr(func, '__name__', func)!r}")
        if target is self.func:
            self.fail(node, "recursion")
        return self.owner._translate(target, arg_types)


