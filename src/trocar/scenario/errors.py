"""The one exception of the scenario package."""

from __future__ import annotations

from trocar.errors import TrocarError


class ScenarioError(TrocarError, ValueError):
    """A scenario file or value is invalid.

    The message names the offending key by its dotted path (for example ``motion.tip_speed``),
    what was given and what is allowed.

    Attributes:
        key: Dotted path of the offending key, or ``""`` when the whole file is at fault (missing
            file, TOML syntax error).
    """

    def __init__(self, message: str, *, key: str = "") -> None:
        """Store the message and the dotted key it is about."""
        super().__init__(message)
        self.key = key
