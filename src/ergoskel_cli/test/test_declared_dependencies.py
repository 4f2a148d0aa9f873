"""Every import in src/ is declared by the package that makes it.

Package code: ergoskel and ROS packages in package.xml (exec_depend or
depend); third-party distributions in setup.py install_requires or an extra,
and in package.xml under their rosdep key where one exists. Tests: the same,
with test_depend and the 'test' extra allowed, except an ergoskel package
that itself depends on the tested one: declared, it would make a cycle, and
colcon cannot order a workspace with one (`colcon test` runs with the built
workspace sourced, so such a test still finds it). requirements.txt holds
every third-party distribution any package declares.
"""

import ast
import importlib.metadata
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]
REPO = SRC.parent
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / 'package.xml').exists())

# Import name -> (PyPI distribution, rosdep key or None). The keys are those of
# ros/rosdistro rosdep/python.yaml; ezc3d, mcap, zstandard, lz4, distributed and threadpoolctl
# have none (pip only), nor has canopen.
THIRD_PARTY = {
    'numpy': ('numpy', 'python3-numpy'),
    'scipy': ('scipy', 'python3-scipy'),
    'matplotlib': ('matplotlib', 'python3-matplotlib'),
    'yaml': ('PyYAML', 'python3-yaml'),
    'control': ('control', 'python-control-pip'),
    'rosbags': ('rosbags', 'python3-rosbags-pip'),
    'pytest': ('pytest', 'python3-pytest'),
    'ezc3d': ('ezc3d', None),
    'mcap': ('mcap', None),
    'zstandard': ('zstandard', None),
    'lz4': ('lz4', None),
    'tqdm': ('tqdm', 'python3-tqdm'),
    'distributed': ('distributed', None),
    'threadpoolctl': ('threadpoolctl', None),
    'canopen': ('canopen', None),
    'can': ('python-can', 'python3-can'),
    # ROS's own URDF parser, on PyPI too; its key is the ROS package (ros-jazzy-urdfdom-py).
    'urdf_parser_py': ('urdfdom-py', 'urdfdom_py'),
}
# ROS packages whose Python module has another name.
ROS_MODULES = {'tf2_ros': 'tf2_ros_py'}


def _norm(name: str) -> str:
    return re.sub(r'[-_.]+', '-', name).lower()


def _dist(requirement: str) -> str:
    return _norm(re.split(r'[<>=!~;\[ ]', requirement, maxsplit=1)[0])


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split('.')[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names.add(node.module.split('.')[0])
    return names


def _setup_declares(pkg: str) -> tuple[set[str], dict[str, set[str]]]:
    """install_requires and extras_require of the package's setup.py, as distribution names."""
    tree = ast.parse((SRC / pkg / 'setup.py').read_text())
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call)
                and getattr(n.func, 'id', '') == 'setup')
    kw = {k.arg: ast.literal_eval(k.value) for k in call.keywords
          if k.arg in ('install_requires', 'extras_require')}
    return ({_dist(r) for r in kw.get('install_requires', [])},
            {e: {_dist(r) for r in reqs} for e, reqs in kw.get('extras_require', {}).items()})


def _xml_declares(pkg: str) -> tuple[set[str], set[str]]:
    """The package.xml keys a package runs with, and those its tests add."""
    root = ET.parse(SRC / pkg / 'package.xml').getroot()
    run = {e.text.strip() for tag in ('exec_depend', 'depend') for e in root.iter(tag)}
    return run, {e.text.strip() for e in root.iter('test_depend')}


def _depends_on(pkg: str, other: str, seen=None) -> bool:
    """Whether ``pkg`` runs with ``other``, directly or through other ergoskel packages."""
    seen = set() if seen is None else seen
    for dep in _xml_declares(pkg)[0] & set(PACKAGES):
        if dep == other or (dep not in seen and not seen.add(dep)
                            and _depends_on(dep, other, seen)):
            return True
    return False


def _sources(pkg: str):
    """(file, is_test, local module names) for every Python file but setup.py."""
    for path in sorted((SRC / pkg).rglob('*.py')):
        rel = path.relative_to(SRC / pkg)
        if rel.parts[0] == 'setup.py' or rel.parts[0].endswith('.egg-info'):
            continue
        local = {p.stem for p in path.parent.glob('*.py')}
        yield path, rel.parts[0] == 'test', local


@pytest.mark.parametrize('pkg', PACKAGES)
def test_every_import_is_declared(pkg):
    requires, extras = _setup_declares(pkg)
    # Code may rely on an extra it reports missing (ergoskel_cli.cli.EXTRAS); tests on any.
    code_pip = requires.union(*(v for k, v in extras.items() if k != 'test'))
    test_pip = requires.union(*extras.values())
    run_xml, test_xml = _xml_declares(pkg)
    missing = []
    for path, is_test, local in _sources(pkg):
        for name in sorted(_imports(path) - set(sys.stdlib_module_names) - local - {pkg}):
            where = f'{path.relative_to(SRC)} imports {name}'
            xml_ok = run_xml | test_xml if is_test else run_xml
            if name in THIRD_PARTY:
                dist, key = THIRD_PARTY[name]
                if _norm(dist) not in (test_pip if is_test else code_pip):
                    missing.append(f'{where}: {dist} is not in install_requires or an extra')
                # Code an extra serves need not be installed by rosdep; a required one must.
                needed_xml = key is not None and (_norm(dist) in requires or is_test)
                if needed_xml and key not in xml_ok:
                    missing.append(f'{where}: package.xml lacks {key}')
            elif ROS_MODULES.get(name, name) not in xml_ok:  # ergoskel or ROS: package.xml
                if is_test and name in PACKAGES and _depends_on(name, pkg):
                    continue  # depends on pkg: declared, a cycle colcon cannot order
                missing.append(f'{where}: package.xml lacks {name}')
    assert not missing, '\n'.join(missing)


def test_no_package_xml_makes_a_cycle_colcon_cannot_order():
    deps = {pkg: set().union(*_xml_declares(pkg)) & set(PACKAGES) for pkg in PACKAGES}
    cycles = [f'{pkg} <-> {dep}' for pkg in PACKAGES for dep in deps[pkg]
              if dep == pkg or _depends_on(dep, pkg) or pkg in deps[dep]]
    assert cycles == []


def test_the_import_table_names_the_installed_distributions():
    installed = importlib.metadata.packages_distributions()
    for name, (dist, _) in THIRD_PARTY.items():
        if name in installed:
            assert _norm(dist) in {_norm(d) for d in installed[name]}, name


def test_requirements_txt_holds_every_declared_distribution():
    listed = {_dist(line) for line in (REPO / 'requirements.txt').read_text().splitlines()
              if line.strip() and not line.startswith('#')}
    declared = set()
    for pkg in PACKAGES:
        requires, extras = _setup_declares(pkg)
        declared |= requires.union(*extras.values())
    assert declared - listed - {'setuptools'} == set()


def test_a_package_xml_key_without_a_rosdep_entry_is_never_used():
    pip_only = {dist for dist, key in THIRD_PARTY.values() if key is None}
    for pkg in PACKAGES:
        run_xml, test_xml = _xml_declares(pkg)
        assert not (run_xml | test_xml) & (pip_only | {f'python3-{d}' for d in pip_only}), pkg
