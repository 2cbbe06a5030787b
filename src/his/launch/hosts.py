"""Hosts of a stack: which machine runs which node (``hosts:`` of a stack file).

A stack file may map host names to the nodes each host runs, so one file describes a
whole installation over DDS (docs/deployment.md)::

    hosts:                          # optional; host name -> its nodes, in any order
      rig: [plant]                  # the rig PC (or the plant standing in for the rig)
      control: [mem, supervisor, controller]
      operator: [recorder]

``his launch STACK.yaml --host control`` then starts only that host's nodes, in the
order of ``nodes:``. With a ``hosts:`` mapping every node is on exactly one host: a node
on no host, a node on two hosts, a host naming a node the stack does not have, or
``--host`` naming a host the mapping does not have is a :class:`StackError` that names
it. Host names are labels of the stack file (letters, digits, ``-``, ``_``), not network
names: addresses live in the DDS settings of each machine.
"""

import dataclasses
import re

from his.errors import StackError

_HOST_RE = re.compile(r'^[A-Za-z0-9][A-Za-z0-9_-]*$')


def parse_hosts(raw, node_names, source):
    """Validate a ``hosts:`` mapping against the stack's node names.

    Parameters
    ----------
    raw : dict or None
        ``{host: [node, ...]}`` as read from YAML.
    node_names : sequence of str
        The stack's nodes, in order.
    source : str
        Name used in error messages.

    Returns
    -------
    dict
        ``{host: tuple of node names}`` in the order of ``node_names``; ``{}`` when
        ``raw`` is None.

    Raises
    ------
    StackError
        Malformed mapping, bad host name, unknown node, a node on two hosts, nodes on
        no host.
    """
    if raw is None:
        return {}
    where = f'{source}: hosts'
    if not isinstance(raw, dict) or not raw:
        raise StackError(f'{where}: expected a non-empty mapping host -> list of node names, '
                         f'got {raw!r}')
    owner = {}
    for host, nodes in raw.items():
        if not isinstance(host, str) or not _HOST_RE.match(host):
            raise StackError(f'{where}: host name {host!r} must be letters, digits, "-" or "_"')
        if isinstance(nodes, str):
            nodes = [nodes]
        if not isinstance(nodes, list) or not all(isinstance(n, str) for n in nodes):
            raise StackError(f'{where}.{host}: expected a list of node names, got {nodes!r}')
        for node in nodes:
            if node not in node_names:
                raise StackError(f"{where}.{host}: unknown node {node!r}; the stack's nodes: "
                                 f'{list(node_names)}')
            if node in owner:
                raise StackError(f'{where}: node {node!r} is on two hosts, {owner[node]!r} and '
                                 f'{host!r}; a node runs on exactly one host')
            owner[node] = host
    missing = [n for n in node_names if n not in owner]
    if missing:
        raise StackError(f'{where}: node(s) {missing} are on no host; list every node under '
                         f'one of the hosts {list(raw)}')
    return {host: tuple(n for n in node_names if owner[n] == host) for host in raw}


def for_host(stack, host):
    """The part of ``stack`` that runs on ``host`` (a :class:`Stack` with only its nodes).

    Raises
    ------
    StackError
        If the stack has no ``hosts:`` mapping or no host called ``host``.
    """
    if not stack.hosts:
        raise StackError(f'stack {stack.name!r} has no hosts: mapping; --host {host!r} needs '
                         f'one (docs/deployment.md)')
    if host not in stack.hosts:
        raise StackError(f'stack {stack.name!r} has no host {host!r}; hosts: '
                         f'{list(stack.hosts)}')
    names = set(stack.hosts[host])
    return dataclasses.replace(stack, nodes=tuple(n for n in stack.nodes if n.name in names),
                               hosts={host: stack.hosts[host]})
