"""Package dependencies point one way: toe_study <- toe_opt <- gait_analysis.

Checked on the sources' import statements (ast): toe_opt never imports gait_analysis,
toe_study imports neither of them, and nothing imports another package's private names.
"""
import ast
import os

import pytest

from conftest import REPO_ROOT

SRC = os.path.join(REPO_ROOT, 'ros_ws', 'src')
PACKAGES = ('toe_study', 'toe_opt', 'gait_analysis')
FORBIDDEN = {'toe_study': {'toe_opt', 'gait_analysis'}, 'toe_opt': {'gait_analysis'},
             'gait_analysis': set()}


def _imports(package: str):
    """(module file, imported top-level package, imported names) for every import."""
    root = os.path.join(SRC, package, package)
    for dirpath, _, files in os.walk(root):
        for name in files:
            if not name.endswith('.py'):
                continue
            path = os.path.join(dirpath, name)
            tree = ast.parse(open(path, encoding='utf-8').read(), path)
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    for a in node.names:
                        yield path, a.name.split('.')[0], [a.name.split('.')[-1]]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    yield (path, node.module.split('.')[0],
                           [node.module.split('.')[-1]] + [a.name for a in node.names])


@pytest.mark.parametrize('package', PACKAGES)
def test_imports_point_one_way(package):
    bad = [(os.path.relpath(p, SRC), top) for p, top, _ in _imports(package)
           if top in FORBIDDEN[package]]
    assert not bad, bad


@pytest.mark.parametrize('package', PACKAGES)
def test_no_private_names_across_packages(package):
    bad = [(os.path.relpath(p, SRC), names) for p, top, names in _imports(package)
           if top in PACKAGES and top != package
           and any(n.startswith('_') for n in names)]
    assert not bad, bad


# gait_analysis's layers: the shared foundation, then io <- events, and study; the nodes and
# CLIs (top-level modules) may import any of them, no layer imports a node or a CLI
GA_LAYERS = {'foundation': {'foundation'}, 'io': {'foundation', 'io'},
             'events': {'foundation', 'io', 'events'}, 'study': {'foundation', 'study'}}
GA_FOUNDATION = {'gait_event', 'json_safe'}


def _ga_layer(parts: list[str]) -> str:
    """Layer of a gait_analysis module given its path parts below the package."""
    if len(parts) > 1:
        return parts[0]
    return 'foundation' if parts[0] in GA_FOUNDATION else 'top'


def _internal_imports(package: str):
    """(module path parts below the package, target path parts, imported names) for every
    ``from ... import`` of the package's own modules (relative imports resolved); the
    package's ``__init__`` files are left out."""
    root = os.path.join(SRC, package, package)
    for dirpath, _, files in os.walk(root):
        for name in files:
            if not name.endswith('.py') or name == '__init__.py':
                continue
            path = os.path.join(dirpath, name)
            parts = os.path.relpath(path, root)[:-3].split(os.sep)
            tree = ast.parse(open(path, encoding='utf-8').read(), path)
            yield parts, None, None                  # every module, importing or not
            for node in ast.walk(tree):
                if not isinstance(node, ast.ImportFrom):
                    continue
                if node.level:                      # resolve the relative import
                    base = parts[:-1][:len(parts) - node.level]
                    target = base + (node.module.split('.') if node.module else [])
                elif node.module and node.module.split('.')[0] == package:
                    target = node.module.split('.')[1:]
                else:
                    continue
                yield parts, target, [a.name for a in node.names]


def test_gait_analysis_layers_import_downwards():
    bad, seen = [], set()
    for parts, target, names in _internal_imports('gait_analysis'):
        layer = _ga_layer(parts)
        seen.add(layer)
        if layer == 'top' or target is None:
            continue
        targets = [target] if target and (len(target) > 1 or target[0] in GA_FOUNDATION
                                          or not names) else [target + [n] for n in names]
        for tg in targets:
            t_layer = _ga_layer(tg) if tg else 'top'
            if t_layer not in GA_LAYERS[layer]:
                bad.append(('/'.join(parts), '.'.join(tg)))
    assert seen == {'foundation', 'io', 'events', 'study', 'top'}, seen
    assert not bad, bad

# toe_opt's layers, bottom to top: model <- collocation <- verification <- solutions <- tuning;
# the node, its worker and the CLIs (top-level modules) may import any of them; errors,
# atomic_file, event_codes, machine and cache_folders are the shared foundation
TO_ORDER = ('foundation', 'model', 'collocation', 'verification', 'solutions', 'tuning')
TO_FOUNDATION = {'errors', 'atomic_file', 'event_codes', 'machine', 'cache_folders'}
# beside the stack: the reference controller's core imports only the foundation
TO_SIDE = {'control': ('foundation', 'control')}


def _to_layer(parts: list[str]) -> str:
    if len(parts) > 1:
        return parts[0]
    return 'foundation' if parts[0] in TO_FOUNDATION else 'top'


def test_toe_opt_layers_import_downwards():
    bad, seen = [], set()
    for parts, target, _ in _internal_imports('toe_opt'):
        layer = _to_layer(parts)
        seen.add(layer)
        if layer == 'top' or target is None:
            continue
        t_layer = _to_layer(target) if target else 'top'
        allowed = TO_SIDE[layer] if layer in TO_SIDE else TO_ORDER[:TO_ORDER.index(layer) + 1]
        if t_layer not in allowed:
            bad.append(('/'.join(parts), '.'.join(target)))
    assert seen == set(TO_ORDER) | set(TO_SIDE) | {'top'}, seen
    assert not bad, bad


# imported by the transcription but not defining its f, g or derivatives (start values,
# IPOPT's options and run, the heap, progress lines, files, event-name parsing, cache folders)
_NOT_DEFINING = {'atomic_file', 'collocation/cache_budget', 'collocation/compiled_derivatives',
                 'collocation/guesses', 'collocation/heap', 'collocation/ipopt_solver',
                 'collocation/progress', 'collocation/step_solve', 'event_codes',
                 'cache_folders'}


def _toe_opt_import_graph() -> dict[str, set[str]]:
    """toe_opt module ('collocation/transcription') -> the toe_opt modules it imports."""
    root = os.path.join(SRC, 'toe_opt', 'toe_opt')

    def module(parts):
        path = '/'.join(parts)
        return path if os.path.exists(os.path.join(root, f'{path}.py')) else None
    graph: dict[str, set[str]] = {}
    for parts, target, names in _internal_imports('toe_opt'):
        deps = graph.setdefault('/'.join(parts), set())
        if target is None:
            continue
        found = module(target)
        deps |= {found} if found else {m for m in (module(target + [n]) for n in names) if m}
    return graph


def test_the_solver_cache_key_hashes_every_module_that_defines_the_nlp():
    """A module moved out of the transcription must join the derivative cache key's sources:
    otherwise a change in it would reuse the old entry until the probe comparison caught it."""
    from toe_opt.collocation.solver_cache import _SOURCES
    graph = _toe_opt_import_graph()
    seen, todo = set(), ['collocation/transcription']
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo += sorted(graph[m])
    assert seen - _NOT_DEFINING == set(_SOURCES)
