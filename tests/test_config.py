"""Character config validation: every bad input is one line on stderr and exit code 2."""

import re
from pathlib import Path

import pytest

from support.cli import run_cli
from warpwalk.character import default_character_path, load_character_config
from warpwalk.errors import UserError

BIP = default_character_path().read_text()


def _bad(tmp_path, text):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda s: s.replace("principal_inertia", "principal_inertai", 1), "principal_inertai"),
        (lambda s: s.replace("mass = 12.9", "mass = -1.0", 1), "mass"),
        (lambda s: s.replace('type = "ball"', 'type = "slider"', 1), "slider"),
        (lambda s: s.replace('parent = "pelvis"', 'parent = "pelvs"', 1), "pelvs"),
        (lambda s: s.replace("normal_stiffness = 2.0e5", 'normal_stiffness = "stiff"', 1), "normal_stiffness"),
        (lambda s: s.replace("[0.0, 1.035, 0.2]", "[0.0, 1.035]", 1), "root_position"),
        (lambda s: s.replace("timestep = 0.0005", "timestep = 0.0005\ntimestep = 1.0", 1), "TOML"),
        (lambda s: s.replace("axis = [1.0, 0.0, 0.0]", "axis = [1.0, 1.0, 0.0]", 1), "unit vector"),
    ],
)
def test_bad_character_is_one_line_exit_2(tmp_path, edit, needle):
    bad = _bad(tmp_path, edit(BIP))
    with pytest.raises(UserError) as e:
        load_character_config(bad)
    msg = str(e.value)
    assert str(bad) in msg and needle in msg and "\n" not in msg
    out = tmp_path / "out.xml"
    r = run_cli("mjcf", str(out), "--character", str(bad))
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warpwalk: error:") and needle in lines[0]
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_missing_file_and_key_name(tmp_path):
    with pytest.raises(UserError, match="no such file"):
        load_character_config(tmp_path / "nope.toml")
    no_contact = re.sub(r"\[contact\].*?\n\n", "", BIP, flags=re.S)
    with pytest.raises(UserError, match=r"contact: missing required key"):
        load_character_config(_bad(tmp_path, no_contact))


def test_default_character_loads():
    cfg = load_character_config()
    assert len(cfg.body) == 15 and len(cfg.joint) == 14
    assert abs(sum(b.mass for b in cfg.body) - 70.4) < 1e-9
    types = [j.type for j in cfg.joint]
    assert (types.count("ball"), types.count("hinge"), types.count("universal")) == (6, 6, 2)
    tl = {j.name: j.torque_limit for j in cfg.joint}
    assert tl["lHip"] == tl["rKnee"] == 200.0 and tl["lAnkle"] == tl["torso_head"] == 100.0
    assert Path(default_character_path()).name == "bip.toml"
