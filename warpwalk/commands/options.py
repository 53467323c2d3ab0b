"""How the command line names the library's inputs: by its options (``--out``, not ``out_dir``)."""

from __future__ import annotations

import contextlib

from ..errors import InputError, UserError

# the options of the library's inputs whose names differ from them (any other input ``name``: --name)
OPTIONS = {"out_dir": "--out", "config_path": "--sweep"}


def option(name: str, renamed: dict | None = None) -> str:
    """The option of the library's input ``name`` (a parameter), ``renamed`` by a command or OPTIONS."""
    return {**OPTIONS, **(renamed or {})}.get(name, f"--{name.replace('_', '-')}")


@contextlib.contextmanager
def options_named(renamed: dict | None = None):
    """Turn a library's InputError into a UserError that names the command's options (``option``)."""
    try:
        yield
    except InputError as e:
        raise UserError(e.spelled(lambda name: option(name, renamed))) from None
