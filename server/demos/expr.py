"""The small expression language of a session's ``assert`` steps: comparisons and arithmetic over
named readings of the robot's state, nothing else (no attribute access, no calls but a few pure ones).

Names: ``state``, ``mode``, ``rcm_registered``, ``haptic_gain``, ``haptic_gain_max``, ``rcm_error_mm``,
``yaw_deg``, ``pitch_deg``, ``depth_mm``, ``force_n`` (estimated tip force magnitude), ``true_force_n``,
``force_error_n`` (magnitude of estimated minus true), ``grasp_torque_mnm``, ``displayed_torque_mnm``,
``faults`` (a count), and the metrics of earlier steps (e.g. ``sinusoid_max_error_deg``).
Functions: ``abs``, ``min``, ``max``.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable
from typing import Any

from pneuma.robot import protocol as P  # noqa: N812  (the wire schema, read as P.Message)
from pneuma.robot.errors import ParameterError

_BIN: dict[type[ast.operator], Callable[[Any, Any], Any]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
}
_CMP: dict[type[ast.cmpop], Callable[[Any, Any], bool]] = {
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
}
_FUNCS: dict[str, Callable[..., Any]] = {"abs": abs, "min": min, "max": max}


def readings(v: P.RobotStateView) -> dict[str, Any]:
    """The names an expression may use, from a state view."""
    st = v.operating_state
    out: dict[str, Any] = {}
    if st is not None:
        out |= {
            "state": st.state.value,
            "mode": st.mode.value,
            "rcm_registered": st.rcm_registered,
            "haptic_gain": st.haptic_gain,
            "haptic_gain_max": st.haptic_gain_max,
            "faults": len(st.faults),
        }
    if v.rcm_error_m is not None:
        out["rcm_error_mm"] = 1e3 * v.rcm_error_m
    if v.pivot_measured is not None:
        out |= {
            "yaw_deg": math.degrees(v.pivot_measured[0]),
            "pitch_deg": math.degrees(v.pivot_measured[1]),
            "depth_mm": 1e3 * v.pivot_measured[2],
        }
    if v.tip_force_n is not None:
        out["force_n"] = math.hypot(*v.tip_force_n)
        if v.true_tip_force_n is not None:
            out["true_force_n"] = math.hypot(*v.true_tip_force_n)
            diff = [a - b for a, b in zip(v.tip_force_n, v.true_tip_force_n, strict=True)]
            out["force_error_n"] = math.hypot(*diff)
    if v.grasp_torque_nm is not None:
        out["grasp_torque_mnm"] = 1e3 * v.grasp_torque_nm
    if v.displayed_torque_nm is not None:
        out["displayed_torque_mnm"] = 1e3 * v.displayed_torque_nm
    return out


def compile_expr(text: str) -> ast.Expression:
    """Parse an expression, refusing anything outside the language."""
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise ParameterError(f"assert {text!r}: not an expression ({exc.msg})") from None
    for node in ast.walk(tree):
        ok = isinstance(
            node,
            ast.Expression | ast.Compare | ast.BoolOp | ast.BinOp | ast.UnaryOp | ast.Name | ast.Constant
            | ast.Load | ast.And | ast.Or | ast.Not | ast.USub | ast.Call | ast.cmpop | ast.operator,
        )  # fmt: skip
        if isinstance(node, ast.BinOp) and type(node.op) not in _BIN:
            ok = False
        if isinstance(node, ast.cmpop) and type(node) not in _CMP:
            ok = False  # `is`, `in`: no meaning over readings
        if isinstance(node, ast.Call) and not (isinstance(node.func, ast.Name) and node.func.id in _FUNCS):
            ok = False
        if not ok:
            raise ParameterError(f"assert {text!r}: {type(node).__name__} is not allowed in an assertion")
    called = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id in _FUNCS and id(node) not in called:
            raise ParameterError(f"assert {text!r}: {node.id} is a function: call it, e.g. {node.id}(x)")
    return tree


def evaluate(tree: ast.Expression, names: dict[str, Any]) -> Any:
    def ev(n: ast.AST) -> Any:
        if isinstance(n, ast.Expression):
            return ev(n.body)
        if isinstance(n, ast.Constant):
            return n.value
        if isinstance(n, ast.Name):
            if n.id in _FUNCS:
                return _FUNCS[n.id]
            if n.id not in names:
                known = ", ".join(sorted(names))
                raise KeyError(f"{n.id} is not known now (known: {known})")
            return names[n.id]
        if isinstance(n, ast.UnaryOp):
            v = ev(n.operand)
            return (not v) if isinstance(n.op, ast.Not) else -v
        if isinstance(n, ast.BinOp):
            return _BIN[type(n.op)](ev(n.left), ev(n.right))
        if isinstance(n, ast.BoolOp):
            vals = [ev(x) for x in n.values]
            return all(vals) if isinstance(n.op, ast.And) else any(vals)
        if isinstance(n, ast.Compare):
            left = ev(n.left)
            for op, comp in zip(n.ops, n.comparators, strict=True):
                right = ev(comp)
                if not _CMP[type(op)](left, right):
                    return False
                left = right
            return True
        if isinstance(n, ast.Call):
            return ev(n.func)(*[ev(a) for a in n.args])
        raise ValueError(type(n).__name__)

    return ev(tree)
