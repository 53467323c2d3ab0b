"""Sweep out dirs under hostile or careless use: signed checkpoints (a crafted one runs nothing),
one process per out dir, --resume without a checkpoint, a full disk, a Dask cluster without workers."""

from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from warpwalk import signing
from warpwalk.commands.options import options_named
from warpwalk.errors import UserError
from warpwalk.sweep import CHECKPOINT, HISTORY, read_checkpoint, run_sweep

from support.cli import assert_one_line_error
from support.files import file_size_limit
from support.sweeps import TESTS, results, snapshot, write


class Payload:
    """Unpickling it runs a shell command that creates ``marker``."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def refused(out: Path, config: Path, match: str, **kw) -> None:
    before = snapshot(out)
    with pytest.raises(UserError, match=match) as e, options_named():
        run_sweep(config, out, workers=1, progress=False, **kw)
    assert "\n" not in str(e.value) and snapshot(out) == before


def test_a_crafted_checkpoint_is_refused_before_it_is_unpickled(toy_config, reference, tmp_path, monkeypatch):
    out, marker = tmp_path / "out", tmp_path / "pwned"
    shutil.copytree(reference, out)
    good = (out / CHECKPOINT).read_bytes()
    assert good.startswith(signing.MAGIC)
    crafted = pickle.dumps({"format": "warpwalk-sweep-checkpoint/1", "runs": Payload(marker)})
    for data in (crafted, signing.MAGIC + b"0" * 64 + b"\n" + crafted,  # unsigned, forged HMAC
                 good[:-1] + bytes([good[-1] ^ 1]), good[: len(good) // 2]):  # edited, cut short
        (out / CHECKPOINT).write_bytes(data)
        refused(out, toy_config, "corrupt checkpoint, or not written by this user's warpwalk", resume=True)
        assert not marker.exists()
    # signed with another user's key (HOME elsewhere): refused as well
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "other-user"))
    (out / CHECKPOINT).write_bytes(signing.sign(crafted))
    monkeypatch.undo()
    refused(out, toy_config, "refused without loading it", resume=True)
    assert not marker.exists()
    (out / CHECKPOINT).write_bytes(good)
    assert read_checkpoint(out)["generation"] == 10  # the genuine one still loads


def test_the_key_is_private_and_made_once(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    signed = signing.sign(b"state")
    key = signing.key_path()
    assert key == tmp_path / "warpwalk" / "checkpoint.key" and oct(key.stat().st_mode & 0o777) == "0o600"
    assert signing.verify(signed, "x") == b"state" and signing.sign(b"state") == signed
    key.chmod(0o644)
    with pytest.raises(UserError, match="readable by other users; chmod 600"):
        signing.verify(signed, "x")


def test_a_second_sweep_into_the_same_out_dir_is_refused(toy_config, reference, tmp_path):
    out = tmp_path / "out"
    code = f"import sys; sys.path.insert(0, {str(TESTS)!r}); from warpwalk.sweep import run_sweep; " \
           f"run_sweep({str(toy_config)!r}, {str(out)!r}, workers=1, progress=False)"  # fmt: skip
    first = subprocess.Popen([sys.executable, "-c", code], env={**os.environ, "SWEEP_TOY_SLEEP": "0.3"})
    try:
        deadline = time.monotonic() + 60
        while not (out / CHECKPOINT).exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert first.poll() is None, "the first sweep ended before the second started"
        with pytest.raises(UserError, match="already holds a sweep"):
            run_sweep(toy_config, out, workers=1, progress=False)
        with pytest.raises(UserError, match="another warpwalk process is writing into it"):
            run_sweep(toy_config, out, resume=True, workers=1, progress=False)
    finally:
        assert first.wait(timeout=120) == 0
    assert results(out) == results(reference)  # the first sweep, undisturbed


def test_resume_without_a_checkpoint(toy_config, reference, tmp_path, capsys):
    out = tmp_path / "out"
    shutil.copytree(reference, out)
    (out / CHECKPOINT).unlink()
    refused(out, toy_config, r"--resume: no checkpoint.pkl to continue from, but history.jsonl holds generations",
            resume=True)
    fresh = tmp_path / "fresh"
    run_sweep(toy_config, fresh, resume=True, workers=1, progress=False)
    assert "nothing to resume (no checkpoint.pkl, no history); starting the sweep afresh" in capsys.readouterr().err
    assert results(fresh) == results(reference)


def test_a_full_disk_during_a_sweep_names_the_file(toy_config, tmp_path, capsys):
    out = tmp_path / "out"
    with file_size_limit(6000):
        code = cli_main("optimize", "--sweep", toy_config, "--out", out, "--workers", "1")
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    name = err.removeprefix("warpwalk: error: ").split(":")[0]
    assert Path(name).parent == out and Path(name).name in (CHECKPOINT, HISTORY, "config.json", "summary.json"), err
    assert "File too large" in err
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []


def cli_main(*argv) -> int:
    from warpwalk.commands import cli

    return cli.main([str(a) for a in argv])


def test_a_dask_scheduler_without_workers_times_out(tmp_path, capsys):
    distributed = pytest.importorskip("distributed", reason="needs the 'dask' extra")
    from warpwalk.workers import DaskBackend, DaskOptions

    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp://", host="127.0.0.1",
                                  dashboard_address=None) as c:
        address = c.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        with pytest.raises(UserError, match=r"no Dask worker joined within 1 s"), options_named():
            DaskBackend(address, DaskOptions(worker_timeout=1.0))
        assert_one_line_error(capsys, "no Dask worker joined within 0.5 s", "optimize", "--sweep", write(tmp_path),
                              "--out", tmp_path / "out", "--scheduler", address, "--worker-timeout", "0.5")  # fmt: skip
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("address, tls, needle", [
    ("tls://127.0.0.1:8786", {}, "tls:// needs --tls-ca, --tls-cert and --tls-key"),
    ("tcp://127.0.0.1:8786", {"tls_ca": "ca.pem"}, "--tls-ca: TLS files need a tls:// --scheduler address"),
    ("tls://127.0.0.1:8786", {"tls_ca": "no.pem", "tls_cert": "no.pem", "tls_key": "no.pem"}, "no such readable file"),
    ("inproc://127.0.0.1/1/2", {}, "expected an address tcp://host:port or tls://host:port"),
])  # fmt: skip
def test_dask_security_settings_are_checked(address, tls, needle):
    pytest.importorskip("distributed", reason="needs the 'dask' extra")
    from warpwalk.workers import DaskBackend, DaskOptions

    with pytest.raises(UserError, match=needle), options_named():
        DaskBackend(address, DaskOptions(**tls))


def tls_files(d: Path) -> dict[str, str]:
    """A throw-away certificate authority and one certificate for 127.0.0.1 signed by it (openssl)."""
    def run(*args):
        subprocess.run(["openssl", *args], check=True, cwd=d, capture_output=True)

    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca-key.pem", "-out", "ca.pem", "-days", "1",
        "-subj", "/CN=warpwalk-test-ca")  # fmt: skip
    (d / "ext.cnf").write_text("subjectAltName=IP:127.0.0.1\n")
    run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "key.pem", "-out", "req.csr", "-subj", "/CN=127.0.0.1")
    run("x509", "-req", "-in", "req.csr", "-CA", "ca.pem", "-CAkey", "ca-key.pem", "-CAcreateserial", "-out",
        "cert.pem", "-days", "1", "-extfile", "ext.cnf")  # fmt: skip
    return {"tls_ca": str(d / "ca.pem"), "tls_cert": str(d / "cert.pem"), "tls_key": str(d / "key.pem")}


def test_a_tls_cluster_on_127_0_0_1_evaluates_with_the_tls_options(tmp_path):
    distributed = pytest.importorskip("distributed", reason="needs the 'dask' extra")
    if shutil.which("openssl") is None:
        pytest.skip("needs the openssl command to make test certificates")
    from distributed.security import Security

    import numpy as np

    from warpwalk.workers import DaskBackend, DaskOptions

    f = tls_files(tmp_path)
    security = Security(tls_ca_file=f["tls_ca"], tls_scheduler_cert=f["tls_cert"], tls_scheduler_key=f["tls_key"],
                        tls_worker_cert=f["tls_cert"], tls_worker_key=f["tls_key"], tls_client_cert=f["tls_cert"],
                        tls_client_key=f["tls_key"], require_encryption=True)  # fmt: skip
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls://",
                                  host="127.0.0.1", security=security, dashboard_address=None) as c:  # fmt: skip
        assert c.scheduler_address.startswith("tls://127.0.0.1:")
        backend = DaskBackend(c.scheduler_address, DaskOptions(**f, worker_timeout=10.0))
        try:
            rows = backend.evaluate("sweep_toy:whoami", {}, [{}] * 3, np.arange(3.0)[:, None])
        finally:
            backend.close()
        assert [r["fitness"] for r in rows] == [0.0, 1.0, 2.0]
