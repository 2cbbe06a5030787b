"""The import layers of docs/architecture.md hold (every import parsed with ast, no import).

- the core (``src/his``) imports nothing of the ROS glue, the node packages or ROS itself;
- no node package imports another node package;
- only the CLI imports the CLI (analysis code does not live there);
- no private name (``_x``) is imported from another module;
- no import cycle between first-party modules (function-local imports included: a local
  import does not hide a cycle);
- a function-local import defers a heavy optional dependency (or is a CLI sub-command
  deferring its implementation, or sits in a ``try: ... except ImportError``).
"""

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ROOTS = {'his': REPO / 'src', 'his_ros': REPO / 'his_ros',
         'his_plant_node': REPO / 'his_plant_node', 'his_mem_node': REPO / 'his_mem_node',
         'his_controller_node': REPO / 'his_controller_node',
         'rig_bridge_node': REPO / 'rig_bridge_node'}
NODE_PACKAGES = ('his_plant_node', 'his_mem_node', 'his_controller_node', 'rig_bridge_node')
ROS = ('rclpy', 'his_msgs', 'rosgraph_msgs', 'builtin_interfaces', 'rcl_interfaces',
       'diagnostic_msgs', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'rosidl_runtime_py')
#: Third-party packages whose import a function may defer: optional or slow to import.
HEAVY = ('matplotlib', 'sklearn', 'cvxpy', 'control', 'slycot', 'clarabel', 'rosbags', 'mcap',
         'mcap_ros2', 'nidaqmx', 'can', 'cantools', 'tqdm', 'scipy',
         # optional: the live view (foxglove SDK, its protocol client) and the sweep engine
         'foxglove', 'websockets', 'google', 'dask', 'distributed', 'pyarrow') + ROS


def _modules():
    out = {}
    for pkg, root in ROOTS.items():
        for f in sorted((root / pkg).rglob('*.py')):
            parts = list(f.relative_to(root).with_suffix('').parts)
            if parts[-1] == '__init__':
                parts = parts[:-1]
            out['.'.join(parts)] = ast.parse(f.read_text(), str(f))
    return out


MODULES = _modules()


def _imports(name, tree):
    """(target module, imported name or None, lineno, local, guarded) of every import."""
    parents = {c: p for p in ast.walk(tree) for c in ast.iter_child_nodes(p)}

    def context(node):
        local = guarded = False
        p = parents.get(node)
        while p is not None:
            if isinstance(p, (ast.FunctionDef, ast.AsyncFunctionDef)):
                local = True
            if isinstance(p, ast.Try) and any(
                    'ImportError' in ast.dump(h.type) for h in p.handlers if h.type):
                guarded = True
            p = parents.get(p)
        return local, guarded
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield (a.name, None, node.lineno, *context(node))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                pkg = name.split('.')
                is_pkg = name in MODULES and any(
                    (ROOTS[pkg[0]] / Path(*pkg) / '__init__.py').exists() for _ in [0])
                pkg = pkg if is_pkg else pkg[:-1]
                pkg = pkg[:len(pkg) - node.level + 1]
                base = '.'.join(pkg + ([node.module] if node.module else []))
            for a in node.names:
                sub = f'{base}.{a.name}'
                yield (sub if sub in MODULES else base, a.name, node.lineno, *context(node))


EDGES = {m: list(_imports(m, t)) for m, t in MODULES.items()}


def _top(mod):
    return mod.split('.')[0]


def test_core_imports_no_ros_glue_node_package_or_ros():
    bad = [(m, t, ln) for m, es in EDGES.items() if _top(m) == 'his'
           for t, _, ln, _, _ in es if _top(t) in set(ROOTS) - {'his'} or _top(t) in ROS]
    assert not bad, bad


def test_no_node_package_imports_another():
    bad = [(m, t, ln) for m, es in EDGES.items() if _top(m) in NODE_PACKAGES
           for t, _, ln, _, _ in es if _top(t) in NODE_PACKAGES and _top(t) != _top(m)]
    assert not bad, bad


def test_only_the_cli_imports_the_cli():
    bad = [(m, t, ln) for m, es in EDGES.items() if not m.startswith('his.cli')
           for t, _, ln, _, _ in es if t == 'his.cli' or t.startswith('his.cli.')]
    assert not bad, bad


def test_no_private_name_is_imported_from_another_module():
    bad = [(m, t, n, ln) for m, es in EDGES.items() for t, n, ln, _, _ in es
           if n and n.startswith('_') and not n.startswith('__') and _top(t) in ROOTS]
    assert not bad, bad


def _graph():
    g = {m: set() for m in MODULES}
    for m, es in EDGES.items():
        for t, _, _, _, _ in es:
            # a submodule importing its own package (``from his.models import x``) is not a
            # cycle: the package is already being imported
            if t in MODULES and t != m and not m.startswith(t + '.'):
                g[m].add(t)
    return g


def _cycles(g):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, n = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))
    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    assert _cycles(_graph()) == []


def test_cycle_finder_finds_a_cycle():
    """The check above can fail: a two-module and a three-module cycle are found."""
    g = {'a': {'b'}, 'b': {'a'}, 'c': {'d'}, 'd': {'e'}, 'e': {'c'}, 'f': {'a'}}
    assert sorted(_cycles(g)) == [['a', 'b'], ['c', 'd', 'e']]


def _heavy(mod, seen=()):
    """A module whose import pulls in a :data:`HEAVY` package at module level (its own
    imports or its parent packages', which Python imports first)."""
    if _top(mod) in HEAVY:
        return True
    if mod not in MODULES or mod in seen:
        return False
    parent = mod.rpartition('.')[0]
    if parent and parent in MODULES and _heavy(parent, seen + (mod,)):
        return True
    return any(_heavy(t, seen + (mod,)) for t, _, _, local, _ in EDGES[mod] if not local)


@pytest.mark.parametrize('package', sorted(ROOTS))
def test_function_local_imports_only_defer_heavy_dependencies(package):
    bad = []
    for m, es in EDGES.items():
        if _top(m) != package or m.startswith('his.cli'):
            continue
        ros_side = _top(m) != 'his'
        for t, _, ln, local, guarded in es:
            if not local or guarded:
                continue
            if _heavy(t) and not (ros_side and _top(t) in ROS + tuple(ROOTS)):
                continue
            bad.append(f'{m}:{ln} imports {t}')
    assert not bad, bad
