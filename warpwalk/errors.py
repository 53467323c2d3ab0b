"""Errors in the user's input."""


class UserError(Exception):
    """An error in the user's input: reported as one line, without a traceback."""


class _Fields(dict):
    """The values of an InputError's fields; a field without a value names an input, spelled by ``spell``."""

    def __init__(self, values: dict, spell):
        super().__init__(values)
        self.spell = spell

    def __missing__(self, name: str) -> str:
        return self.spell(name)


class InputError(UserError):
    """A UserError that names inputs of a library call. ``template`` is a ``str.format`` text (not an
    f-string): a field given in ``values`` shows that value, any other field names the input of that
    parameter, as ```name``` in the library's text and as a front end calls it with ``spelled`` (the
    command line: its option)."""

    def __init__(self, template: str, **values):
        self.template, self.values = template, values
        super().__init__(self.spelled(lambda name: f"`{name}`"))

    def spelled(self, spell) -> str:
        """The text with each input named ``spell(parameter name)``."""
        return self.template.format_map(_Fields(self.values, spell))
