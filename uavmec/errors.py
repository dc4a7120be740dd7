"""The project's errors: what library code raises for bad input, apart from the CLIs.

:class:`UsageError` is a bad value of a command, config or call, its message naming the
field and what it accepts; the command lines print it as one line and exit 2
(:mod:`uavmec.cli`). A bad scenario is :class:`uavmec.env.config.ConfigError`, a
:class:`ValueError` naming the env key.
"""

from __future__ import annotations

__all__ = ["UsageError"]


class UsageError(ValueError):
    """A bad command-line value; the message names the field and its allowed values."""
