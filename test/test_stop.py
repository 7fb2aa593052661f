"""Stop requests (dobhsmic.stop) and the bring-up's report of dead nodes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from dobhsmic import stop
from dobhsmic.tools.bringup import describe_exit, run_failures


def _python(code: str, **kwargs: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-c', textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=60, **kwargs)  # type: ignore[call-overload]


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie waiting for a reaper has ended)."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


def test_a_signal_sets_the_request_and_raises_nothing() -> None:
    done = _python("""
        import os, signal, time
        from dobhsmic import stop
        request = stop.install()
        os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(100):
            if request.is_set():
                break
            time.sleep(0.01)
        print(request.is_set(), request.signum, request.reason)
    """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[:2] == ['True', str(int(signal.SIGTERM))]
    assert 'SIGTERM received' in done.stdout and not done.stderr


def test_a_signal_blocked_before_install_is_handled_by_it() -> None:
    done = _python("""
        import os, signal
        from dobhsmic import stop
        stop.child_preexec()                  # as dobhsmic run starts a node
        os.kill(os.getpid(), signal.SIGINT)   # during the "imports": stays pending
        print('still running')
        request = stop.install()              # unblocks: handled now
        print(request.is_set(), request.signum)
    """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ['still', 'running', 'True', str(int(signal.SIGINT))]


def test_restore_defaults_redelivers_an_early_signal() -> None:
    done = _python("""
        import os, signal, time
        from dobhsmic import stop
        stop.install()
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        try:
            stop.restore_defaults()
        except KeyboardInterrupt:
            print('KeyboardInterrupt as without the flag handlers')
    """)
    assert 'KeyboardInterrupt as without' in done.stdout, done.stderr


def test_exit_with_parent_notices_a_parent_already_gone() -> None:
    assert not stop.exit_with_parent({})  # not asked for
    done = _python(f"""
        from dobhsmic import stop
        armed = stop.exit_with_parent({{'{stop.PARENT_PID_ENV}': '1'}})
        print(armed, stop.REQUEST.is_set(), stop.REQUEST.reason)
    """)
    assert done.stdout.startswith('True True parent process 1 is gone'), done.stderr
    done = _python(f"""
        import os
        from dobhsmic import stop
        armed = stop.exit_with_parent({{'{stop.PARENT_PID_ENV}': str(os.getppid())}})
        print(armed, stop.REQUEST.is_set())
    """)
    assert done.stdout.split() == ['True', 'False'], done.stderr


def test_an_entry_point_whose_parent_is_gone_exits_at_once() -> None:
    """``ros2 launch`` killed by SIGTERM while a node starts: the node leaves with 0 at once."""
    done = _python(f"""
        import os
        os.environ['{stop.PARENT_PID_ENV}'] = '1'
        from dobhsmic import stop
        stop.install(immediate=True)
        print('still running')
    """)
    assert done.returncode == 0 and 'still running' not in done.stdout, (done.stdout,
                                                                          done.stderr)


def test_the_parent_death_signal_stops_the_child() -> None:
    """The parent exits; the child (its pid in the environment) gets SIGTERM and stops."""
    if not sys.platform.startswith('linux'):
        pytest.skip('PR_SET_PDEATHSIG is Linux only')
    parent = _python(f'''
        import os, subprocess, sys, time
        env = dict(os.environ, {stop.PARENT_PID_ENV}=str(os.getpid()))
        child = subprocess.Popen([sys.executable, '-c', """
        import sys, time
        from dobhsmic import stop
        request = stop.install()
        print('armed', flush=True)
        request.wait(20.0)
        """], env=env, stdout=subprocess.PIPE, text=True)
        print(child.pid, child.stdout.readline().strip(), flush=True)
        # leave without waiting: the child must stop by itself
    ''')
    lines = parent.stdout.split('\n')
    pid = int(lines[0].split()[0])
    assert lines[0].split()[1] == 'armed'
    for _ in range(200):
        if not _alive(pid):
            break
        time.sleep(0.05)
    else:
        os.kill(pid, signal.SIGKILL)
        pytest.fail('the child outlived its parent')


def test_run_failures_name_the_node_and_how_it_ended() -> None:
    assert describe_exit(1) == 'exited with code 1'
    assert describe_exit(-9) == 'was killed by SIGKILL'
    assert describe_exit(None) == 'is still running'
    clean = {'servo_bridge': 0, 'disturbance_observer': 0, 'hsmic_controller': 0}
    assert run_failures({'servo_bridge': 0}, clean) == []  # the bridge finished
    assert run_failures({}, clean) == []                   # stopped by a signal
    lines = run_failures({'hsmic_controller': -9}, dict(clean, hsmic_controller=-9))
    assert lines == ["node 'hsmic_controller' died: it was killed by SIGKILL"]
    lines = run_failures({}, dict(clean, disturbance_observer=-9))
    assert lines == ["node 'disturbance_observer' was killed by SIGKILL while stopping"]
    assert run_failures({'disturbance_observer': 0}, clean) == [
        "node 'disturbance_observer' died: it exited with code 0"]
