"""CLI basics: help, MJCF export, bad arguments."""

import pytest

from support.cli import run_cli

mujoco = pytest.importorskip("mujoco", reason="MJCF loading needs the 'test' extra")


def test_help_lists_commands():
    r = run_cli("--help")
    assert r.returncode == 0
    for cmd in ("mjcf", "bench"):
        assert cmd in r.stdout


def test_mjcf_command_writes_loadable_model(tmp_path):
    out = tmp_path / "bip.xml"
    r = run_cli("mjcf", str(out))
    assert r.returncode == 0, r.stderr
    m = mujoco.MjModel.from_xml_path(str(out))
    assert (m.nq, m.nv) == (41, 34)


@pytest.mark.parametrize("args", [["frobnicate"], ["bench", "--candidates", "x"], ["mjcf"]])
def test_bad_arguments_one_line_exit_2(args):
    r = run_cli(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warpwalk: error:")


def test_mjcf_unwritable_directory(tmp_path):
    r = run_cli("mjcf", str(tmp_path / "no" / "such" / "dir" / "bip.xml"))
    assert r.returncode == 2 and "does not exist" in r.stderr
