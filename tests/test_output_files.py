"""Atomic outputs (warpwalk.files): a command's outputs appear together or not at all, output folders
are checked by creating a file there, errors name the user's path (never the temporary file), a
full disk is a one-line error, and an out-dir lock keeps a second process out."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from support.files import file_size_limit
from warpwalk import files, usd_export
from warpwalk.errors import UserError
from warpwalk.files import atomic_write_text, check_output_dir, dir_lock, output_group
from warpwalk.poses import standing_pose
from warpwalk.recording import record_frames


def leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.startswith("."))


def test_output_group_writes_all_or_nothing(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old")
    with pytest.raises(RuntimeError, match="second output failed"):
        with output_group():
            atomic_write_text(a, "new")
            assert a.read_text() == "old"  # renamed only at the end of the group
            raise RuntimeError("second output failed")
    assert a.read_text() == "old" and not b.exists() and leftovers(tmp_path) == []
    with output_group():
        atomic_write_text(a, "new")
        with output_group():  # a nested group joins the outer one
            atomic_write_text(b, "B")
        assert not b.exists()
    assert (a.read_text(), b.read_text()) == ("new", "B") and leftovers(tmp_path) == []


def test_output_folder_is_checked_by_creating_a_file(tmp_path):
    assert check_output_dir(tmp_path / "x.usda") == tmp_path and leftovers(tmp_path) == []
    with pytest.raises(UserError, match=r"/proc/x.usda: directory /proc is not writable"):
        check_output_dir("/proc/x.usda")  # os.access says root may write there; creating a file says not
    with pytest.raises(UserError, match="does not exist"):
        check_output_dir(tmp_path / "no" / "x.png")


def test_write_errors_name_the_target_not_the_temporary(tmp_path, monkeypatch):
    target = tmp_path / "out.json"

    def full_disk(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full_disk)
    with pytest.raises(OSError) as e:
        atomic_write_text(target, "{}")
    assert e.value.filename == str(target) and e.value.errno == errno.ENOSPC
    assert not target.exists() and leftovers(tmp_path) == []


@pytest.fixture(scope="module")
def recording(model):
    q = np.tile(standing_pose(model), (120, 1))
    return record_frames(model, np.arange(120) / 60.0, q, 60.0)


@pytest.mark.parametrize("ext", [".usda", ".usdc"])
def test_usd_on_a_full_disk_is_one_line_naming_the_file(model, recording, tmp_path, ext):
    target = tmp_path / f"walk{ext}"
    with pytest.raises(UserError) as e, file_size_limit(4096):
        usd_export.export_usd(model, recording, target)
    msg = str(e.value)
    assert msg.startswith(f"{target}: USD export failed: ") and "\n" not in msg and len(msg) < 300, msg
    assert "File too large" in msg and ".walk" not in msg  # pxr's reason, not the temporary file
    assert not target.exists() and leftovers(tmp_path) == []


def test_usdz_cut_short_by_a_full_disk_is_refused(model, recording, tmp_path, monkeypatch):
    """On a full disk (tmpfs filled, measured) pxr's usdz packaging returns success for an archive
    cut at the disk's end; here the packager writes such a truncated archive."""
    package = usd_export.UsdUtils.CreateNewUsdzPackage

    def truncated(asset, dest):
        assert package(asset, dest)
        data = Path(dest).read_bytes()
        Path(dest).write_bytes(data[: len(data) * 3 // 4])
        return True

    target = tmp_path / "walk.usdz"
    usd_export.export_usd(model, recording, target)
    with zipfile.ZipFile(target) as z:
        assert z.testzip() is None and z.namelist() == ["walk.usdc"]
    before = target.read_bytes()
    monkeypatch.setattr(usd_export.UsdUtils, "CreateNewUsdzPackage", truncated)
    with pytest.raises(UserError, match=r"walk.usdz: USD export failed: the usdz archive was written incompletely"):
        usd_export.export_usd(model, recording, target)
    assert target.read_bytes() == before and leftovers(tmp_path) == []  # the previous file is kept


def test_dir_lock_refuses_a_second_process(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from warpwalk.files import dir_lock\n"
        f"with dir_lock({str(tmp_path)!r}):\n    print('held', flush=True); time.sleep(60)")],
        stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(UserError, match="another warpwalk process is writing into it"):
            with dir_lock(tmp_path):
                pass
    finally:
        holder.kill()
        holder.wait()
    with dir_lock(tmp_path), dir_lock(tmp_path):  # free again once the holder is gone; re-entrant
        pass
    assert os.listdir(tmp_path) == [files.LOCK_FILE]
