"""An output that cannot be written is one ERROR line and exit 2, before any work (issue 9)."""
from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from rudder_fd.cli import main
from rudder_fd.cli.outputs import OutputError, check_output_dir, check_output_file


@pytest.fixture
def a_file(tmp_path: Path) -> Path:
    path = tmp_path / 'plain_file'
    path.write_text('x')
    return path


def _one_error_line(capsys, args: list[str]) -> str:
    capsys.readouterr()
    start = time.perf_counter()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith('ERROR: ') and err.count('\n') == 1 and 'Traceback' not in err, err
    assert time.perf_counter() - start < 30          # failed before the work, not after it
    return err


@pytest.mark.parametrize('command', ['simulate', 'analyze', 'train', 'evaluate'])
def test_out_under_a_file_is_one_line_before_any_work(command, a_file, capsys):
    out = str(a_file / 'sub' / 'x')
    args = {'simulate': ['simulate', '--duration', '600', '--out', out],
            'analyze': ['analyze', '--bag', 'no_such_bag', '--out', out],
            'train': ['train', '--vehicle', 'sailfish210', '--bag', 'no_such_bag', '--out', out + '.pt'],
            'evaluate': ['evaluate', '--quick', '--out', out, '--work', str(a_file.parent / 'w')]}[command]
    err = _one_error_line(capsys, args)
    assert 'is a file' in err and str(a_file) in err


def test_train_refuses_a_model_name_without_pt_before_training(tmp_path, a_file, capsys):
    for out in (tmp_path / 'model', a_file):
        err = _one_error_line(capsys, ['train', '--vehicle', 'sailfish210', '--bag', 'no_such_bag',
                                       '--out', str(out)])
        assert "must end in '.pt'" in err and str(out) in err


def test_checks_name_the_reason(tmp_path, a_file):
    with pytest.raises(OutputError, match='is a file, not a directory'):
        check_output_dir(a_file)
    with pytest.raises(OutputError, match='is a directory, not a file'):
        check_output_file(tmp_path)
    check_output_dir(tmp_path / 'new' / 'deeper')      # creatable: fine, nothing created
    check_output_file(tmp_path / 'new' / 'model.pt')
    assert not (tmp_path / 'new').exists()


def test_a_directory_that_refuses_files_is_refused(tmp_path, monkeypatch, capsys):
    """A read-only file system answers a new file with EROFS (as root too): one line, exit 2."""
    import errno
    import tempfile

    def refuse(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(tempfile, 'TemporaryFile', refuse)
    with pytest.raises(OutputError, match='cannot write in .*Read-only file system'):
        check_output_dir(tmp_path / 'out')
    err = _one_error_line(capsys, ['analyze', '--bag', 'no_such_bag', '--out', str(tmp_path / 'out')])
    assert 'Read-only file system' in err


def test_an_os_error_during_the_work_is_one_line(tmp_path, monkeypatch, capsys):
    import errno

    from rudder_fd.cli import vehicle as vehicle_cli

    def full(args):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / 'x'))

    monkeypatch.setattr(vehicle_cli, 'run', full)
    err = _one_error_line(capsys, ['vehicle', 'template'])
    assert 'No space left on device' in err and str(tmp_path / 'x') in err


def test_sigterm_stops_simulate_like_ctrl_c_and_leaves_no_partial_bag(tmp_path):
    import signal
    import subprocess
    import sys

    out = tmp_path / 'bags' / 'long'
    out.parent.mkdir()
    proc = subprocess.Popen([sys.executable, '-m', 'rudder_fd', 'simulate', '--duration', '36000', '--out', str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120

        def writing() -> bool:            # past the bag's opening: its first chunks of samples are written
            return any(f.is_file() and f.stat().st_size > 100_000 for f in out.parent.glob('.long.partial-*/long/*'))

        while not writing():
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.poll() else 'slow'
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130 and 'Traceback' not in err, err
    assert list(out.parent.iterdir()) == []


@pytest.mark.parametrize('command', ['simulate', 'vehicle', 'info', 'train', 'analyze', 'evaluate', 'monitor',
                                     'replay', 'echo'])
def test_help_is_plain_text(command, capsys):
    assert main([command, '--help']) == 0
    out = capsys.readouterr().out
    assert not any(mark in out for mark in ('``', ':mod:', ':class:', ':func:', ':data:', ':meth:')), out


def test_an_internal_error_is_one_line_and_exit_1_unless_the_traceback_is_asked_for(monkeypatch, capsys):
    from rudder_fd import cli
    from rudder_fd.cli import info

    def broken(args):
        raise TypeError("'<' not supported between instances of 'NoneType' and 'int'")

    monkeypatch.setattr(info, 'run', broken)
    monkeypatch.delenv(cli.TRACEBACK_ENV, raising=False)
    assert cli.main(['info', 'somewhere']) == cli.EXIT_INTERNAL == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('ERROR: internal error (TypeError: ')
    assert 'Traceback' not in err and cli.TRACEBACK_ENV in err
    monkeypatch.setenv(cli.TRACEBACK_ENV, '1')
    with pytest.raises(TypeError):
        cli.main(['info', 'somewhere'])


def test_exit_deadline_ends_a_process_stuck_in_c_after_sigint():
    """What keeps `rudder-fd replay` exiting promptly when DDS does not return (issue 9, item 5)."""
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    script = Path(__file__).with_name('stuck_after_sigint.py')
    # SIGINT back to its default in the child: a suite started in the background hands it ignored
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        line = proc.stdout.readline()           # the script says when its handler is in place
        assert line == 'ready\n'
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 130 and out == 'forced\n'
    assert time.monotonic() - t0 < 10.0        # 1 s deadline (not the 20 s the C call would take)


def test_a_train_that_fails_after_training_leaves_the_old_model_as_it_was(tmp_path, capsys):
    """Too short a bag to calibrate on: the error comes after the epochs, and the model already
    at --out (and its metadata) must not be replaced by an uncalibrated one."""
    bag = tmp_path / 'short'
    assert main(['simulate', '--duration', '45', '--seed', '3', '--out', str(bag)]) == 0
    out = tmp_path / 'models' / 'good.pt'
    out.parent.mkdir()
    out.write_bytes(b'the good model')
    out.with_suffix('.json').write_text('{"threshold": {}}')
    capsys.readouterr()
    err = _one_error_line(capsys, ['train', '--vehicle', 'sailfish210', '--bag', str(bag), '--epochs', '1',
                                   '--out', str(out), '--quiet'])
    assert 'held-out ticks' in err
    assert out.read_bytes() == b'the good model' and out.with_suffix('.json').read_text() == '{"threshold": {}}'
    assert sorted(p.name for p in out.parent.iterdir()) == ['good.json', 'good.pt']
