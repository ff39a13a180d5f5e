"""reproduce_paper's progress: done/total and the time left, a bar on a terminal only."""

import io
from types import SimpleNamespace

from dmp_otsa_ros.cli.reproduce_paper import _Progress, eta_text


class _Stream(io.StringIO):
    def __init__(self, tty):
        super().__init__()
        self._tty = tty

    def isatty(self):
        return self._tty


def _result():
    return SimpleNamespace(final_error_m=0.012, mode='otsa', outcome='done', speedup=40.0)


def test_eta_from_the_mean_time_per_landing():
    assert eta_text(0, 10, 5.0) == '0/10   0% left ?'
    assert eta_text(2, 10, 30.0) == '2/10  20% left 2m00s'     # 15 s each, 8 left
    assert eta_text(10, 10, 99.0).endswith('100% left 0m00s')


def test_piped_plain_lines_with_the_time_left():
    now = [100.0]
    stream = _Stream(tty=False)
    progress = _Progress(3, stream=stream, clock=lambda: now[0])
    for _ in range(3):
        now[0] += 4.0
        progress.show('ivb seed 1', _result())
    lines = stream.getvalue().splitlines()
    assert len(lines) == 3
    assert lines[0].startswith('[1/3  33% left 0m08s]')
    assert lines[2].startswith('[3/3 100% left 0m00s]')
    assert '\r' not in stream.getvalue() and '#' not in stream.getvalue()


def test_terminal_bar_rewritten_in_place():
    now = [0.0]
    stream = _Stream(tty=True)
    progress = _Progress(2, stream=stream, clock=lambda: now[0])
    now[0] = 10.0
    progress.show('ivb seed 1', _result())
    assert stream.getvalue().startswith('\r' + '#' * 10 + '-' * 10 + ' [1/2  50% left 0m10s]')
    assert not stream.getvalue().endswith('\n')
    progress.show('ivb seed 2', _result())
    assert stream.getvalue().endswith('\n') and '#' * 20 in stream.getvalue()
