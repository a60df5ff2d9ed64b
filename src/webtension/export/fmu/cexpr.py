"""Expressions and statements of the C translator: their types and their C text.

The functions take the translation of one function body (``body``: its typed names
``body.env``, its globals, ``body.fail`` to refuse a construct, ``body.call_function`` to
translate a callee) and one :mod:`ast` node. See :mod:`webtension.export.fmu.ctranslate` for the
supported subset.

Examples
--------
>>> import ast
>>> from webtension.export.fmu.ctranslate import CTranslator
>>> def f(a, b):
...     return a // b if a > 0 else -a % b
>>> t = CTranslator()
>>> _ = t.function(f, (SCALAR_INT, SCALAR_INT))
>>> "wt_floordiv(a, b)" in t.source() and "wt_imod((-a), b)" in t.source()
True
"""

from __future__ import annotations

import ast
import math
from typing import Any

import numpy as np

from webtension.export.fmu.ckinds import (
    SCALAR_BOOL,
    SCALAR_FLOAT,
    SCALAR_INT,
    ArrayType,
    CType,
    ScalarType,
    TupleType,
    UnknownName,
    c_float,
    c_type_name,
    unify,
)

__all__ = ["MISSING", "statement_lines", "typed_expression"]

#: What a name that is not in the function's globals resolves to.
MISSING = object()
_MATH_FLOAT = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
               "exp", "expm1", "log", "log1p", "log10", "log2", "sqrt", "hypot", "fabs",
               "floor", "ceil", "trunc", "copysign", "fmod", "pow"}
_MATH_BOOL = {"isnan", "isfinite", "isinf"}
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.BitOr: "|", ast.BitAnd: "&",
           ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>"}
_CMPOPS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==",
           ast.NotEq: "!="}
_MATH_CONSTANTS = {"pi": math.pi, "e": math.e, "tau": math.tau, "inf": math.inf,
                   "nan": math.nan}
_NP_CONSTANTS = {"pi": math.pi, "e": math.e, "inf": math.inf, "nan": math.nan}


def _constant(value: Any) -> tuple[CType, str] | None:
    """A Python constant as (type, C text), or None when it is not a number."""
    if isinstance(value, bool | np.bool_):
        return SCALAR_BOOL, "1" if value else "0"
    if isinstance(value, int | np.integer):
        return SCALAR_INT, f"{int(value)}LL" if value >= 0 else f"({int(value)}LL)"
    if isinstance(value, float | np.floating):
        return SCALAR_FLOAT, c_float(float(value))
    return None


def _math_module(value: Any) -> str | None:
    if value is math:
        return "math"
    if value is np:
        return "np"
    return None


def _resolved(body: Any, node: ast.expr) -> tuple[CType, str] | None:
    """A global constant (``IE_OMEGA``, ``ph.PE_R``, ``math.pi``) as (type, C text)."""
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
            and node.value.id not in body.env:
        module = _math_module(body.global_value(node.value))
        if module is not None:
            table = _MATH_CONSTANTS if module == "math" else _NP_CONSTANTS
            if node.attr in table:
                return _constant(table[node.attr])
    if isinstance(node, ast.Name) and node.id in body.env:
        return None
    value = body.global_value(node)
    return None if value is MISSING else _constant(value)


def typed_expression(body: Any, node: ast.expr) -> tuple[CType, str]:
    """The type and the C text (fully parenthesized) of expression ``node`` in ``body``.

    Parameters
    ----------
    body : object
        The translation of the function the expression is in.
    node : ast.expr
        The expression.

    Returns
    -------
    type : CType
    text : str

    Raises
    ------
    UnknownName
        For a local name whose type is not inferred yet.
    """
    return _typed(body, node)


def _expression(body: Any, node: ast.expr) -> str:
    return _typed(body, node)[1]


def _scalar(body: Any, node: ast.expr) -> tuple[ScalarType, str]:
    t, text = _typed(body, node)
    if not isinstance(t, ScalarType):
        body.fail(node, "an array used as a number")
    return t, text  # type: ignore[return-value]


