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
