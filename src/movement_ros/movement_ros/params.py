"""Declare node parameters with descriptors (description, range, read-only) from one table per node.

Ranges are enforced by rclpy both at start-up (``--ros-args -p`` and YAML
``--params-file``) and on later ``set_parameters`` calls, whose refusal names
the range. :func:`declare_all` turns a start-up refusal into one clear
:class:`ParameterRangeError` naming the parameter, its value and its range.
Parameters declared with ``read_only=False`` can be tuned on a running node;
:func:`on_set_parameters` checks and applies such changes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter


class ParameterRangeError(ValueError):
    """A parameter given at start-up is outside its declared range or choices."""


@dataclass(frozen=True)
class Param:
    name: str
    default: Any
    description: str
    range: tuple[float, float] | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = True

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.choices:
            d.additional_constraints = 'one of: ' + ', '.join(self.choices)
        if self.range is not None:
            lo, hi = self.range
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
            elif isinstance(self.default, float):
                d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        return d


def declare_all(node: Node, params: tuple[Param, ...] | list[Param],
                defaults: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Declare every parameter and return their values; raise :class:`ParameterRangeError` when out of range.

    ``defaults`` replace the parameters' own defaults (the node's overrides still win): how the nodes of a group
    process take a common section's values (:mod:`motion_detector.group`)."""
    values: dict[str, Any] = {}
    for p in params:
        try:
            if defaults is not None and p.name in defaults and defaults[p.name] != []:
                value = node.declare_parameter(p.name, defaults[p.name], p.descriptor()).value
            elif isinstance(p.default, Parameter.Type):  # typed, no default (e.g. an empty string array)
                node.declare_parameter(p.name, p.default, p.descriptor())
                try:
                    value = node.get_parameter(p.name).value
                except ParameterUninitializedException:
                    value = []
            else:
                value = node.declare_parameter(p.name, p.default, p.descriptor()).value
        except InvalidParameterValueException as exc:
            raise ParameterRangeError(f'parameter {p.name!r} refused: {_range_text(p)} ({exc})') from None
        if value is None:
            value = []
        if p.choices and value not in p.choices:
            raise ParameterRangeError(
                f'parameter {p.name!r} refused: {value!r} is not one of {", ".join(p.choices)}')
        values[p.name] = value
    return values


def _range_text(p: Param) -> str:
    if p.range is not None:
        return f'allowed range [{p.range[0]}, {p.range[1]}]'
    return 'invalid value'


def on_set_parameters(node: Node, params: tuple[Param, ...] | list[Param],
                      apply: Callable[[dict[str, Any]], str | None]) -> None:
    """Let the node's writable parameters (``read_only=False``) change at run time, checked before they change.

    rclpy has already checked the descriptor (read-only flag, range) when the callback runs; this adds the
    choices and ``apply(changes)``, which takes effect and returns None, or returns why the set is refused
    (nothing changes then). Accepted values are also written into ``node.p``.
    """
    from rcl_interfaces.msg import SetParametersResult

    table = {p.name: p for p in params}

    def callback(changes: list[Parameter]) -> SetParametersResult:
        new: dict[str, Any] = {}
        for c in changes:
            p = table.get(c.name)
            if p is None:
                continue  # use_sim_time and the like: rclpy's own
            if p.choices and c.value not in p.choices:
                return SetParametersResult(successful=False,
                                           reason=f'{c.name}: {c.value!r} is not one of {", ".join(p.choices)}')
            new[c.name] = c.value
        if not new:
            return SetParametersResult(successful=True)
        why = apply(new)
        if why:
            return SetParametersResult(successful=False, reason=why)
        node.p.update(new)
        node.get_logger().info('parameters changed: ' + ', '.join(f'{k}={v!r}' for k, v in new.items()))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(callback)