def _typed(body: Any, node: ast.expr) -> tuple[CType, str]:
    if isinstance(node, ast.Constant):
        found = _constant(node.value)
        if found is None:
            body.fail(node, f"the constant {node.value!r}")
        return found  # type: ignore[return-value]
    if isinstance(node, ast.Name):
        if node.id in body.env:
            return body.env[node.id], body.cname(node.id)
        found = _resolved(body, node)
        if found is None:
            if node.id in _assigned_names(body):
                raise UnknownName(node.id)
            body.fail(node, f"the name {node.id!r} (not a local, a parameter or a numeric "
                            "module constant)")
        return found  # type: ignore[return-value]
    if isinstance(node, ast.Attribute):
        return _attribute(body, node)
    if isinstance(node, ast.BinOp):
        return _binop(body, node)
    if isinstance(node, ast.UnaryOp):
        t, text = _scalar(body, node.operand)
        if isinstance(node.op, ast.Not):
            return SCALAR_BOOL, f"(!{text})"
        if isinstance(node.op, ast.Invert):
            if t.kind == "f":
                body.fail(node, "~ on a float")
            return SCALAR_INT, f"(~{text})"
        sign = "-" if isinstance(node.op, ast.USub) else "+"
        return (SCALAR_INT if t.kind == "b" else t), f"({sign}{text})"
    if isinstance(node, ast.BoolOp):
        op = " && " if isinstance(node.op, ast.And) else " || "
        return SCALAR_BOOL, "(" + op.join(_scalar(body, v)[1] for v in node.values) + ")"
    if isinstance(node, ast.Compare):
        parts = []
        left = _scalar(body, node.left)[1]
        for cmp, comparator in zip(node.ops, node.comparators, strict=True):
            if type(cmp) not in _CMPOPS:
                body.fail(node, f"the comparison {type(cmp).__name__}")
            right = _scalar(body, comparator)[1]
            parts.append(f"({left} {_CMPOPS[type(cmp)]} {right})")
            left = right
        return SCALAR_BOOL, parts[0] if len(parts) == 1 else "(" + " && ".join(parts) + ")"
    if isinstance(node, ast.IfExp):
        test = _scalar(body, node.test)[1]
        ta, a = _scalar(body, node.body)
        tb, b = _scalar(body, node.orelse)
        return unify(ta, tb), f"({test} ? {a} : {b})"
    if isinstance(node, ast.Subscript):
        return _subscript(body, node)
    if isinstance(node, ast.Call):
        return _call(body, node)
    body.fail(node, f"the expression {type(node).__name__}")
    raise AssertionError  # pragma: no cover


def _assigned_names(body: Any) -> set[str]:
    names = set()
    for node in ast.walk(body.node):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
    return names


def _attribute(body: Any, node: ast.Attribute) -> tuple[CType, str]:
    if isinstance(node.value, ast.Name) and node.value.id in body.env:
        t = body.env[node.value.id]
        if isinstance(t, TupleType):
            for name, ft in t.fields:
                if name == node.attr:
                    return ft, f"{body.cname(node.value.id)}.{name}"
        body.fail(node, f"the attribute {node.attr!r} of {node.value.id!r}")
    found = _resolved(body, node)
    if found is None:
        body.fail(node, f"the attribute {ast.unparse(node)!r} (not a numeric constant)")
    return found  # type: ignore[return-value]


