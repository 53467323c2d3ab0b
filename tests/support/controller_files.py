"""Controller files for tests built from the default's text."""

from warpwalk.controller import default_controller_path


def default_without_liquid_sets() -> str:
    """The default controller file's text without its deep-, heavy- and deep-heavy-liquid sets, so that a test
    can change the base's curves or give its own sets. The sets must be walk.toml's last three tables,
    [deep_liquid], [heavy_liquid] then [deep_heavy_liquid] (checked), so that cutting them drops nothing else."""
    base, sep, tables = default_controller_path().read_text().partition("\n[deep_liquid]")
    deep, sep2, rest = tables.partition("\n[heavy_liquid]")
    heavy, sep3, deep_heavy = rest.partition("\n[deep_heavy_liquid]")
    assert sep and sep2 and sep3 and "\n[" not in deep + heavy + deep_heavy, (
        "walk.toml: [deep_liquid], [heavy_liquid] then [deep_heavy_liquid] must be its last tables"
    )
    return base


def default_liquid_sets(deep_heavy: bool = True) -> str:
    """The default controller file's liquid sets (its last tables, as default_without_liquid_sets cuts them),
    without the deep-heavy set unless ``deep_heavy``."""
    sets = "\n[deep_liquid]" + default_controller_path().read_text().partition("\n[deep_liquid]")[2]
    return sets if deep_heavy else sets.partition("\n[deep_heavy_liquid]")[0] + "\n"
