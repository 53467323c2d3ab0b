"""Controller files for tests built from the default's text."""

from warpwalk.controller import default_controller_path


def default_without_heavy_set() -> str:
    """The default controller file's text without its heavy-liquid set, so that a test can change the base's
    curves or give its own set. The set must be walk.toml's last table (checked), so that cutting it drops
    nothing else."""
    base, sep, table = default_controller_path().read_text().partition("\n[heavy_liquid]")
    assert sep and "\n[" not in table, "walk.toml: [heavy_liquid] must be its last table"
    return base
