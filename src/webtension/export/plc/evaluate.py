"""Execute the Structured Text the generator writes: an evaluator over blark's parse tree.

The source is parsed by blark (a real IEC 61131-3 grammar) and its transformed tree is compiled
into Python closures, node by node, for exactly the subset :mod:`webtension.export.plc` emits:

- one or more ``FUNCTION_BLOCK`` s with ``VAR_INPUT``, ``VAR_OUTPUT``, ``VAR``, ``VAR CONSTANT``
  sections of ``BOOL``, ``WORD``, ``DINT``, ``LREAL``, ``REAL`` and one-dimensional ``ARRAY``
  of those, with literal initial values;
- assignments, ``IF``/``ELSIF``/``ELSE``, ``FOR`` (integer control variable), ``RETURN``;
- ``+ - * /``, ``MOD`` of non-negative integers, comparisons, ``AND OR XOR NOT``, unary
  minus, parentheses, literals (real,
  integer, ``16#`` hex, ``TRUE``/``FALSE``), array subscripts, and the functions ``ABS SQRT
  SIN COS EXP TRUNC DINT_TO_LREAL DINT_TO_REAL``.

Anything else raises :class:`UnsupportedST` naming the construct and its line, so the generator
cannot drift outside what is checked. Types are strict as a PLC compiler's: arithmetic and
comparisons need operands of one kind (no implicit INT/REAL mixing), assignments must match
the declared type. ``LREAL`` is IEEE double (Python ``float``); ``REAL`` is IEEE single: every
REAL result is rounded to float32 (for + − × ÷ and √ this equals single-precision arithmetic,
double holding more than 2·24 + 2 bits). ``DINT`` wraps at 32 bits, ``WORD`` at 16.

Examples
--------
>>> src = '''FUNCTION_BLOCK FB_Acc
... VAR_INPUT
...     X : LREAL;
... END_VAR
... VAR_OUTPUT
...     Sum : LREAL;
... END_VAR
... Sum := Sum + X;
... END_FUNCTION_BLOCK'''
>>> fb = load_st(src)["FB_Acc"].instance()
>>> [fb(X=1.5)["Sum"] for _ in range(3)]
[1.5, 3.0, 4.5]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from webtension.errors import WebtensionError

__all__ = ["BlockDefinition", "BlockInstance", "UnsupportedST", "load_st", "parse_st"]

Env = dict[str, Any]
Expr = Callable[[Env], Any]


class UnsupportedST(WebtensionError):
    """The Structured Text uses a construct outside the checked subset, or is ill-typed."""


class _Return(Exception):
    pass


_INT_TYPES = {"DINT": 32, "WORD": 16}


def _f32(x: float) -> float:
    return float(np.float32(x))


def parse_st(source: str) -> Any:
    """Parse ``source`` with blark and return its transformed tree (``blark.transform``).

    Parameters
    ----------
    source : str
        Structured Text.

    Raises
    ------
    UnsupportedST
        When blark's IEC 61131-3 grammar rejects the text (the message names the line).
    """
    try:
        import blark
    except ImportError:
        raise WebtensionError("checking Structured Text needs the blark package: "
                              "pip install -e '.[plant]'") from None
    result = blark.parse_source_code(source)
    if result.exception is not None:
        first = (str(result.exception).strip().splitlines() or ["?"])[0]
        raise UnsupportedST(f"blark could not parse the Structured Text: {first}")
    return result.transform()


def _line(node: Any) -> str:
    meta = getattr(node, "meta", None)
    line = getattr(meta, "line", None)
    return f" (line {line})" if line else ""


def _unsupported(node: Any, what: str = "construct") -> UnsupportedST:
    return UnsupportedST(f"unsupported {what} {type(node).__name__}{_line(node)}: "
                         f"{str(node)[:80]!r}")


@dataclass
class _Decl:
    name: str
    type: str            # scalar type, or the element type of an array
    length: int | None   # array length (lower bound 0) or None
    init: Any
    section: str


class _Compiler:
    def __init__(self, decls: dict[str, _Decl]) -> None:
        self.decls = decls
        self.single = any(d.type == "REAL" for d in decls.values())

    # -- values -----------------------------------------------------------------------------
    def real(self, x: float) -> float:
        return _f32(x) if self.single else x

    def coerce(self, type_name: str, value: Any, where: Any) -> Any:
        if type_name in ("LREAL", "REAL"):
            if not isinstance(value, float):
                raise UnsupportedST(f"{type_name} assigned a {type(value).__name__}"
                                    f"{_line(where)}")
            return _f32(value) if type_name == "REAL" else value
        if type_name in _INT_TYPES:
            if isinstance(value, bool) or not isinstance(value, int):
                raise UnsupportedST(f"{type_name} assigned a {type(value).__name__}"
                                    f"{_line(where)}")
            bits = _INT_TYPES[type_name]
            value &= (1 << bits) - 1
            if type_name == "DINT" and value >= 1 << 31:
                value -= 1 << 32
            return value
        if type_name == "BOOL":
            if not isinstance(value, bool):
                raise UnsupportedST(f"BOOL assigned a {type(value).__name__}{_line(where)}")
            return value
        raise UnsupportedST(f"unsupported type {type_name}{_line(where)}")

    # -- expressions ------------------------------------------------------------------------
    def expr(self, node: Any) -> Expr:  # noqa: C901 - one dispatch over node kinds
        from blark import transform as tf

        if isinstance(node, tf.Real):
            value = self.real(float(str(node.value)))
            return lambda env: value
        if isinstance(node, tf.HexInteger):
            ivalue = int(str(node.value).replace("_", ""), 16)
            return lambda env: ivalue
        if isinstance(node, tf.Integer):
            ivalue = int(str(node.value).replace("_", ""))
            return lambda env: ivalue
        if isinstance(node, tf.Boolean):
            bvalue = str(node.value).upper() == "TRUE"
            return lambda env: bvalue
        if isinstance(node, tf.ParenthesizedExpression):
            return self.expr(node.expr)
        if isinstance(node, tf.SimpleVariable):
            name = str(node.name)
            if name not in self.decls:
                raise UnsupportedST(f"undeclared variable {name}{_line(node)}")
            return lambda env: env[name]
        if isinstance(node, tf.MultiElementVariable):
            name, index = self._subscript(node)
            return lambda env: env[name][self._bound(name, index(env), node)]
        if isinstance(node, tf.UnaryOperation):
            return self._unary(str(node.op).upper(), self.expr(node.expr), node)
        if isinstance(node, tf.BinaryOperation):
            return self._binary(str(node.op).upper(), self.expr(node.left),
                                self.expr(node.right), node)
        if isinstance(node, tf.FunctionCall):
            return self._call(node)
        raise _unsupported(node, "expression")

    def _subscript(self, node: Any) -> tuple[str, Expr]:
        from blark import transform as tf

        if not (isinstance(node.name, tf.SimpleVariable) and len(node.elements) == 1
                and isinstance(node.elements[0], tf.SubscriptList)
                and len(node.elements[0].subscripts) == 1):
            raise _unsupported(node, "variable access")
        name = str(node.name.name)
        if name not in self.decls or self.decls[name].length is None:
            raise UnsupportedST(f"{name} is not an array{_line(node)}")
        return name, self.expr(node.elements[0].subscripts[0])

    def _bound(self, name: str, index: Any, node: Any) -> int:
        length = self.decls[name].length
        assert length is not None
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < length:
            raise UnsupportedST(f"index {index!r} out of ARRAY[0..{length - 1}] {name}"
                                f"{_line(node)}")
        return index

    def _unary(self, op: str, arg: Expr, node: Any) -> Expr:
        if op == "-":
            def neg(env: Env) -> Any:
                x = arg(env)
                if isinstance(x, bool):
                    raise UnsupportedST(f"unary minus of a BOOL{_line(node)}")
                return -x
            return neg
        if op == "NOT":
            def not_(env: Env) -> Any:
                x = arg(env)
                if isinstance(x, bool):
                    return not x
                return ~x & 0xFFFF
            return not_
        raise _unsupported(node, f"operator {op}")

    def _binary(self, op: str, a: Expr, b: Expr, node: Any) -> Expr:
        real = self.real

        def kinds(x: Any, y: Any) -> str:
            kx = "b" if isinstance(x, bool) else "i" if isinstance(x, int) else "f"
            ky = "b" if isinstance(y, bool) else "i" if isinstance(y, int) else "f"
            if kx != ky:
                raise UnsupportedST(f"operands of {op} mix types ({type(x).__name__}, "
                                    f"{type(y).__name__}){_line(node)}")
            return kx

        if op == "MOD":
            def mod(env: Env) -> int:
                x, y = a(env), b(env)
                if kinds(x, y) != "i" or x < 0 or y <= 0:
                    # Compilers differ on MOD of negative numbers: the subset has none.
                    raise UnsupportedST(f"MOD needs integers x >= 0, y > 0 (got {x!r}, {y!r})"
                                        f"{_line(node)}")
                return int(x % y)
            return mod
        if op in ("+", "-", "*", "/"):
            def arith(env: Env) -> Any:
                x, y = a(env), b(env)
                k = kinds(x, y)
                if k == "b":
                    raise UnsupportedST(f"arithmetic on BOOL{_line(node)}")
                if op == "+":
                    r = x + y
                elif op == "-":
                    r = x - y
                elif op == "*":
                    r = x * y
                elif k == "i":
                    raise UnsupportedST(f"integer division is not in the subset{_line(node)}")
                elif y == 0.0:
                    r = math.nan if x == 0.0 or math.isnan(x) else math.copysign(
                        math.inf, x) * math.copysign(1.0, y)
                else:
                    r = x / y
                return real(r) if k == "f" else r
            return arith
        compare: dict[str, Callable[[Any, Any], bool]] = {
            "=": lambda x, y: x == y, "<>": lambda x, y: x != y, "<": lambda x, y: x < y,
            ">": lambda x, y: x > y, "<=": lambda x, y: x <= y, ">=": lambda x, y: x >= y}
        if op in compare:
            fn = compare[op]

            def cmp(env: Env) -> bool:
                x, y = a(env), b(env)
                kinds(x, y)
                return bool(fn(x, y))
            return cmp
        if op in ("AND", "OR", "XOR"):
            def logic(env: Env) -> Any:
                x, y = a(env), b(env)
                if kinds(x, y) == "f":
                    raise UnsupportedST(f"{op} on a real{_line(node)}")
                if op == "AND":
                    return x and y if isinstance(x, bool) else x & y
                if op == "OR":
                    return x or y if isinstance(x, bool) else x | y
                return x != y if isinstance(x, bool) else x ^ y
            return logic
        raise _unsupported(node, f"operator {op}")

    def _call(self, node: Any) -> Expr:
        from blark import transform as tf

        name = str(getattr(node.name, "name", node.name)).upper()
        params = node.parameters
        if len(params) != 1 or not isinstance(params[0], tf.InputParameterAssignment) \
                or params[0].name is not None:
            raise _unsupported(node, "call")
        arg = self.expr(params[0].value)
        real = self.real

        def need_real(x: Any) -> float:
            if not isinstance(x, float):
                raise UnsupportedST(f"{name} of a {type(x).__name__}{_line(node)}")
            return x

        def special(fn: Callable[[float], float]) -> Expr:
            def call(env: Env) -> float:
                x = need_real(arg(env))
                try:
                    return real(fn(x))
                except (ValueError, OverflowError):
                    return math.nan if math.isnan(x) or math.isinf(x) or x < 0 else math.inf
            return call

        if name == "ABS":
            return lambda env: abs(arg(env))
        if name == "SQRT":
            return special(math.sqrt)
        if name == "SIN":
            return special(math.sin)
        if name == "COS":
            return special(math.cos)
        if name == "EXP":
            return special(math.exp)
        if name == "TRUNC":
            def trunc(env: Env) -> int:
                x = need_real(arg(env))
                if not math.isfinite(x):
                    raise UnsupportedST(f"TRUNC of {x}{_line(node)}")
                return self.coerce("DINT", int(x), node)
            return trunc
        if name in ("DINT_TO_LREAL", "DINT_TO_REAL"):
            def to_real(env: Env) -> float:
                x = arg(env)
                if isinstance(x, bool) or not isinstance(x, int):
                    raise UnsupportedST(f"{name} of a {type(x).__name__}{_line(node)}")
                return real(float(x))
            return to_real
        raise _unsupported(node, f"function {name}")

    # -- statements -------------------------------------------------------------------------
    def statements(self, node: Any) -> Callable[[Env], None]:
        from blark import transform as tf

        if node is None:
            return lambda env: None
        if isinstance(node, tf.StatementList):
            parts = [self.statement(s) for s in node.statements]

            def run(env: Env) -> None:
                for part in parts:
                    part(env)
            return run
        raise _unsupported(node, "statement list")

    def statement(self, node: Any) -> Callable[[Env], None]:  # noqa: C901
        from blark import transform as tf

        if isinstance(node, tf.AssignmentStatement):
            if len(node.variables) != 1:
                raise _unsupported(node, "multiple assignment")
            target = node.variables[0]
            value = self.expr(node.expression)
            if isinstance(target, tf.SimpleVariable):
                name = str(target.name)
                decl = self.decls.get(name)
                if decl is None or decl.length is not None or decl.section == "constant":
                    raise UnsupportedST(f"cannot assign {name}{_line(node)}")
                type_name = decl.type

                def assign(env: Env) -> None:
                    env[name] = self.coerce(type_name, value(env), node)
                return assign
            if isinstance(target, tf.MultiElementVariable):
                aname, index = self._subscript(target)
                etype = self.decls[aname].type

                def assign_item(env: Env) -> None:
                    i = self._bound(aname, index(env), node)
                    env[aname][i] = self.coerce(etype, value(env), node)
                return assign_item
            raise _unsupported(target, "assignment target")
        if isinstance(node, tf.IfStatement):
            branches = [(self.expr(node.if_expression), self.statements(node.statements))]
            for clause in node.else_ifs:
                branches.append((self.expr(clause.if_expression),
                                 self.statements(clause.statements)))
            otherwise = self.statements(node.else_clause.statements) \
                if node.else_clause is not None else None

            def if_(env: Env) -> None:
                for cond, body in branches:
                    c = cond(env)
                    if not isinstance(c, bool):
                        raise UnsupportedST(f"IF condition is not BOOL{_line(node)}")
                    if c:
                        body(env)
                        return
                if otherwise is not None:
                    otherwise(env)
            return if_
        if isinstance(node, tf.ForStatement):
            control = str(node.control.name) if isinstance(node.control, tf.SimpleVariable) \
                else None
            if control is None or self.decls.get(control, None) is None \
                    or self.decls[control].type != "DINT":
                raise _unsupported(node, "FOR control variable")
            start, stop = self.expr(node.from_), self.expr(node.to)
            step = self.expr(node.step) if node.step is not None else (lambda env: 1)
            body = self.statements(node.statements)

            def for_(env: Env) -> None:
                i, last, inc = start(env), stop(env), step(env)
                if inc <= 0:
                    raise UnsupportedST(f"FOR with a step <= 0{_line(node)}")
                env[control] = i
                while env[control] <= last:
                    body(env)
                    env[control] = env[control] + inc
            return for_
        if isinstance(node, tf.ReturnStatement):
            def ret(env: Env) -> None:
                raise _Return
            return ret
        raise _unsupported(node, "statement")


def _initial(comp: _Compiler, decl: _Decl, node: Any) -> Any:
    from blark import transform as tf

    if decl.length is not None:
        values: list[Any] = []

        def flatten(init: Any) -> None:
            if isinstance(init, tf.ArrayInitialization):
                for element in init.elements:
                    if element.count is not None:
                        raise _unsupported(element, "repeated array initialiser")
                    flatten(element.element)
            else:
                values.append(comp.coerce(decl.type, comp.expr(init)({}), node))

        if decl.init is None:
            zero = {"BOOL": False, "DINT": 0, "WORD": 0}.get(decl.type, 0.0)
            return [zero] * decl.length
        flatten(decl.init)
        if len(values) != decl.length:
            raise UnsupportedST(f"{decl.name}: {len(values)} initial values for "
                                f"{decl.length} elements{_line(node)}")
        return values
    if decl.init is None:
        return {"BOOL": False, "DINT": 0, "WORD": 0}.get(decl.type, 0.0)
    return comp.coerce(decl.type, comp.expr(decl.init)({}), node)


_SECTIONS = {"InputDeclarations": "input", "OutputDeclarations": "output",
             "VariableDeclarations": "var"}


def _declarations(fb: Any) -> tuple[dict[str, _Decl], list[tuple[_Decl, Any]]]:
    from blark import transform as tf

    decls: dict[str, _Decl] = {}
    order: list[tuple[_Decl, Any]] = []
    for section in fb.declarations:
        kind = _SECTIONS.get(type(section).__name__)
        if kind is None:
            raise _unsupported(section, "declaration section")
        attrs = str(getattr(section, "attrs", "") or "").upper()
        if "CONSTANT" in attrs:
            kind = "constant"
        elif attrs and attrs != "NONE":
            raise _unsupported(section, f"section attribute {attrs}")
        for item in section.items:
            init = item.init
            if isinstance(item, tf.VariableOneInitDeclaration) \
                    and isinstance(init, tf.TypeInitialization) \
                    and isinstance(init.spec, tf.SimpleSpecification):
                type_name, length, value = str(init.spec.type).upper(), None, init.value
            elif isinstance(item, tf.ArrayVariableInitDeclaration):
                spec = init.spec
                if len(spec.subranges) != 1:
                    raise _unsupported(item, "multi-dimensional array")
                lo = int(str(spec.subranges[0].start.value))
                hi = int(str(spec.subranges[0].stop.value))
                if lo != 0 or hi < lo:
                    raise _unsupported(item, "array bounds (must be 0..N)")
                type_name, length, value = str(spec.type.type_name).upper(), hi + 1, init.value
            else:
                raise _unsupported(item, "declaration")
            for declared in item.variables:
                name = str(declared.variable.name)
                if name in decls:
                    raise UnsupportedST(f"{name} declared twice{_line(item)}")
                decl = _Decl(name, type_name, length, value, kind)
                decls[name] = decl
                order.append((decl, item))
    return decls, order


class BlockDefinition:
    """A parsed, compiled function block; :meth:`instance` makes independent instances.

    Parameters
    ----------
    fb : blark.transform.FunctionBlock
        The block's transformed parse tree.
    """

    def __init__(self, fb: Any) -> None:
        self.name = str(fb.name)
        decls, order = _declarations(fb)
        self._compiler = _Compiler(decls)
        self.decls = decls
        self.inputs = [d.name for d in decls.values() if d.section == "input"]
        self.outputs = [d.name for d in decls.values() if d.section == "output"]
        self._initial = {d.name: _initial(self._compiler, d, node) for d, node in order}
        self._body = self._compiler.statements(fb.body)

    @property
    def single_precision(self) -> bool:
        """True when the block computes in REAL (IEEE single)."""
        return self._compiler.single

    def instance(self) -> BlockInstance:
        """A fresh instance, every variable at its declared initial value."""
        return BlockInstance(self)


class BlockInstance:
    """One instance of a function block: call it once per sample with its inputs.

    Parameters
    ----------
    definition : BlockDefinition
        The block.
    """

    def __init__(self, definition: BlockDefinition) -> None:
        self.definition = definition
        self.env: Env = {k: (list(v) if isinstance(v, list) else v)
                         for k, v in definition._initial.items()}

    def __call__(self, **inputs: Any) -> dict[str, Any]:
        """Set ``inputs`` (by name), execute the body once, return the outputs.

        Parameters
        ----------
        **inputs : Any
            Values of ``VAR_INPUT`` variables; the others keep their last value.
        """
        comp = self.definition._compiler
        for name, value in inputs.items():
            decl = self.definition.decls.get(name)
            if decl is None or decl.section != "input":
                raise UnsupportedST(f"{self.definition.name} has no input {name}")
            if decl.length is not None:
                self.env[name] = [comp.coerce(decl.type, v, None) for v in value]
            else:
                if decl.type in ("LREAL", "REAL") and isinstance(value, int | np.floating) \
                        and not isinstance(value, bool):
                    value = float(value)
                self.env[name] = comp.coerce(decl.type, value, None)
        try:
            self.definition._body(self.env)
        except _Return:
            pass
        return {name: self.env[name] for name in self.definition.outputs}


def load_st(source: str) -> dict[str, BlockDefinition]:
    """Parse ``source`` with blark and compile each ``FUNCTION_BLOCK`` in it, by name.

    Parameters
    ----------
    source : str
        Structured Text holding one or more function blocks.
    """
    from blark import transform as tf

    tree = parse_st(source)
    blocks: dict[str, BlockDefinition] = {}
    for item in tree.items:
        if not isinstance(item, tf.FunctionBlock):
            raise _unsupported(item, "top-level item")
        block = BlockDefinition(item)
        blocks[block.name] = block
    if not blocks:
        raise UnsupportedST("no FUNCTION_BLOCK in the source")
    return blocks
