"""The README's parameter tables are the ones the schemas generate (parameter_tables.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location('parameter_tables',
                                                  ROOT / 'scripts' / 'parameter_tables.py')
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_tables_match_the_schemas() -> None:
    tables = _script()
    readme = (ROOT / 'README.md').read_text(encoding='utf-8')
    assert tables.updated(readme) == readme, 'run: python scripts/parameter_tables.py'
    for node in ('hsmic_controller', 'disturbance_observer', 'servo_bridge'):
        assert f'### `{node}`' in readme
    assert '| `startup.engage_delay_s` | double | `2` \\* | s |' in readme


def test_a_drifted_readme_is_detected(tmp_path: Path) -> None:
    tables = _script()
    readme = (ROOT / 'README.md').read_text(encoding='utf-8')
    drifted = tmp_path / 'README.md'
    old, new = '| `dt_s` | double | `0.001`', '| `dt_s` | double | `0.002`'
    drifted.write_text(readme.replace(old, new), encoding='utf-8')
    assert tables.main(['--check', '--readme', str(drifted)]) == 1
    assert tables.main(['--readme', str(drifted)]) == 0
    assert drifted.read_text(encoding='utf-8') == readme
    with pytest.raises(ValueError, match='markers'):
        tables.updated('no markers here')
