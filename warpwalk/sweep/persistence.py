"""What a sweep keeps in its out dir (every write atomic except the history append):

- ``config.toml`` (copy of the sweep file), ``config.json`` (resolved config, fingerprint, cells);
- ``checkpoint.pkl``, rewritten after every generation, signed with the user's key
  (``warpwalk.signing``: refused unread if foreign or edited): each optimizer's
  ``es.pickle_dumps()`` with its RNG, best-so-far and counters, the generation counter, the config
  fingerprint, and the length and a running SHA-256 of the history written so far;
- ``history.jsonl``: one line per run and generation: ``run``, ``name``, ``generation`` (1-based),
  ``evaluations`` (cumulative, that run), ``fitness`` (the population's raw values, null = failed),
  ``failed``, ``generation_best``, ``best`` (best so far), ``sigma``, ``metrics`` (of the
  generation's best candidate). Lines are appended and fsynced before the checkpoint that covers
  them; a resume cuts what a checkpoint does not cover;
- ``best/<run-name>.json``: ``{"names", "values", "cell", "replay", "fitness", "metrics",
  "generation"}`` of the run's best finite candidate (no file while a run has none; ``replay`` = the
  space's, {} if none), the input of ``warpwalk walk --params``, ``export``, ``plot`` and ``combine``;
- ``summary.json`` (``warpwalk.sweep.driver``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pickle
from pathlib import Path

from .. import signing
from ..errors import InputError, UserError
from ..files import atomic_write_bytes, atomic_write_text
from .engine import Run

CHECKPOINT_FORMAT = "warpwalk-sweep-checkpoint/1"
CHECKPOINT, HISTORY, SUMMARY, BEST_DIR = "checkpoint.pkl", "history.jsonl", "summary.json", "best"
EMPTY_CHAIN = hashlib.sha256().hexdigest()


def fingerprint(resolved: dict) -> str:
    """SHA-256 of the canonical JSON of a resolved config: a checkpoint only resumes the sweep it came from."""
    text = json.dumps([CHECKPOINT_FORMAT, resolved], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


@dataclasses.dataclass
class SweepState:
    """Everything a checkpoint holds."""

    fingerprint: str
    runs: list[Run]
    generation: int = 0  # generations completed
    history_bytes: int = 0  # length of history.jsonl covered by this state
    history_sha256: str = EMPTY_CHAIN  # chain() of those bytes
    wall_seconds: float = 0.0  # time spent in generations, all sessions [s]

    def payload(self) -> bytes:
        state = {**dataclasses.asdict(dataclasses.replace(self, runs=[])), "runs": [r.to_state() for r in self.runs]}
        return pickle.dumps({"format": CHECKPOINT_FORMAT, **state})


def read_checkpoint(out_dir: str | Path) -> dict:
    """The checkpoint of sweep dir ``out_dir`` as plain data (optimizers still pickled); UserError if corrupt
    or not signed with this user's key (``warpwalk.signing``)."""
    path = Path(out_dir) / CHECKPOINT
    payload = signing.verify(path.read_bytes(), str(path))  # before unpickling: pickle can run code
    try:
        state = pickle.loads(payload)
        if state.pop("format") != CHECKPOINT_FORMAT:
            raise ValueError("unknown format")
        if set(state) != {f.name for f in dataclasses.fields(SweepState)}:
            raise ValueError(f"unexpected keys {sorted(state)}")
        return state
    except Exception as e:  # any unpickling failure means a damaged file
        msg = str(e).splitlines()[0] if str(e) else ""
        raise InputError("{path}: corrupt checkpoint ({kind}: {msg}); use another {out_dir}", path=path,
                         kind=type(e).__name__, msg=msg) from None  # fmt: skip


def restore(out: Path, fp: str) -> SweepState:
    """The sweep state of ``out``'s checkpoint, after checking it belongs to this config and matches the history."""
    state = read_checkpoint(out)
    if state["fingerprint"] != fp:
        raise InputError("{path}: checkpoint of a different sweep config or {seed} (fingerprint mismatch); resume "
                         "with the original ones or choose another {out_dir}", path=out / CHECKPOINT)  # fmt: skip
    try:
        sweep = SweepState(**{**state, "runs": [Run.from_state(r) for r in state["runs"]]})
    except Exception as e:
        raise UserError(f"{out / CHECKPOINT}: corrupt checkpoint ({type(e).__name__})") from None
    history = out / HISTORY
    head = history.read_bytes()[: sweep.history_bytes] if history.exists() else b""
    if len(head) != sweep.history_bytes or chain(EMPTY_CHAIN, head) != sweep.history_sha256:
        raise UserError(f"{history}: does not match {CHECKPOINT} (truncated or edited); cannot resume")
    return sweep


def chain(digest: str, data: bytes) -> str:
    """Running hash of history lines: digest <- SHA-256(digest + line) for each line of ``data``."""
    for line in data.splitlines(keepends=True):
        digest = hashlib.sha256(bytes.fromhex(digest) + line).hexdigest()
    return digest


def create_out_dir(out: Path, config_path: Path, resolved: dict, fp: str, cells: list[dict]) -> None:
    """Create the out dir of a new sweep: config copy, resolved config, empty history."""
    (out / BEST_DIR).mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out / "config.toml", config_path.read_bytes())
    atomic_write_text(out / "config.json", json.dumps({"fingerprint": fp, "config": resolved, "runs": cells}, indent=1))
    atomic_write_bytes(out / HISTORY, b"")


def append_history(out: Path, sweep: SweepState, lines: list[dict]) -> None:
    """Append one generation's history lines, fsynced, and account for them in ``sweep``."""
    data = "".join(json.dumps(line, allow_nan=False) + "\n" for line in lines).encode()
    try:
        with open(out / HISTORY, "ab") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as e:  # a failed write names no file (disk full): name the history
        raise OSError(e.errno, e.strerror or str(e), str(out / HISTORY)) from None
    sweep.history_bytes += len(data)
    sweep.history_sha256 = chain(sweep.history_sha256, data)


def write_checkpoint(out: Path, sweep: SweepState) -> None:
    """Rewrite the signed checkpoint of ``sweep``."""
    atomic_write_bytes(out / CHECKPOINT, signing.sign(sweep.payload()))


def write_best(out: Path, run: Run) -> None:
    """Write ``best/<run-name>.json`` of ``run`` if it has a best candidate."""
    if run.best is not None:
        atomic_write_text(out / BEST_DIR / f"{run.cell['name']}.json", json.dumps(run.best_record(), indent=1))


def check_out_dir(out: Path, resume: bool) -> bool:
    """Whether ``out`` holds a checkpoint to resume; UserError if it holds a sweep and resume is off, or
    if resume is on and it holds a history but no checkpoint (resuming would start from generation 0)."""
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: exists and is not a directory")
    has_checkpoint, history = (out / CHECKPOINT).exists(), out / HISTORY
    if not resume and (has_checkpoint or history.exists()):
        raise InputError("{out}: already holds a sweep; pass {resume} to continue it, or choose another {out_dir}",
                         out=out)  # fmt: skip
    if resume and not has_checkpoint and history.exists() and history.stat().st_size > 0:
        raise InputError("{out}: {resume}: no {checkpoint} to continue from, but {history} holds generations; "
                         "restore the checkpoint or choose another {out_dir}", out=out, checkpoint=CHECKPOINT,
                         history=HISTORY)  # fmt: skip
    return resume and has_checkpoint
