"""Kernel source from the blocks' step functions: each step's body spliced into the dispatch.

A block step (``output`` / ``update`` of a :class:`~amblab.sim.blocks._base.Block`) is a plain
Python function with the kernel's argument names (:data:`STEP_ARGS`) and a single ``return``,
its last statement. :func:`splice_step` returns its body as kernel source:

* the arguments are the kernel's own variables (no copies: a copied array costs numba a
  reference-count update per use, which is why the steps are not called as functions);
* every local name gets the block kind as suffix (locals of different kinds never have to
  share a numba type);
* module constants (ints, floats) become literals, as numba would freeze them;
* calls of the helpers of :mod:`amblab.sim.blocks._kern` (``@macro``) are expanded in place the
  same way, their arguments substituted by name;
* the final ``return X`` becomes ``st = X``.
"""

from __future__ import annotations

import ast
import inspect
import textwrap
import types
from collections.abc import Callable

__all__ = ["STEP_ARGS", "splice_step", "splice_step_ast", "MACROS", "macro"]

STEP_ARGS = ("sig", "state", "par", "ipar", "in_idx", "out_idx", "i0", "ni", "o0", "no", "p0",
             "q0", "s0", "scratch", "shared", "info", "dt")

#: helper functions expanded in place (name -> Python function)
MACROS: dict[str, Callable] = {}


def macro(fn: Callable) -> Callable:
    """Register a kernel helper expanded in place (it must end with its only ``return``).

    Returns it compiled ``inline="always"`` too (for steps compiled as numba functions).
    """
    import numba as nb

    MACROS[fn.__name__] = fn
    return nb.njit(inline="always", error_model="numpy")(fn)


def _parse(fn: Callable) -> ast.FunctionDef:
    src = textwrap.dedent(inspect.getsource(fn))
    tree = ast.parse(src)
    node = tree.body[0]
    if not isinstance(node, ast.FunctionDef):
        raise TypeError(f"{fn.__qualname__}: not a plain function")
    node.decorator_list = []
    rets = [n for n in ast.walk(node) if isinstance(n, ast.Return)]
    if len(rets) != 1 or node.body[-1] is not rets[0] or rets[0].value is None:
        raise TypeError(f"{fn.__qualname__}: a kernel step needs exactly one 'return X', its "
                        "last statement")
    return node


_BUILTINS = ("range", "min", "max", "abs", "int", "float", "bool")


def _stored_names(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name) and
            isinstance(n.ctx, ast.Store)}


class _Expr(ast.NodeTransformer):
    """Rewrite the names of an expression (or assignment target)."""

    def __init__(self, glb: dict, params: dict[str, ast.expr], locals_: set[str], sfx: str):
        self.glb, self.params, self.locals, self.sfx = glb, params, locals_, sfx

    def visit_Name(self, node: ast.Name):
        if node.id in self.params:
            if isinstance(node.ctx, ast.Store):
                raise TypeError(f"argument {node.id!r} assigned in a kernel step")
            return ast.copy_location(_clone(self.params[node.id]), node)
        if node.id in self.locals:
            return ast.copy_location(ast.Name(f"{node.id}_{self.sfx}", node.ctx), node)
        if node.id in _BUILTINS:
            return node
        val = self.glb.get(node.id)
        if isinstance(val, types.ModuleType) and val.__name__ == "math":
            return ast.copy_location(ast.Name("math", ast.Load()), node)
        if isinstance(val, bool | int | float):
            return ast.copy_location(ast.Constant(val), node)
        raise TypeError(f"kernel step uses {node.id!r}: only arguments, locals, int/float "
                        "constants, math, builtins and @macro helpers are allowed")

    def visit_Call(self, node: ast.Call):
        f = node.func
        if isinstance(f, ast.Name) and f.id in MACROS:
            raise TypeError(f"macro {f.id} called inside an expression (line {node.lineno}): "
                            "write 'x = f(...)', 'a, b = f(...)' or 'f(...)' as a statement")
        if not ((isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name)
                 and self.glb.get(f.value.id) is not None and f.value.id == "math")
                or (isinstance(f, ast.Name) and f.id in _BUILTINS)):
            raise TypeError(f"call of {ast.unparse(f)} in a kernel step (line {node.lineno})")
        node.args = [self.visit(a) for a in node.args]
        return node


