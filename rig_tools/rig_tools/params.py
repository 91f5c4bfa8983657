"""Typed ROS parameter declaration with ranges, and one clear error for a bad value.

Every helper declares the parameter with a description and (for numbers) a range the
parameter server enforces; a bad value raises :class:`ConfigError` naming the parameter, the
value and the allowed range, which a node's ``main`` turns into one log line and exit code 2.
"""

from __future__ import annotations

from collections.abc import Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

#: Exit code of a node stopped by a bad configuration.
EXIT_CONFIG = 2


class ConfigError(ValueError):
    """A parameter has a value outside its allowed range or set."""


def _override(node: Node, name: str) -> object:
    param = node._parameter_overrides.get(name)  # the value given on the command line or file
    return None if param is None else param.value


def declare_float(
    node: Node, name: str, default: float, description: str, *, low: float, high: float
) -> float:
    descriptor = ParameterDescriptor(
        description=description,
        floating_point_range=[FloatingPointRange(from_value=low, to_value=high)],
    )
    try:
        value = node.declare_parameter(name, float(default), descriptor).value
    except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
        raise ConfigError(
            f"parameter {name} = {_override(node, name)!r} is out of range: {low} ... {high}"
        ) from exc
    return float(value)


def declare_int(
    node: Node, name: str, default: int, description: str, *, low: int, high: int
) -> int:
    descriptor = ParameterDescriptor(
        description=description,
        integer_range=[IntegerRange(from_value=low, to_value=high, step=1)],
    )
    try:
        value = node.declare_parameter(name, int(default), descriptor).value
    except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
        raise ConfigError(
            f"parameter {name} = {_override(node, name)!r} is out of range: "
            f"integer {low} ... {high}"
        ) from exc
    return int(value)


def declare_bool(node: Node, name: str, default: bool, description: str) -> bool:
    try:
        value = node.declare_parameter(
            name, bool(default), ParameterDescriptor(description=description)
        ).value
    except InvalidParameterTypeException as exc:
        raise ConfigError(
            f"parameter {name} = {_override(node, name)!r} is out of range: true or false"
        ) from exc
    return bool(value)


def declare_str(
    node: Node,
    name: str,
    default: str,
    description: str,
    *,
    choices: Sequence[str] | None = None,
) -> str:
    try:
        value = node.declare_parameter(
            name, str(default), ParameterDescriptor(description=description)
        ).value
    except InvalidParameterTypeException as exc:
        raise ConfigError(
            f"parameter {name} = {_override(node, name)!r} is out of range: a string"
        ) from exc
    if choices is not None and value not in choices:
        raise ConfigError(
            f"parameter {name} = {value!r} is out of range: one of {', '.join(choices)}"
        )
    return str(value)


def declare_str_list(
    node: Node, name: str, default: Sequence[str], description: str
) -> list[str]:
    """A string-array parameter; an empty default is allowed (declared by type)."""
    descriptor = ParameterDescriptor(description=description)
    try:
        if default:
            value = node.declare_parameter(name, list(default), descriptor).value
        else:
            node.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor)
            try:
                value = node.get_parameter(name).value
            except ParameterUninitializedException:
                value = []
    except InvalidParameterTypeException as exc:
        raise ConfigError(
            f"parameter {name} = {_override(node, name)!r} is out of range: a list of strings"
        ) from exc
    return [str(v) for v in (value or [])]