def _binop(body: Any, node: ast.BinOp) -> tuple[CType, str]:
    ta, a = _scalar(body, node.left)
    tb, b = _scalar(body, node.right)
    both_int = ta.kind != "f" and tb.kind != "f"
    if isinstance(node.op, ast.Div):
        return SCALAR_FLOAT, f"((double){a} / (double){b})"
    if isinstance(node.op, ast.FloorDiv):
        return (SCALAR_INT, f"wt_floordiv({a}, {b})") if both_int else (
            SCALAR_FLOAT, f"floor((double){a} / (double){b})")
    if isinstance(node.op, ast.Mod):
        return (SCALAR_INT, f"wt_imod({a}, {b})") if both_int else (
            SCALAR_FLOAT, f"wt_fmod((double){a}, (double){b})")
    if isinstance(node.op, ast.Pow):
        if both_int:
            body.fail(node, "an integer power (write a float exponent)")
        return SCALAR_FLOAT, f"pow((double){a}, (double){b})"
    if type(node.op) not in _BINOPS:
        body.fail(node, f"the operator {type(node.op).__name__}")
    op = _BINOPS[type(node.op)]
    if op in "|&^<<>>" and not both_int:
        body.fail(node, f"the bit operation {op} on a float")
    t = unify(ta, tb)
    return (SCALAR_INT if t.kind == "b" else t), f"({a} {op} {b})"


def _subscript(body: Any, node: ast.Subscript) -> tuple[CType, str]:
    value = node.value
    if isinstance(value, ast.Attribute) and value.attr == "shape":
        t = _typed(body, value.value)[0]
        k = node.slice
        if not isinstance(t, ArrayType) or not (isinstance(k, ast.Constant)
                                                and k.value in range(t.ndim)):
            body.fail(node, "a shape entry other than a constant axis of an array")
        return SCALAR_INT, f"{_typed(body, value.value)[1]}.n{k.value}"  # type: ignore
    t, base = _typed(body, value)
    if not isinstance(t, ArrayType):
        body.fail(node, "indexing something that is not an array")
    index = node.slice
    items = index.elts if isinstance(index, ast.Tuple) else [index]
    if any(isinstance(i, ast.Slice) for i in items):
        body.fail(node, "a slice")
    if len(items) != t.ndim:  # type: ignore[union-attr]
        body.fail(node, f"{len(items)} indices into a {t.ndim}-d array")  # type: ignore
    idx = []
    for item in items:
        ti, text = _scalar(body, item)
        if ti.kind == "f":
            body.fail(node, "a float index")
        idx.append(text)
    elem = SCALAR_FLOAT if t.elem == "f" else SCALAR_INT  # type: ignore[union-attr]
    if len(idx) == 1:
        return elem, f"{base}.d[{idx[0]}]"
    return elem, f"{base}.d[({idx[0]}) * {base}.n1 + ({idx[1]})]"


def _call(body: Any, node: ast.Call) -> tuple[CType, str]:
    if node.keywords:
        body.fail(node, "keyword arguments")
    func = node.func
    args = [_typed(body, a) for a in node.args]
    texts = [a[1] for a in args]
    if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) \
            and func.value.id not in body.env:
        module = _math_module(body.global_value(func.value))
        if module == "math" and func.attr in _MATH_BOOL:
            return SCALAR_BOOL, f"{func.attr}({texts[0]})"
        if module == "math" and func.attr in _MATH_FLOAT:
            return SCALAR_FLOAT, f"{func.attr}(" + ", ".join(f"(double){a}" for a in texts) + ")"
        if module == "np" and func.attr in ("int64", "float64") and len(texts) == 1:
            kind = SCALAR_INT if func.attr == "int64" else SCALAR_FLOAT
            return kind, f"(({c_type_name(kind)}){texts[0]})"
    if isinstance(func, ast.Name) and func.id not in body.env:
        builtin = _builtin(body, node, func.id, args)
        if builtin is not None:
            return builtin
    target = body.global_value(func)
    if target is MISSING or not callable(target):
        body.fail(node, f"calling {ast.unparse(func)!r}")
    callee = body.call_function(target, node, tuple(a[0] for a in args))
    if callee.returns is None:
        return SCALAR_INT, f"({callee.c_name}({', '.join(texts)}), 0)"
    return callee.returns, f"{callee.c_name}({', '.join(texts)})"


