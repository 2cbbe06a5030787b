"""The processes of a stack: one per node, or one per ``container:`` group of nodes.

Nodes of a stack that name the same ``container`` run in one ``his_ros container`` process
(:mod:`his_ros.container`): one executor, in-process delivery between them, DDS to
everything else. Each keeps its own command line (name, namespace, params files,
overrides, remappings), so removing the ``container:`` keys runs the same nodes one per
process again. The group starts at the position of its first node.

A group's process is supervised like a node (:mod:`his.launch.processes`): its name is the
container name, it ends the stack if any member has ``ends_stack``, its stop grace is the
longest of its members' ``stop_timeout_s``, its start delay the first member's
``start_delay_s``, its environment the union of the members' ``env`` (a variable the
members set differently is an error).
"""

import dataclasses

from his.errors import StackError
from his.launch.stack import NodeSpec, node_command, resolve_executable

#: The executable that runs a group (package his_ros).
CONTAINER = ('his_ros', 'container')


def _ros_args(argv):
    """The items of a node command line from its ``--ros-args`` on."""
    return argv[argv.index('--ros-args'):]


def _group_spec(name, members):
    env = {}
    for m in members:
        for key, value in m.env.items():
            if env.setdefault(key, value) != value:
                raise StackError(f'container {name!r}: nodes set env {key} differently '
                                 f'({env[key]!r} and {value!r}); one process has one '
                                 f'environment')
    return NodeSpec(name=name, package=CONTAINER[0], executable=CONTAINER[1],
                    ends_stack=any(m.ends_stack for m in members), env=env,
                    stop_timeout_s=max(m.stop_timeout_s for m in members),
                    start_delay_s=members[0].start_delay_s, container=name)


def container_command(stack, members, prefixes=None):
    """The command line of a group: ``container --node PKG/EXE <node args> ...``."""
    argv = [str(resolve_executable(*CONTAINER, prefixes))]
    for m in members:
        node_argv = node_command(stack, m, prefixes)    # also checks the node's executable
        argv += ['--node', f'{m.package}/{m.executable}', *m.args, *_ros_args(node_argv)]
    return argv


def launch_units(stack, prefixes=None):
    """The processes of ``stack`` in start order, as ``[(spec, argv, members)]``.

    ``spec`` is the node's NodeSpec (alone) or the group's (:func:`_group_spec`),
    ``members`` the NodeSpecs it runs.

    Raises
    ------
    StackError
        A container name that is also a node name, a group split by the ``hosts:`` map,
        conflicting env, or an executable that cannot be found.
    """
    names = {n.name for n in stack.nodes}
    groups = {}
    for node in stack.nodes:
        if node.container is not None:
            if node.container in names:
                raise StackError(f'container {node.container!r} has the name of a node; '
                                 f'name the process differently')
            groups.setdefault(node.container, []).append(node)
    for name, members in groups.items():
        hosts = {h for h, nodes in stack.hosts.items() for m in members if m.name in nodes}
        if len(hosts) > 1:
            raise StackError(f'container {name!r}: its nodes are placed on several hosts '
                             f'{sorted(hosts)}; one process runs on one host')
    units, done = [], set()
    for node in stack.nodes:
        if node.container is None:
            units.append((node, node_command(stack, node, prefixes), (node,)))
        elif node.container not in done:
            done.add(node.container)
            members = groups[node.container]
            units.append((_group_spec(node.container, members),
                          container_command(stack, members, prefixes), tuple(members)))
    return units


def without_containers(stack):
    """``stack`` with every node in a process of its own (the ``container:`` keys cleared)."""
    return dataclasses.replace(stack, nodes=tuple(
        dataclasses.replace(n, container=None) for n in stack.nodes))
