"""Exceptions that mean "the user asked for something we cannot do".

The CLI turns these into one-line messages and exit code 2; everything else
is a bug and keeps its traceback.
"""


class SceneError(ValueError):
    """A scene or sweep file is invalid.

    The message names the field (dotted key), the offending value and the
    allowed range or choices.
    """
