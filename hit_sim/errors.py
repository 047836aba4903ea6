"""Exception hierarchy: every error hit_sim raises on purpose derives from HitSimError."""

from __future__ import annotations


class HitSimError(Exception):
    """Root of all hit_sim errors."""


class ConfigError(HitSimError, ValueError):
    """A scenario, sweep file or parameter that does not validate (a constructor's argument
    included; run-time misuse of an object, such as time running backwards, stays ValueError).

    The message is one line naming the file, the key path, the bad value and
    what is allowed.
    """


class ModelError(HitSimError):
    """A MuJoCo model that cannot be built or lacks a required element."""


class OutputError(HitSimError):
    """An output folder or file that cannot be written, or would overwrite something not ours."""


class PluginError(ConfigError):
    """A plug-in (system, tracker, subject named by import path) without the interface it needs."""


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived; ``signum`` says which (see :mod:`hit_sim.interrupt`)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum
