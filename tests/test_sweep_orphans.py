"""An episode's child process ends with its sweep: killing the sweep leaves no orphan running."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX process parentage")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (exited, not yet reaped by init) counts as gone
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_a_child_watching_its_sweep_exits_when_the_sweep_is_killed(tmp_path):
    # the "sweep": starts a child that watches it (and would otherwise sleep a minute), prints
    # the child's pid, then waits to be killed
    pid_file = tmp_path / "child.pid"
    child_code = textwrap.dedent(
        f"""
        import os, sys, time
        from ace_bt.sweep import watch_parent
        watch_parent({{parent}}, poll_s=0.05)
        open({str(pid_file)!r}, "w").write(str(os.getpid()))
        time.sleep(60)
        """
    )
    parent_code = textwrap.dedent(
        f"""
        import os, subprocess, sys, time
        code = {child_code!r}.replace("{{parent}}", str(os.getpid()))
        subprocess.Popen([sys.executable, "-c", code])
        time.sleep(60)
        """
    )
    sweep = subprocess.Popen([sys.executable, "-c", parent_code])
    try:
        deadline = time.monotonic() + 30
        while not (pid_file.is_file() and pid_file.read_text()):
            assert time.monotonic() < deadline, "the child never started"
            time.sleep(0.05)
        child = int(pid_file.read_text())
        assert _alive(child)
        sweep.send_signal(signal.SIGTERM)
        sweep.wait(timeout=10)
        deadline = time.monotonic() + 10
        while _alive(child) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(child), "the child outlived its sweep"
    finally:
        sweep.kill()
