"""The layout's rules, read from the code (the import graph of ``src/``, every ``import`` at module and function
level, from the AST): the core is the core, synthesis stays off the robot, the command line's lab stays out of
what robots and taggers run, and no package's modules import each other in a circle.

- ``movement_common`` (the runtime core every node installs) imports no workspace package and no ``rclpy``;
- ``movement_synthesis`` (data synthesis for tests, benchmarks, ``make-bag``) imports only the core;
- only ``movrec`` imports ``movrec``; ``movrec.tagging`` never imports ``movrec.lab``; neither imports a ROS
  node module or ``rclpy`` (they call the pure functions the nodes call);
- no import circle inside any package (module-level and function-level imports alike: an import moved into a
  function still makes the two modules need each other; only ``if TYPE_CHECKING:`` imports, for annotations,
  are left out);
- every import of a workspace module names a module that exists;
- at most 8 modules directly in ``movrec/movrec`` (the rest in ``commands``, ``launch``, ``tagging``, ``lab``),
  and no module name twice in ``movrec``.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'
CORE = 'movement_common'
SYNTHESIS = 'movement_synthesis'
MAX_MOVREC_TOP_MODULES = 8


def workspace_packages() -> dict[str, Path]:
    """Python package name -> its directory, for every package of ``src/`` (ament_python packages)."""
    out = {}
    for manifest in sorted(SRC.glob('*/package.xml')):
        for init in sorted(manifest.parent.glob('*/__init__.py')):
            if init.parent.name not in ('test',) and 'egg-info' not in init.parent.name:
                out[init.parent.name] = init.parent
    return out


def module_name(path: Path, pkg_dir: Path) -> str:
    rel = path.relative_to(pkg_dir.parent).with_suffix('')
    parts = list(rel.parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def modules_of(pkg_dir: Path) -> dict[str, Path]:
    return {module_name(p, pkg_dir): p for p in sorted(pkg_dir.rglob('*.py'))}


def _is_type_checking_block(node: ast.AST) -> bool:
    """``if TYPE_CHECKING:``: imports for annotations only, never executed (``from __future__ import
    annotations`` everywhere), so they cannot make a circle at run time."""
    return isinstance(node, ast.If) and (getattr(node.test, 'id', None) == 'TYPE_CHECKING'
                                         or getattr(node.test, 'attr', None) == 'TYPE_CHECKING')


def imports_of(path: Path, module: str, known: set[str]) -> list[tuple[str, int]]:
    """(imported module, line) for every import in the file; ``from a import b`` names ``a.b`` when that is a
    module of the workspace, else ``a``."""
    is_package = path.name == '__init__.py'
    package = module if is_package else module.rpartition('.')[0]
    tree = ast.parse(path.read_text(), str(path))
    typing_only = {id(n) for block in ast.walk(tree) if _is_type_checking_block(block)
                   for stmt in block.body for n in ast.walk(stmt)}
    out = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')
                base = base[:len(base) - (node.level - 1)]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ''
            for a in node.names:
                sub = f'{target}.{a.name}'
                out.append((sub if sub in known else target, node.lineno))
    return out


def import_graph() -> dict[str, dict[str, list[tuple[str, int]]]]:
    """package -> {module: [(imported module, line), ...]} for the code of every workspace package (its
    ``test/`` directory included: a package's tests may use only what the package may)."""
    packages = workspace_packages()
    known: set[str] = set()
    files: dict[str, dict[str, Path]] = {}
    for name, d in packages.items():
        files[name] = modules_of(d)
        tests = d.parent / 'test'
        if tests.is_dir():
            files[name] |= {f'{name}/test/{p.stem}': p for p in sorted(tests.rglob('*.py'))}
        known |= set(files[name])
    graph = {}
    for name, mods in files.items():
        graph[name] = {}
        for mod, path in mods.items():
            context = mod if '/' not in mod else name  # tests import absolutely
            graph[name][mod] = imports_of(path, context, known)
    return graph


def top(name: str) -> str:
    return name.split('.')[0]


def violations(graph, rule) -> list[str]:
    return [f'{mod} imports {target} (line {line})'
            for pkg, mods in graph.items() for mod, imps in mods.items() for target, line in imps
            if rule(pkg, mod, target)]


@pytest.fixture(scope='module')
def graph():
    return import_graph()


def test_the_core_imports_no_workspace_package_and_no_rclpy(graph):
    others = set(workspace_packages()) - {CORE}
    bad = violations(graph, lambda pkg, mod, t: pkg == CORE and (top(t) in others or top(t) == 'rclpy'))
    assert bad == []


def test_synthesis_imports_only_the_core(graph):
    assert SYNTHESIS in graph, 'data synthesis has a package of its own, off the runtime core'
    others = set(workspace_packages()) - {CORE, SYNTHESIS}
    bad = violations(graph, lambda pkg, mod, t: pkg == SYNTHESIS and (top(t) in others or top(t) == 'rclpy'))
    assert bad == []


def test_only_movrec_imports_movrec(graph):
    assert violations(graph, lambda pkg, mod, t: pkg != 'movrec' and top(t) == 'movrec') == []


def test_tagging_never_imports_the_lab(graph):
    assert {'movrec.tagging', 'movrec.lab'} <= set(graph['movrec'])
    bad = violations(graph, lambda pkg, mod, t: mod.startswith('movrec.tagging') and t.startswith('movrec.lab'))
    assert bad == []


def is_node_module(name: str) -> bool:
    """A ROS node's module (``<pkg>.node``, ``movement_ros.recognizer_node``, ...) or rclpy itself."""
    last = name.rsplit('.', 1)[-1]
    return top(name) == 'rclpy' or last == 'node' or last.endswith('_node')


def test_the_lab_and_tagging_run_the_nodes_code_without_ros(graph):
    """Offline evaluation and tagging call the same pure functions the nodes call, never a node module."""
    bad = violations(graph, lambda pkg, mod, t: mod.startswith(('movrec.lab', 'movrec.tagging'))
                     and is_node_module(t))
    assert bad == []


def test_every_import_of_a_workspace_module_names_one_that_exists(graph):
    """A module moved or renamed leaves no import behind that names its old place: a function-level one
    fails only when its function runs (``movrec.lab.real_eval.live`` imported ``movrec.lab.cli`` after the
    layout moved ``real_eval`` into ``lab``)."""
    packages = workspace_packages()
    modules = {m for d in packages.values() for m in modules_of(d)}
    bad = violations(graph, lambda pkg, mod, t: top(t) in packages and t not in modules)
    assert bad == []


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out = []
    counter = 0
    for start in sorted(edges):
        if start in index:
            continue
        work = [(start, iter(sorted(edges.get(start, ()))))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(edges.get(child, ())))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        m = stack.pop()
                        on_stack.discard(m)
                        comp.append(m)
                        if m == node:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_cycles_finds_a_circle_and_nothing_else():
    assert cycles({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': {'a'}}) == [['a', 'b', 'c']]
    assert cycles({'a': {'b'}, 'b': set()}) == []


def test_no_import_circle_in_any_package(graph):
    found = {}
    for pkg, mods in graph.items():
        edges: dict[str, set[str]] = defaultdict(set)
        for mod, imps in mods.items():
            edges[mod] |= {t for t, _ in imps if t in mods and t != mod}
        if circles := cycles(edges):
            found[pkg] = circles
    assert found == {}


def test_movrec_keeps_at_most_eight_modules_at_its_top_and_no_name_twice():
    pkg = workspace_packages()['movrec']
    top_modules = sorted(p.name for p in pkg.glob('*.py'))
    assert len(top_modules) <= MAX_MOVREC_TOP_MODULES, top_modules
    names = defaultdict(list)
    for p in pkg.rglob('*.py'):
        if p.name != '__init__.py':
            names[p.stem].append(str(p.relative_to(pkg)))
    assert {n: ps for n, ps in names.items() if len(ps) > 1} == {}
