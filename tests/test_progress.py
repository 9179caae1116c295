"""Progress: each step on stderr as it starts; on a terminal a counting line with a bar."""

from __future__ import annotations

import io
import time

from optnano_cli.common import StepProgress


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_steps_on_a_pipe_are_plain_lines():
    out = io.StringIO()
    with StepProgress(out) as p:
        p("[1/2] measure: x")
        p("[2/2] tune: smc")
    assert out.getvalue() == "[1/2] measure: x\n[2/2] tune: smc\n"


def test_steps_on_a_terminal_count_seconds_with_a_bar():
    out = _Tty()
    with StepProgress(out, tick_s=0.05) as p:
        p("[1/3] measure: x")
        time.sleep(0.2)
        p("[2/3] tune: smc")
        time.sleep(0.2)
    text = out.getvalue()
    assert "\r[...] [1/3] measure: x (0 s)" in text and "\r[#..] [2/3] tune: smc" in text
    assert text.count("\n") == 2  # each step ends its own line once
    assert text.count("\r[#..] [2/3] tune: smc") >= 3  # redrawn while it runs
