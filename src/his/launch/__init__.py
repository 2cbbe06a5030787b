"""``his launch``: run a stack of ROS 2 nodes from a YAML description.

A stand-in for ``ros2 launch`` (the PyPI ROS wheels ship no launch system):
:func:`load_stack` reads and validates the description, :func:`run_stack`
starts the nodes in order as supervised processes and stops them in order.
"""

from his.launch.processes import ProcessSupervisor, run_stack
from his.launch.stack import (
    NodeSpec,
    Stack,
    apply_overrides,
    load_stack,
    node_command,
    parse_stack,
    resolve_executable,
)

__all__ = [
    'NodeSpec', 'Stack', 'ProcessSupervisor', 'apply_overrides', 'load_stack', 'node_command',
    'parse_stack', 'resolve_executable', 'run_stack',
]
