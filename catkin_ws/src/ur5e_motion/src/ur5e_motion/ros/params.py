"""Private parameters read once, with their type checked and a clear error (STYLE 5).

    p = PrivateParams()
    rate = p.get("rate", 15.0, float)      # ~rate, a float; a string there is an error that says so
"""
from __future__ import annotations

from typing import Any, Callable, Optional

import rospy


class ParameterError(ValueError):
    """A private parameter is there but cannot be what the node needs."""


class PrivateParams:
    """Reads the node's private parameters (~name) and remembers what it read (for the log)."""

    def __init__(self, node: str = ""):
        self.node = node or rospy.get_name()
        self.read = {}

    def get(self, name: str, default: Any, kind: Optional[Callable] = None) -> Any:
        """~name, else `default`; converted with `kind` (float, int, bool, str) when given."""
        value = rospy.get_param("~" + name, default)
        if kind is not None and value is not None:
            if kind is bool and not isinstance(value, bool):
                raise ParameterError(f"{self.node}: parameter ~{name} must be true or false, got {value!r}")
            try:
                value = kind(value)
            except (TypeError, ValueError) as e:
                raise ParameterError(f"{self.node}: parameter ~{name} must be a {kind.__name__}, got {value!r}") from e
        self.read[name] = value
        return value

    def __call__(self, name: str, default: Any, kind: Optional[Callable] = None) -> Any:
        return self.get(name, default, kind)
