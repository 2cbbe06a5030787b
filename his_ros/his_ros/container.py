"""container: several HIS nodes in one process, one executor, in-process delivery.

rclpy has no component container (rclcpp's ``component_container`` loads C++ nodes only),
so this is ours. Usage (what ``his launch`` writes for the nodes of a stack that share a
``container:`` name; every segment is the command line the node would have alone)::

    container [--ros-args ...] \\
        --node his_plant_node/plant_node --ros-args -r __node:=plant --params-file P.yaml \\
        --node his_mem_node/mem_node --ros-args -r __node:=mem --params-file P.yaml ...

Each ``--node PACKAGE/EXECUTABLE`` names a node executable as ``ros2 run`` does; the class
is the ``NODE`` attribute of the module its console script runs. Every node keeps its own
name, namespace, parameters (only its segment's ``--params-file`` / ``-p`` apply to it),
topics, services and /diagnostics, so the same nodes can run one per process or on other
hosts without a change. Between the nodes of the container, messages go in-process
(:mod:`his_ros.composition`); to and from other processes, over DDS.

One executor (the first node's ``executor`` parameter, else $HIS_EXECUTOR, else 'events')
serves every node. At most one node may drive its own loop (``spin_step``: the plant, a
rig bridge, a bag player); the loop calls it, then every other node's ``poll()``. The
process runs with the strictest real-time placement its nodes ask for (highest
``sched_priority``, smallest ``cpu_dma_latency_us``, the first ``cpu_affinity`` set).
SIGINT/SIGTERM or a node's stop request stops all nodes: each node's ``finish`` runs in
start order (the plant's final RunStatus before the recorder drains and closes its bag).
Exit code: 2 for invalid parameters or an invalid command line, else the largest node
exit code.
"""

import importlib
import sys
import time
from importlib.metadata import entry_points

from his.errors import HisError, ParameterError
from his.launch.ros_params import check_ros_args
from his_ros.composition import LocalBus, building
from his_ros.diagnostics import NodeDiagnostics
from his_ros.params import check_overrides
from his_ros.runner import serve

#: s, period of the check for outside publishers on in-process topics
FOREIGN_CHECK_S = 2.0
#: CpuLedger name of the executor's own work in a container without a driver node
EXECUTOR = '(executor)'
#: s, period of the per-node CPU figures on /diagnostics (before each publication)
CPU_REPORT_S = 0.5
USAGE = ('usage: container [--ros-args ...] --node PACKAGE/EXECUTABLE [--ros-args ...] '
         '[--node ...]')


def split_command_line(argv):
    """``argv`` -> (container args, [(package, executable, node args)]).

    Raises
    ------
    ParameterError
        No ``--node``, or a ``--node`` without ``PACKAGE/EXECUTABLE``.
    """
    head, segments, i = [argv[0] if argv else 'container'], [], 1
    current = head
    while i < len(argv):
        if argv[i] == '--node':
            if i + 1 >= len(argv) or argv[i + 1].count('/') != 1:
                raise ParameterError(f'--node needs PACKAGE/EXECUTABLE; {USAGE}')
            package, executable = argv[i + 1].split('/')
            current = [executable]
            segments.append((package, executable, current))
            i += 2
            continue
        current.append(argv[i])
        i += 1
    if not segments:
        raise ParameterError(f'no --node given; {USAGE}')
    return head, segments


def node_class(package, executable):
    """The ``NODE`` class of the module behind ``package``'s console script ``executable``.

    Raises
    ------
    ParameterError
        No such executable, or its module has no ``NODE`` (not composable).
    """
    want = package.replace('-', '_')
    for ep in entry_points(group='console_scripts'):
        if ep.name == executable and ep.dist is not None and \
                ep.dist.name.replace('-', '_') == want:
            module = importlib.import_module(ep.value.split(':')[0])
            cls = getattr(module, 'NODE', None)
            if cls is None:
                raise ParameterError(f'{package}/{executable} ({module.__name__}) defines no '
                                     f'NODE class: it cannot run in a container')
            return cls
    raise ParameterError(f'no executable {executable!r} in package {package!r} '
                         f'(console_scripts of the installed packages)')


