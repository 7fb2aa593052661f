"""Package-level checks: colcon install layout, the layers and their imports, lint and types."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = ('servo_bridge', 'disturbance_observer', 'hsmic_controller', 'dobhsmic_container',
               'dobhsmic')
LINTED = ['dobhsmic', 'sim_bridge', 'sim_experiments', 'test', 'scripts', 'benchmarks', 'launch',
          'setup.py']
MAX_LINES = 600
"""No source file outside the tests is longer (the guide is 400)."""
GUIDE_LINES = 400
GUIDE_FUNCTION_LINES = 80
LONG_FILES = frozenset({
    'dobhsmic/core/pipeline.py', 'dobhsmic/tools/bringup.py', 'dobhsmic/tools/record.py',
    'sim_bridge/servo_bridge_node.py', 'sim_bridge/world.py',
    'sim_experiments/fault_session.py',
})
"""Files over the 400-line guide when it became a test: debts (still under 600: split one
when you touch it and drop its entry; no new entries)."""
LONG_FUNCTIONS = {
    'dobhsmic/core/hsmic_kernel.py:hsmic_step': 'compiled kernel (numba)',
    'dobhsmic/core/ik_kernel.py:ik_solve': 'compiled kernel (numba)',
    'dobhsmic/core/chain_kinematics.py:fk_jacobian_into': 'compiled kernel (numba)',
    'sim_experiments/cli.py:build_parser': 'argparse declarations, one flag after another',
}
"""Functions over the 80-line guide, and why: a compiled kernel is one numba body, its loops
fused for speed and tested against its Python reference; a parser is flat declarations."""


def _imported_modules(path: Path) -> set[str]:
    """Every module a file imports (at module level or inside functions), as written."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f'{path}: relative import (the layer checks need absolute)'
            assert node.module is not None
            names.add(node.module)
    return names


def _violations(path: Path, forbidden: set[str]) -> list[str]:
    """Imported modules that are, or live inside, one of the forbidden packages."""
    return sorted(m for m in _imported_modules(path)
                  if any(m == f or m.startswith(f + '.') for f in forbidden))


def test_core_never_imports_ros_or_the_simulator() -> None:
    files = sorted((ROOT / 'dobhsmic' / 'core').rglob('*.py'))
    assert len(files) >= 5
    assert any(p.parent.name == 'identification' for p in files)  # subpackages are checked too
    forbidden = {'rclpy', 'sim_bridge', 'sim_experiments', 'launch', 'launch_ros', 'mujoco',
                 'dobhsmic.nodes', 'dobhsmic.tools'}
    for path in files:
        bad = _violations(path, forbidden)
        assert not bad, f'{path.relative_to(ROOT)} imports {bad}'


def test_dependencies_run_one_way() -> None:
    """sim_experiments -> sim_bridge -> dobhsmic (tools -> nodes -> core), never back."""
    forbidden = {'dobhsmic': {'sim_bridge', 'sim_experiments'},
                 'dobhsmic/nodes': {'dobhsmic.tools'},
                 'sim_bridge': {'sim_experiments'}}
    for package, bad_imports in forbidden.items():
        files = sorted((ROOT / package).rglob('*.py'))
        assert files, package
        for path in files:
            bad = _violations(path, bad_imports)
            assert not bad, f'{path.relative_to(ROOT)} imports {bad}'


def test_layer_check_sees_imports_inside_functions(tmp_path: Path) -> None:
    probe = tmp_path / 'probe.py'
    probe.write_text('import numpy\n\n\ndef f():\n    from sim_bridge.world import World\n')
    assert _violations(probe, {'sim_bridge'}) == ['sim_bridge.world']
    assert _violations(probe, {'sim'}) == []


def test_no_source_file_is_over_the_line_limit() -> None:
    sources = [p for t in LINTED if t != 'test' and (ROOT / t).exists()
               for p in ([ROOT / t] if (ROOT / t).is_file() else (ROOT / t).rglob('*.py'))]
    assert len(sources) > 30
    long = {str(p.relative_to(ROOT)): n for p in sources
            if (n := len(p.read_text(encoding='utf-8').splitlines())) > MAX_LINES}
    assert not long, f'expected files of at most {MAX_LINES} lines, got {long}'


def _guide_sources() -> list[Path]:
    return sorted(p for t in LINTED if t != 'test' and (ROOT / t).exists()
                  for p in ([ROOT / t] if (ROOT / t).is_file() else (ROOT / t).rglob('*.py')))


def test_files_keep_to_the_size_guide() -> None:
    """Files <= 400 lines, but for the listed debts."""
    found = {p.relative_to(ROOT).as_posix(): n for p in _guide_sources()
             if (n := len(p.read_text(encoding='utf-8').splitlines())) > GUIDE_LINES}
    unlisted = {f: n for f, n in found.items() if f not in LONG_FILES}
    assert not unlisted, f'expected files of at most 400 lines, got {unlisted}: split one'
    stale = sorted(LONG_FILES - set(found))
    assert not stale, f'now within the guide: drop {stale} from LONG_FILES'


