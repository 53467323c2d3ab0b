"""Controller files for tests built from the default's text."""

from warpwalk.controller import default_controller_path


def default_without_heavy_set() -> str:
    """The default controller file's text without its heavy-liquid set (walk.toml's last table), so that a
    test can change the base's curves or give its own set."""
    return default_controller_path().read_text().split("\n[heavy_liquid]")[0]
