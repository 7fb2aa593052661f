"""Every reference in the code and the docs resolves: document paths, DESIGN.md sections, API.

The contract the code cites ("DESIGN.md section N") is ``docs/DESIGN.md``; every document
path named in the sources, the README and the docs exists; every dotted name of this
project's packages (``sim_experiments.runner.run_experiment``) names a module or attribute
that exists, so no docstring points at code that moved.
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path
import re
import subprocess

import pytest

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / 'docs' / 'DESIGN.md'
SOURCE_SUFFIXES = ('.py', '.md', '.yaml', '.xml', '.cfg', '.toml', '.sh')
GENERATED = ('docs/RESULTS.md',)
"""Written by ``dobhsmic report`` (it quotes docs/results_notes.md, checked itself)."""
DOC_PATH = re.compile(
    r'(?<![\w/.-])((?:docs|config|description|test|scripts|launch|benchmarks|dobhsmic|'
    r'sim_bridge|sim_experiments)/[\w./-]*\.(?:md|yaml|py|urdf|xml|sh))(?![\w<>{}*])')
BARE_DOC = re.compile(r'(?<![\w/.-])([A-Z][A-Za-z_]*\.md)\b')
DESIGN_CITE = re.compile(
    r'DESIGN\.md(?:\'s)?\s+(?:(?:sections?|§)\s*)?(\d+)((?:\s*(?:[-/,]|and)\s*(?:section\s*)?'
    r'\d+)*)')
DOTTED = re.compile(r'(?<![\w.])([\'"]?)((?:dobhsmic|sim_bridge|sim_experiments)'
                    r'(?:\.[A-Za-z_]\w*)+)([\'"]?)')
"""A project dotted name; quoted on both sides it is a string (a logger name, a key)."""
PLACEHOLDERS = ('NAME', '<', '{', '*')


def _sources() -> list[Path]:
    listed = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                            check=False).stdout.split()
    files = [ROOT / f for f in listed if f.endswith(SOURCE_SUFFIXES)] if listed else [
        p for p in ROOT.rglob('*') if p.suffix in SOURCE_SUFFIXES and '.venv' not in p.parts]
    return sorted(p for p in files if p.is_file()
                  and str(p.relative_to(ROOT)) not in GENERATED)


def _design_sections() -> set[int]:
    text = DESIGN.read_text(encoding='utf-8')
    return {int(m) for m in re.findall(r'^## (\d+)\. ', text, re.MULTILINE)}


def test_the_design_contract_is_in_the_repository() -> None:
    assert DESIGN.is_file()
    assert _design_sections() == set(range(1, 11))
    text = DESIGN.read_text(encoding='utf-8')
    # The project's deliberate difference on the naive estimate is stated where it applies.
    section9 = text.split('## 9. ')[1].split('## 10. ')[0]
    assert 'J^{-T}(τ_model − τ_measured)' in section9


def test_every_cited_design_section_exists() -> None:
    sections = _design_sections()
    cited: dict[str, set[int]] = {}
    for path in _sources():
        if path == DESIGN:
            continue
        for m in DESIGN_CITE.finditer(path.read_text(encoding='utf-8', errors='replace')):
            numbers = {int(m.group(1))} | {int(n) for n in re.findall(r'\d+', m.group(2))}
            cited.setdefault(str(path.relative_to(ROOT)), set()).update(numbers)
    assert sum(len(v) for v in cited.values()) >= 30, cited   # the code does cite it
    missing = {f: sorted(n - sections) for f, n in cited.items() if n - sections}
    assert not missing, f'expected DESIGN.md sections {sorted(sections)}, got {missing}'


def _resolve_doc(name: str) -> bool:
    return any((base / name).is_file() for base in (ROOT, ROOT / 'docs'))


def test_every_cited_document_path_exists() -> None:
    missing: dict[str, list[str]] = {}
    count = 0
    for path in _sources():
        text = path.read_text(encoding='utf-8', errors='replace')
        for pattern in (DOC_PATH, BARE_DOC):
            for m in pattern.finditer(text):
                count += 1
                if any(p in m.group(1) for p in PLACEHOLDERS):
                    continue
                if not _resolve_doc(m.group(1)):
                    missing.setdefault(str(path.relative_to(ROOT)), []).append(m.group(1))
    assert count > 50
    assert not missing, f'expected existing documents, got {missing}'


def _resolves(dotted: str) -> bool:
    parts = dotted.split('.')
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module('.'.join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                # An instance attribute set in the class's own code resolves too.
                return inspect.isclass(obj) and f'self.{attr} =' in inspect.getsource(obj)
            obj = getattr(obj, attr)
        return True
    return False


def test_every_dotted_name_of_the_project_exists() -> None:
    pytest.importorskip('rclpy')
    seen: dict[str, list[str]] = {}
    for path in _sources():
        for m in DOTTED.finditer(path.read_text(encoding='utf-8', errors='replace')):
            if m.group(1) and m.group(1) == m.group(3):
                continue
            name = m.group(2).rstrip('.')
            if name.endswith(('.py', '.md', '.yaml')):
                continue
            seen.setdefault(name, []).append(str(path.relative_to(ROOT)))
    assert len(seen) > 50
    missing = {n: sorted(set(f)) for n, f in seen.items() if not _resolves(n)}
    assert not missing, f'expected existing modules and attributes, got {missing}'


ARCHITECTURE = ROOT / 'docs' / 'ARCHITECTURE.md'
MAPPED = ('dobhsmic', 'sim_bridge', 'sim_experiments', 'benchmarks')


def _architecture_tree() -> dict[str, str]:
    """The text under each folder of ARCHITECTURE.md's layout tree, by folder path."""
    text = ARCHITECTURE.read_text(encoding='utf-8')
    block = text.split('```\n', 2)[1]
    under: dict[str, str] = {}
    stack: list[tuple[int, str]] = []
    for line in block.splitlines():
        indent = len(line) - len(line.lstrip())
        entry = line.strip().split('  ')[0]
        if entry.endswith('/') and ' ' not in entry:
            while stack and stack[-1][0] >= indent:
                stack.pop()
            path = '/'.join([*(p for _, p in stack[-1:]), entry.rstrip('/')])
            stack.append((indent, path))
            under.setdefault(path, '')
        for _, path in stack:
            under[path] += line + '\n'
    return under


def test_the_architecture_map_names_every_module() -> None:
    """Each module of the packages is named under its own folder in ARCHITECTURE.md."""
    under = _architecture_tree()
    assert {'dobhsmic', 'dobhsmic/core', 'dobhsmic/nodes', 'sim_bridge'} <= set(under)
    missing = []
    for pkg in MAPPED:
        for p in sorted((ROOT / pkg).rglob('*.py')):
            rel = p.relative_to(ROOT)
            if p.name == '__init__.py' or '.venv' in rel.parts:
                continue
            folder = rel.parent.as_posix()
            if not re.search(rf'(?<![\w.]){re.escape(p.stem)}\.py\b', under.get(folder, '')):
                missing.append(rel.as_posix())
    assert not missing, f'expected every module in docs/ARCHITECTURE.md, got none for {missing}'
