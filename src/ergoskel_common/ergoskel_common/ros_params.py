"""A stage's parameters as declared ROS 2 parameters of its node (rclpy glue).

Each field of the stage's config class becomes a parameter with a
``ParameterDescriptor``: the description carries the unit, floats get a
``floating_point_range`` and integers an ``integer_range``, and read-only
fields are read-only. A change
(``ros2 param set``) is validated whole by the same :func:`build` the replay
uses; a refused value returns its reason to the caller and changes nothing,
an accepted one takes effect on the next sample.
"""

from __future__ import annotations

from collections.abc import Callable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, \
    SetParametersResult

from .params import ParamError, build, infos


def plain(value):
    """rclpy gives arrays as array.array; the stage configs take tuples."""
    if hasattr(value, '__len__') and not isinstance(value, str):
        return tuple(value)
    return value


class StageParameters:
    """Declares ``cls``'s parameters on ``node``; ``config`` is always a valid instance."""

    def __init__(self, node, cls: type, on_change: Callable | None = None) -> None:
        self._cls = cls
        self._on_change = on_change
        self._names = set()
        for info in infos(cls):
            desc = ParameterDescriptor(description=info.description, read_only=info.read_only)
            if isinstance(info.default, float) and info.low is not None:
                desc.floating_point_range = [FloatingPointRange(
                    from_value=float(info.low), to_value=float(info.high), step=0.0)]
            elif isinstance(info.default, int) and not isinstance(info.default, bool) \
                    and info.low is not None:
                desc.integer_range = [IntegerRange(
                    from_value=int(info.low), to_value=int(info.high), step=1)]
            elif isinstance(info.default, tuple) and info.low is not None:
                desc.additional_constraints = f'each element in [{info.low:g}, {info.high:g}]'
            default = list(info.default) if isinstance(info.default, tuple) else info.default
            node.declare_parameter(info.name, default, desc)
            self._names.add(info.name)
        values = {n: plain(node.get_parameter(n).value) for n in self._names}
        self.config = build(cls, values)  # a bad parameter file stops the node here
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, params) -> SetParametersResult:
        values = {p.name: plain(p.value) for p in params if p.name in self._names}
        if not values:
            return SetParametersResult(successful=True)
        try:
            new = build(self._cls, values, self.config)
        except ParamError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.config = new
        if self._on_change is not None:
            self._on_change(new)
        return SetParametersResult(successful=True)
