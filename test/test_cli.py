"""The ``dobhsmic`` command: errors, describe, seeds, calibrate (sim_experiments.cli)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim_experiments import cli


def test_cli_errors_are_one_line_with_exit_code_2(capsys: pytest.CaptureFixture[str],
                                                  tmp_path: Path) -> None:
    code = cli.main(['experiment', str(tmp_path / 'missing.yaml'), '--out', str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count('\n') == 1 and 'expected an existing YAML file' in err
    code = cli.main(['experiment', 'exp3', '--set', 'controller.desired_force_n=x',
                     '--out', str(tmp_path)])
    assert code == 2
    assert 'expected a finite number' in capsys.readouterr().err


def test_cli_describe_prints_the_model_summary(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(['describe']) == 0
    out = capsys.readouterr().out
    assert 'total mass' in out and 'joint_6' in out and 'reach' in out
    assert '562' in out   # wrist-centre reach of the RB03A1 (paper section 6.1)


def test_seed_ranges() -> None:
    assert cli._parse_seeds('0-4') == [0, 1, 2, 3, 4]
    assert cli._parse_seeds('0,2,3') == [0, 2, 3]
    with pytest.raises(Exception, match='expected e.g. 0-4'):
        cli._parse_seeds('')


def test_cli_calibrate_writes_a_loadable_table(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    from dobhsmic.core.observer import TorqueCompensation

    out = tmp_path / 'cal.npz'
    code = cli.main(['calibrate', 'exp1', '--set', 'motion.length_m=0.01', '--set',
                     'timing.window_start_s=0.5', '--out', str(out)])
    assert code == 0 and 'wrote' in capsys.readouterr().out
    table = TorqueCompensation.load(out)
    assert len(table) > 50
    # Joint 1 runs below the Stribeck velocity: the model lacks friction there (r < 0).
    assert float(np.mean(table.tau_nm[:, 0])) < -0.3