class Container:
    """The nodes of one process (module docstring)."""

    def __init__(self, segments, stop):
        self.bus = LocalBus()
        self.stop = stop
        self.nodes = []
        try:
            for package, executable, args in segments:
                cls = node_class(package, executable)
                try:
                    with building(self.bus, args):
                        node = cls(stop)
                    self.nodes.append(node)
                    check_overrides(node)
                except HisError as exc:
                    raise type(exc)(f'{package}/{executable}: {exc}') from None
        except BaseException:
            self.destroy()
            raise
        self.bus.activate()
        drivers = [n for n in self.nodes if getattr(n, 'spin_step', None) is not None
                   and getattr(n, 'poll', None) is None]
        if len(drivers) > 1:
            raise ParameterError(
                f'nodes {[n.get_name() for n in drivers]} each drive their own loop '
                f'(spin_step); a container runs at most one of them')
        self.driver = drivers[0] if drivers else None
        self.pollers = [(n.get_name(), n.poll) for n in self.nodes
                        if getattr(n, 'poll', None) is not None]
        self.diag = getattr(self.nodes[0], 'diag', None)
        self.foreign = set()
        if self.diag is not None:
            self.diag.set_value('container', ','.join(n.get_name() for n in self.nodes))
            self.diag.set_value('in_process_topics', sum(
                1 for w, r in self.bus.topics().values() if w and r))
        self.nodes[0].create_timer(FOREIGN_CHECK_S, self.check_foreign)
        self.nodes[0].create_timer(CPU_REPORT_S, self.report_cpu)

    def executor_kind(self):
        """The first node's ``executor`` parameter, else 'events'."""
        for node in self.nodes:
            if node.has_parameter('executor'):
                return node.get_parameter('executor').value
        return 'events'

    def spin_step(self, executor):
        ledger = self.bus.ledger
        if self.driver is not None:
            ledger.run(self.driver.get_name(), self.driver.spin_step, executor)
        else:
            ledger.run(EXECUTOR, executor.spin_once, 0.01)
        for name, poll in self.pollers:
            ledger.run(name, poll)

    def report_cpu(self):
        """Each node's CPU so far on its /diagnostics (``container_cpu_s``: its callbacks,
        in-process deliveries included; the loop's driver also carries the executor and
        the timers of the others), and on the first node's the process's
        (``process_cpu_s``) and, without a driver, the executor's (``container_executor_cpu_s``:
        waiting, DDS takes, timers)."""
        used = self.bus.ledger.used
        for node in self.nodes:
            diag = getattr(node, 'diag', None)
            if isinstance(diag, NodeDiagnostics):
                diag.set_value('container_cpu_s', f'{used.get(node.get_name(), 0) * 1e-9:.4f}')
        if isinstance(self.diag, NodeDiagnostics):
            self.diag.set_value('process_cpu_s', f'{time.process_time():.4f}')
            if EXECUTOR in used:
                self.diag.set_value('container_executor_cpu_s', f'{used[EXECUTOR] * 1e-9:.4f}')

    def check_foreign(self):
        """Open the topics delivered in-process that got a publisher outside the container
        (his_ros.composition), with a WARN on the first node's /diagnostics
        (``foreign_publishers``, ``opened_topics``)."""
        foreign = self.bus.foreign_publishers(self.nodes[0])
        for topic in foreign:
            self.bus.open_topic(topic)
        if foreign and isinstance(self.diag, NodeDiagnostics):
            self.foreign.update(foreign)
            self.diag.set_value('foreign_publishers', ','.join(sorted(self.foreign)))
            self.diag.count('opened_topics', n=len(foreign), warn=(
                f'publishers outside the container on in-process topics {sorted(foreign)}: '
                f'read through DDS from now on'))

    def finish(self, executor):
        self.report_cpu()
        for node in self.nodes:
            finish = getattr(node, 'finish', None)
            if finish is not None:
                finish(executor)

    def exit_code(self):
        return max(int(getattr(n, 'exit_code', 0)) for n in self.nodes)

    def destroy(self):
        for node in reversed(self.nodes):
            node.destroy_node()


def run_container(argv):
    """Run the container command line ``argv`` (module docstring); return the exit code."""
    try:
        head, segments = split_command_line(argv)
        for _, _exe, args in segments:
            check_ros_args(args, ParameterError)
        check_ros_args(head, ParameterError)
    except HisError as exc:
        print(f'[container] error: {exc}', file=sys.stderr)
        return 2
    return serve(head, lambda stop: Container(segments, stop), lambda unit, exc: 'container')


def main(args=None):
    raise SystemExit(run_container(sys.argv if args is None else args))


if __name__ == '__main__':
    main()