def test_functions_keep_to_the_size_guide() -> None:
    """Functions <= 80 lines, but for the listed ones (with their reason)."""
    long: dict[str, int] = {}
    for p in _guide_sources():
        rel = p.relative_to(ROOT).as_posix()
        for node in ast.walk(ast.parse(p.read_text(encoding='utf-8'))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                if n > GUIDE_FUNCTION_LINES:
                    long[f'{rel}:{node.name}'] = n
    unlisted = {k: n for k, n in long.items() if k not in LONG_FUNCTIONS}
    assert not unlisted, f'expected functions of at most 80 lines, got {unlisted}'
    stale = sorted(set(LONG_FUNCTIONS) - set(long))
    assert not stale, f'now within the guide: drop {stale} from LONG_FUNCTIONS'


def test_core_imports_without_rclpy_on_the_path() -> None:
    modules = sorted(p.stem for p in (ROOT / 'dobhsmic' / 'core').glob('*.py')
                     if p.stem != '__init__')
    code = (
        'import sys\n'
        'class Block:\n'
        '    def find_spec(self, name, path=None, target=None):\n'
        '        if name.split(".")[0] in ("rclpy", "rosidl_runtime_py", "sim_bridge",\n'
        '                                  "sim_experiments", "mujoco"):\n'
        '            raise ImportError("blocked " + name)\n'
        'sys.meta_path.insert(0, Block())\n'
        'import importlib\n'
        f'for m in {modules!r}:\n'
        '    importlib.import_module("dobhsmic.core." + m)\n'
        'print("ok", len(sys.modules))\n')
    result = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('ok')


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    colcon = shutil.which('colcon') or str(Path(sys.executable).parent / 'colcon')
    if not Path(colcon).exists():
        pytest.fail('colcon is not installed: run the README set-up command')
    ws = tmp_path_factory.mktemp('colcon_ws')
    (ws / 'src').mkdir()
    ignore = shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log', 'results',
                                    '__pycache__', '*.egg-info', '.*_cache')
    shutil.copytree(ROOT, ws / 'src' / 'dobhsmic', ignore=ignore)
    env = dict(os.environ)
    result = subprocess.run([colcon, 'build', '--base-paths', 'src'], cwd=ws, env=env,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return ws / 'install' / 'dobhsmic'


def test_colcon_build_installs_what_ros2_run_and_launch_look_up(colcon_install: Path) -> None:
    for exe in EXECUTABLES:
        path = colcon_install / 'lib' / 'dobhsmic' / exe
        assert path.is_file() and os.access(path, os.X_OK), f'missing executable {exe}'
    marker = colcon_install / 'share' / 'ament_index' / 'resource_index' / 'packages'
    assert (marker / 'dobhsmic').is_file()
    share = colcon_install / 'share' / 'dobhsmic'
    assert (share / 'package.xml').is_file()
    assert (share / 'launch' / 'sim.launch.py').is_file()
    for src in (ROOT / 'config').rglob('*'):
        if src.is_file():
            assert (share / src.relative_to(ROOT)).is_file(), f'not installed: {src}'
    for src in (ROOT / 'description').glob('*'):
        assert (share / 'description' / src.name).is_file()
    for schema in ('dobhsmic/nodes/hsmic_controller_parameters.yaml',
                   'dobhsmic/nodes/disturbance_observer_parameters.yaml',
                   'sim_bridge/servo_bridge_parameters.yaml'):
        installed = list((colcon_install / 'lib').glob(f'python3*/site-packages/{schema}'))
        assert len(installed) == 1, f'not installed next to its node: {schema}'


def _launch_module() -> Any:
    """``launch/sim.launch.py`` imported (it imports ``launch`` only when it runs)."""
    spec = importlib.util.spec_from_file_location('sim_launch', ROOT / 'launch' / 'sim.launch.py')
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_launch_file_names_only_installed_things(colcon_install: Path) -> None:
    text = (ROOT / 'launch' / 'sim.launch.py').read_text(encoding='utf-8')
    launch = _launch_module()
    executables = set(launch.EXECUTABLES.values()) | {launch.CONTAINER_EXECUTABLE}
    assert executables == {'servo_bridge', 'disturbance_observer', 'hsmic_controller',
                           'dobhsmic_container'}
    for exe in executables:
        assert (colcon_install / 'lib' / 'dobhsmic' / exe).is_file()
    from dobhsmic.tools.bringup import COMPONENTS

    for name, spec in COMPONENTS.items():  # what the composed process imports
        module, factory = spec.split(':')
        assert callable(getattr(importlib.import_module(module), factory)), name
    params = set(re.findall(r"'([\w/.-]+\.yaml)'", text))
    assert params, 'the launch file should load parameter files from config/'
    share = colcon_install / 'share' / 'dobhsmic'
    for name in params:
        candidates = [share / name, share / 'config' / name]
        assert any(c.is_file() for c in candidates), f'launch names missing file {name}'


def test_package_xml_declares_the_dependencies() -> None:
    text = (ROOT / 'package.xml').read_text(encoding='utf-8')
    assert '<package format="3">' in text
    assert '<build_type>ament_python</build_type>' in text
    for dep in ('rclpy', 'sensor_msgs', 'geometry_msgs', 'nav_msgs', 'std_msgs', 'std_srvs',
                'rosgraph_msgs', 'python3-numpy', 'python3-scipy', 'pinocchio',
                'python3-matplotlib'):
        assert f'<exec_depend>{dep}</exec_depend>' in text, dep
    assert '<test_depend>python3-pytest</test_depend>' in text


def _tool(name: str) -> str:
    path = shutil.which(name) or str(Path(sys.executable).parent / name)
    if not Path(path).exists():
        pytest.fail(f'{name} is not installed: run the README set-up command')
    return path


def test_lint_ament_style() -> None:
    """99 columns, single quotes, import order, docstrings on public API (ruff config)."""
    targets = [t for t in LINTED if (ROOT / t).exists()]
    result = subprocess.run([_tool('ruff'), 'check', '--no-cache', *targets], cwd=ROOT,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-6000:] + result.stderr


def test_mypy_on_every_package() -> None:
    """Mypy over pyproject's ``files`` (dobhsmic, sim_bridge, sim_experiments, benchmarks).

    Incremental: ``.mypy_cache`` keeps a repeated run under a second.
    """
    result = subprocess.run([_tool('mypy'), '--cache-dir', str(ROOT / '.mypy_cache')],
                            cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-6000:] + result.stderr