def _builtin(body: Any, node: ast.Call, name: str, args: list[tuple[CType, str]]
             ) -> tuple[CType, str] | None:
    value = body.global_value(ast.Name(name, ast.Load()))
    if value is not {"abs": abs, "min": min, "max": max, "float": float, "int": int,
                     "bool": bool}.get(name):
        return None
    kinds = [a[0] for a in args]
    if not all(isinstance(k, ScalarType) for k in kinds):
        body.fail(node, f"{name}() of an array")
    texts = [a[1] for a in args]
    if name in ("float", "int", "bool") and len(args) == 1:
        kind = {"float": SCALAR_FLOAT, "int": SCALAR_INT, "bool": SCALAR_BOOL}[name]
        return kind, f"(({c_type_name(kind)}){texts[0]})" if name != "bool" else \
            f"({texts[0]} != 0)"
    if name == "abs" and len(args) == 1:
        k = kinds[0]
        return (k, f"fabs({texts[0]})") if k.kind == "f" else (  # type: ignore[union-attr]
            SCALAR_INT, f"llabs({texts[0]})")
    if name in ("min", "max") and len(args) == 2:
        t = unify(kinds[0], kinds[1])  # type: ignore[arg-type]
        a, b = texts
        # Python's rule: min(a, b) is b only when b < a (NaN and ties as Python has them)
        op = "<" if name == "min" else ">"
        return t, f"(({b} {op} {a}) ? {b} : {a})"
    body.fail(node, f"{name}() with {len(args)} arguments")
    return None


# ---------------------------------------------------------------------- statements
def statement_lines(body: Any, stmt: ast.stmt, depth: int) -> list[str]:
    """The C lines of one statement, indented ``depth`` levels.

    Parameters
    ----------
    body : object
        The translation of the function the statement is in.
    stmt : ast.stmt
        The statement.
    depth : int
        Indentation level.

    Returns
    -------
    list of str
    """
    pad = "    " * depth
    if isinstance(stmt, ast.Assign | ast.AnnAssign):
        if stmt.value is None:
            return []
        targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target]
        out: list[str] = []
        for target in targets:
            out += _assign(body, target, stmt.value, pad)
        return out
    if isinstance(stmt, ast.AugAssign):
        value = ast.BinOp(left=_load(stmt.target), op=stmt.op, right=stmt.value)
        ast.copy_location(value, stmt)
        return _assign(body, stmt.target, value, pad)
    if isinstance(stmt, ast.If):
        return _if(body, stmt, depth)
    if isinstance(stmt, ast.For):
        return _for(body, stmt, depth)
    if isinstance(stmt, ast.While):
        if stmt.orelse:
            body.fail(stmt, "while ... else")
        return ([f"{pad}while ({_scalar(body, stmt.test)[1]}) {{"]
                + body.block(stmt.body, depth + 1) + [f"{pad}}}"])
    if isinstance(stmt, ast.Break):
        return [f"{pad}break;"]
    if isinstance(stmt, ast.Continue):
        return [f"{pad}continue;"]
    if isinstance(stmt, ast.Pass):
        return []
    if isinstance(stmt, ast.Return):
        if stmt.value is None:
            return [f"{pad}return;"]
        ret = body.result.returns
        return [f"{pad}return ({c_type_name(ret)}){_scalar(body, stmt.value)[1]};"]
    if isinstance(stmt, ast.Expr):
        if isinstance(stmt.value, ast.Call):
            return [f"{pad}(void){_expression(body, stmt.value)};"]
        if isinstance(stmt.value, ast.Constant) and isinstance(stmt.value.value, str):
            return []  # a string statement is a comment
    body.fail(stmt, f"the statement {type(stmt).__name__}")
    return []


def _load(target: ast.expr) -> ast.expr:
    copy = ast.parse(ast.unparse(target), mode="eval").body
    return ast.copy_location(copy, target)


