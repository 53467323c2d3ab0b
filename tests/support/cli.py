"""Running the command line in the tests: in a subprocess (``run_cli``) or in this process (``run_main``)."""

from __future__ import annotations

import subprocess
import sys

from warpwalk.commands import cli


def run_cli(*args, timeout=600):
    """Run ``warpwalk ARGS`` in a subprocess; returns CompletedProcess (text)."""
    return subprocess.run(
        [sys.executable, "-m", "warpwalk", *args], capture_output=True, text=True, timeout=timeout
    )


def run_main(capsys, *argv) -> tuple[int, str, str]:
    """``warpwalk ARGV`` in this process: (exit code, stdout, stderr)."""
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(capsys, needle: str, *argv) -> None:
    code, out, err = run_main(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1 and lines[0].startswith("warpwalk: error:"), err
    assert needle in lines[0], lines[0]


def no_simulation(*_, **__):
    raise AssertionError("simulated before the inputs were checked")
