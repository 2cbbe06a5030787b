"""Node parameter specs without ROS: one :class:`Param` per parameter, grouped by prefix.

A spec is plain data (name, default, type, description with unit, range, choices), so the
core can own the parameter schema of one of its objects (for example the rig excitation,
:mod:`his.rig.excitation_params`) and the defaults of the objects it builds, and the ROS
glue (:func:`his_ros.params.declare`) turns the same specs into declared, checked node
parameters.
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class Param:
    """One parameter: name, default, type, description (with unit), optional checks."""

    name: str
    default: object
    type: object
    description: str
    min: float = None
    max: float = None
    choices: tuple = None
    read_only: bool = True

    def check(self, value):
        """Return an error text, or '' if the value is acceptable."""
        want = {bool: bool, int: int, float: (int, float), str: str}.get(self.type)
        if want is not None and (not isinstance(value, want)
                                 or (self.type is not bool and isinstance(value, bool))):
            return (f'{self.name} = {value!r} is a {type(value).__name__}; expected '
                    f'{self.type.__name__}')
        if self.choices is not None and value not in self.choices:
            return f'{self.name} = {value!r} must be one of {list(self.choices)}'
        vals = value if isinstance(value, (list, tuple)) else [value]
        if self.type in (int, float, 'float[]', 'int[]'):
            for v in vals:
                if v != v or v in (float('inf'), float('-inf')):
                    return f'{self.name} = {value!r} must be finite'
                if self.min is not None and v < self.min:
                    return f'{self.name} = {value!r} must be >= {self.min}'
                if self.max is not None and v > self.max:
                    return f'{self.name} = {value!r} must be <= {self.max}'
        return ''


def group(values, prefix):
    """The ``prefix.*`` entries of a parameter dict, with the prefix stripped."""
    cut = len(prefix) + 1
    return {k[cut:]: v for k, v in values.items() if k.startswith(prefix + '.')}