def _assign(body: Any, target: ast.expr, value: ast.expr, pad: str) -> list[str]:
    if isinstance(target, ast.Name):
        t = body.env[target.id]
        text = _expression(body, value)
        if isinstance(t, ScalarType) and t.kind == "f":
            text = f"(double){text}"
        return [f"{pad}{body.cname(target.id)} = {text};"]
    if isinstance(target, ast.Subscript):
        place = _expression(body, target)
        return [f"{pad}{place} = {_scalar(body, value)[1]};"]
    if isinstance(target, ast.Tuple):
        names = [e.id for e in target.elts if isinstance(e, ast.Name)]
        if len(names) != len(target.elts):
            body.fail(target, "unpacking into something other than names")
        if isinstance(value, ast.Tuple):
            # every value first (a, b = b, a swaps in Python)
            out, temps = [], []
            for v in value.elts:
                body.tmp += 1
                tmp = f"wt_t{body.tmp}"
                out.append(f"{pad}{c_type_name(_typed(body, v)[0])} {tmp} = "
                           f"{_expression(body, v)};")
                temps.append(tmp)
            out = [f"{pad}{{"] + ["    " + line for line in out]
            out += [f"{pad}    {body.cname(n)} = {tmp};" for n, tmp in
                    zip(names, temps, strict=True)]
            return out + [f"{pad}}}"]
        t, text = _typed(body, value)
        if not isinstance(t, TupleType):
            body.fail(target, "unpacking a value that is not a tuple")
        return [f"{pad}{body.cname(n)} = {text}.{f};" for n, (f, _) in
                zip(names, t.fields, strict=True)]  # type: ignore[union-attr]
    body.fail(target, f"assigning to {type(target).__name__}")
    return []


def _if(body: Any, stmt: ast.If, depth: int) -> list[str]:
    pad = "    " * depth
    out = [f"{pad}if ({_scalar(body, stmt.test)[1]}) {{"] + body.block(stmt.body, depth + 1)
    orelse = stmt.orelse
    while len(orelse) == 1 and isinstance(orelse[0], ast.If):
        nested = orelse[0]
        out += [f"{pad}}} else if ({_scalar(body, nested.test)[1]}) {{"]
        out += body.block(nested.body, depth + 1)
        orelse = nested.orelse
    if orelse:
        out += [f"{pad}}} else {{"] + body.block(orelse, depth + 1)
    return out + [f"{pad}}}"]


def _int_constant(body: Any, node: ast.expr) -> int | None:
    """An integer literal, its negation, or a module's integer constant; else None."""
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        inner = _int_constant(body, node.operand)
        return None if inner is None else -inner
    value = node.value if isinstance(node, ast.Constant) else body.global_value(node)
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _for(body: Any, stmt: ast.For, depth: int) -> list[str]:
    pad = "    " * depth
    it = stmt.iter
    if stmt.orelse:
        body.fail(stmt, "for ... else")
    if not (isinstance(stmt.target, ast.Name) and isinstance(it, ast.Call)
            and isinstance(it.func, ast.Name) and it.func.id == "range"
            and body.global_value(it.func) is range and not it.keywords
            and 1 <= len(it.args) <= 3):
        body.fail(stmt, "a for loop over anything but range(...) into one name")
    assert isinstance(it, ast.Call) and isinstance(stmt.target, ast.Name)
    args = [_scalar(body, a) for a in it.args]
    if any(t.kind == "f" for t, _ in args):
        body.fail(stmt, "range() of a float")
    start, stop = ("0LL", args[0][1]) if len(args) == 1 else (args[0][1], args[1][1])
    step = 1 if len(args) < 3 else _int_constant(body, it.args[2])
    if not step:
        body.fail(stmt, "a range() step that is not a nonzero integer constant")
    assert step is not None
    body.tmp += 1
    k, end = f"wt_k{body.tmp}", f"wt_e{body.tmp}"
    cmp = "<" if step > 0 else ">"
    name = body.cname(stmt.target.id)
    # Python evaluates the bounds once and the loop variable is a copy of the counter
    return ([f"{pad}{{", f"{pad}    int64_t {end} = {stop};",
             f"{pad}    for (int64_t {k} = {start}; {k} {cmp} {end}; {k} += {step}LL) {{",
             f"{pad}        {name} = {k};"] + body.block(stmt.body, depth + 2)
            + [f"{pad}    }}", f"{pad}}}"])