class _Body:
    """Rewrite a list of statements (macro calls expanded in place)."""

    def __init__(self, fn: Callable, params: dict[str, ast.expr], locals_: set[str], sfx: str,
                 counter: list[int]):
        self.fn, self.sfx, self.counter = fn, sfx, counter
        self.ex = _Expr(fn.__globals__, params, locals_, sfx)

    def expr(self, e):
        return self.ex.visit(e) if e is not None else None

    def stmts(self, body: list[ast.stmt]) -> list[ast.stmt]:
        out: list[ast.stmt] = []
        for s in body:
            out.extend(self.stmt(s))
        return out or [ast.Pass()]

    def stmt(self, s: ast.stmt) -> list[ast.stmt]:
        if isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant):
            return []  # a string (docstring)
        call = s.value if isinstance(s, ast.Assign | ast.Expr) else None
        if isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and \
                call.func.id in MACROS:
            tgt = s.targets[0] if isinstance(s, ast.Assign) else None
            if isinstance(s, ast.Assign) and len(s.targets) != 1:
                raise TypeError("chained assignment of a macro call")
            return self.expand(call, tgt)
        if isinstance(s, ast.Assign):
            s.targets = [self.expr(t) for t in s.targets]
            s.value = self.expr(s.value)
        elif isinstance(s, ast.AugAssign | ast.AnnAssign):
            s.target = self.expr(s.target)
            s.value = self.expr(s.value)
        elif isinstance(s, ast.For):
            s.target, s.iter = self.expr(s.target), self.expr(s.iter)
            s.body, s.orelse = self.stmts(s.body), self.stmts(s.orelse) if s.orelse else []
        elif isinstance(s, ast.While | ast.If):
            s.test = self.expr(s.test)
            s.body, s.orelse = self.stmts(s.body), self.stmts(s.orelse) if s.orelse else []
        elif isinstance(s, ast.Expr):
            s.value = self.expr(s.value)
        elif isinstance(s, ast.Break | ast.Continue | ast.Pass):
            pass
        else:
            raise TypeError(f"statement {type(s).__name__} not allowed in a kernel step "
                            f"(line {s.lineno})")
        return [s]

    def expand(self, call: ast.Call, target: ast.expr | None) -> list[ast.stmt]:
        name = call.func.id
        fn = MACROS[name]
        node = _parse(fn)
        argn = [a.arg for a in node.args.args]
        if len(call.args) != len(argn) or call.keywords:
            raise TypeError(f"macro {name}: {len(argn)} positional arguments expected")
        self.counter[0] += 1
        sfx = f"{name}{self.counter[0]}_{self.sfx}"
        out: list[ast.stmt] = []
        params: dict[str, ast.expr] = {}
        for a, v in zip(argn, call.args, strict=True):
            v = self.expr(v)
            if isinstance(v, ast.Name | ast.Constant):
                params[a] = v
            else:  # an expression argument: evaluated once, into a local
                out.append(ast.Assign([ast.Name(f"{a}_{sfx}", ast.Store())], v, lineno=0))
                params[a] = ast.Name(f"{a}_{sfx}", ast.Load())
        inner = _Body(fn, params, _stored_names(node) - set(argn), sfx, self.counter)
        out.extend(inner.stmts(node.body[:-1]) if len(node.body) > 1 else [])
        ret = inner.expr(node.body[-1].value)
        if target is not None:
            out.append(ast.Assign([self.expr(target)], ret, lineno=0))
        return [s for s in out if not isinstance(s, ast.Pass)]


def _clone(e: ast.expr) -> ast.expr:
    return ast.parse(ast.unparse(e), mode="eval").body


def splice_step_ast(fn: Callable, suffix: str, counter: list[int] | None = None,
                    bind: dict[str, ast.expr] | None = None) -> list[ast.stmt]:
    """The body of a kernel step as statements (``st = X`` for its ``return X``).

    Parameters
    ----------
    fn : callable
        The step, with the arguments :data:`STEP_ARGS`.
    suffix : str
        Appended to every local name (the block kind, or the piece).
    counter : list of int, optional
        Running count of the macro expansions (names unique over a whole kernel).
    bind : dict, optional
        Arguments replaced by expressions (e.g. a piece's offsets as constants).
    """
    node = _parse(fn)
    args = tuple(a.arg for a in node.args.args)
    if args != STEP_ARGS:
        raise TypeError(f"{fn.__qualname__}: arguments must be {STEP_ARGS}")
    params: dict[str, ast.expr] = {a: ast.Name(a, ast.Load()) for a in args}
    params.update(bind or {})
    rw = _Body(fn, params, _stored_names(node) - set(args), suffix,
               counter if counter is not None else [0])
    body = rw.stmts(node.body[:-1]) if len(node.body) > 1 else []
    body = [s for s in body if not isinstance(s, ast.Pass)]
    body.append(ast.Assign([ast.Name("st", ast.Store())], rw.expr(node.body[-1].value),
                           lineno=0))
    mod = ast.Module(body=body, type_ignores=[])
    ast.fix_missing_locations(mod)
    return mod.body


def splice_step(fn: Callable, suffix: str, counter: list[int] | None = None) -> str:
    """The body of a kernel step as kernel source (see :func:`splice_step_ast`)."""
    mod = ast.Module(body=splice_step_ast(fn, suffix, counter), type_ignores=[])
    return ast.unparse(mod)
