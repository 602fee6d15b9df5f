"""A node's parameters declared from the specs (descriptions, units and ranges), and refused with a
reason when a set is invalid."""

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult


def descriptor(spec):
    d = ParameterDescriptor(
        description=f"{spec.description}" + (f" [{spec.units}]" if spec.units else ""), read_only=spec.read_only
    )
    if spec.choices:
        d.additional_constraints = "one of: " + ", ".join(spec.choices)
    if spec.low is not None and spec.high is not None:
        if spec.ros_type == "int":
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=0)]
        elif spec.ros_type == "double":
            d.floating_point_range = [
                FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)
            ]
        else:
            d.additional_constraints = f"each value in [{spec.low}, {spec.high}]"
    return d


class ParameterTable:
    """Declares a node's parameters from specs and refuses invalid sets with a reason.

    rclpy enforces the ranges of scalar parameters itself; this adds finiteness, array
    lengths and ranges, choices, and a node-specific cross-check (``extra_check``), all applied
    to the start-up values and to every later set.
    Accepted changes reach ``on_change`` after they are applied (post-set callback).
    """

    def __init__(self, node, specs, on_change=None, extra_check=None):
        self.node = node
        self.specs = {s.name: s for s in specs}
        self.extra_check = extra_check
        self.change_check = None  # called with the proposed values of a set after start-up
        for s in specs:
            node.declare_parameter(s.name, s.default, descriptor(s))
        # Validate what the overrides put in at start-up too: refuse to start on bad values.
        for s in specs:
            reason = s.validate(self.get(s.name))
            if reason:
                raise ValueError(f"parameter {reason}")
        reason = extra_check(self.values()) if extra_check is not None else None
        if reason:
            raise ValueError(f"parameter {reason}")
        node.add_on_set_parameters_callback(self._on_set)
        if on_change is not None:
            node.add_post_set_parameters_callback(lambda params: on_change({p.name: p.value for p in params}))

    def get(self, name):
        v = self.node.get_parameter(name).value
        return list(v) if self.specs[name].ros_type == "double[]" else v

    def values(self):
        return {n: self.get(n) for n in self.specs}

    def _on_set(self, params):
        proposed = {}
        for p in params:
            spec = self.specs.get(p.name)
            if spec is None:
                continue  # use_sim_time and friends
            value = list(p.value) if spec.ros_type == "double[]" and p.value is not None else p.value
            reason = spec.validate(value)
            if reason:
                self.node.get_logger().warning(f"refused parameter change: {reason}")
                return SetParametersResult(successful=False, reason=reason)
            proposed[p.name] = value
        if self.change_check is not None and proposed:  # a rule on the change itself, not the result
            reason = self.change_check(proposed)
            if reason:
                self.node.get_logger().warning(f"refused parameter change: {reason}")
                return SetParametersResult(successful=False, reason=reason)
        if self.extra_check is not None and proposed:
            reason = self.extra_check({**self.values(), **proposed})
            if reason:
                self.node.get_logger().warning(f"refused parameter change: {reason}")
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)
