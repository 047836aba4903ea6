"""Name registries for the pluggable families: systems, low-level trackers, subjects.

A scenario names its system, tracker and subject by a short registered name
(``hit``, ``mif``, ``s1``) or by an import path ``package.module:Name``. The
built-ins register themselves from their own modules with the ``register``
decorator; to keep ``hit_sim.scenario`` free of import cycles a registry
imports those modules only on its first lookup.

    >>> from hit_sim.registry import SYSTEMS
    >>> @SYSTEMS.register("my_system")
    ... class MySystem: ...
    >>> SYSTEMS.get("my_system") is MySystem
    True
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Generic, TypeVar

from hit_sim.errors import ConfigError

__all__ = ["LOW_TRACKERS", "SUBJECTS", "SYSTEMS", "Registry", "import_object"]

T = TypeVar("T")


# An import path or a module's error is shown in a message up to this many characters (chosen: a
# message stays one readable line whatever a scenario holds).
SHOWN_CHARS = 120


def _cut(text: str) -> str:
    """``text`` cut to ``SHOWN_CHARS``, saying how long it was."""
    return text if len(text) <= SHOWN_CHARS else f"{text[:SHOWN_CHARS]}... ({len(text)} characters)"


def _shown(value: object) -> str:
    """``repr(value)``, cut (:func:`_cut`)."""
    return _cut(repr(value))


def import_object(path: str) -> Any:
    """Import ``package.module:Name`` (``Name`` may be dotted) and return the object.

    Raises:
        ConfigError: malformed path, module that does not import, missing attribute.
    """
    module_name, sep, attr_path = path.partition(":")
    if not sep or not module_name or not attr_path:
        raise ConfigError(f"malformed import path {_shown(path)}; expected 'package.module:Name'")
    try:
        obj: Any = importlib.import_module(module_name)
    except Exception as exc:  # an import path is user input: any failure is a config error
        raise ConfigError(
            f"cannot import module {_shown(module_name)}: {type(exc).__name__}: {_cut(' '.join(str(exc).split()))}"
        ) from exc
    for attr in attr_path.split("."):
        try:
            obj = getattr(obj, attr)
        except AttributeError:
            raise ConfigError(f"module {_shown(module_name)} has no attribute {_shown(attr_path)}") from None
    return obj


class Registry(Generic[T]):
    """A mapping from short names to objects (classes or factories) of one kind.

    Args:
        kind: what the registry holds, singular, used in messages ("system").
        modules: modules that register the built-ins; imported on the first
            lookup. One that fails to import raises: that is a bug.
    """

    def __init__(self, kind: str, modules: Sequence[str] = ()) -> None:
        if not kind:
            raise ConfigError(f"Registry kind must be a non-empty string, got {kind!r}")
        self.kind = kind
        self._modules = tuple(modules)
        self._entries: dict[str, T] = {}
        self._resolvers: list[tuple[Callable[[str], T | None], str]] = []
        self._loaded = False

    # -- registration ------------------------------------------------------
    def register(self, name: str) -> Callable[[T], T]:
        """Decorator registering the decorated object under ``name``.

        Re-registering the same object is a no-op (modules may be re-imported);
        registering a different object under a taken name is an error.
        """
        if not isinstance(name, str) or not name or ":" in name:
            raise ConfigError(f"{self.kind} name must be a non-empty string without ':' (got {name!r})")

        def decorator(obj: T) -> T:
            previous = self._entries.get(name)
            if previous is not None and previous is not obj and _qualname(previous) != _qualname(obj):
                raise ConfigError(
                    f"{self.kind} {name!r} is already registered to {_qualname(previous)}, got {_qualname(obj)}; "
                    f"expected a name not taken"
                )
            self._entries[name] = obj
            return obj

        return decorator

    def add_resolver(self, resolve: Callable[[str], T | None], what: str) -> None:
        """Names outside the registered ones that ``resolve`` makes an object for (None for the rest),
        e.g. a generated population's people; ``what`` describes them in messages."""
        if all(r is not resolve for r, _ in self._resolvers):
            self._resolvers.append((resolve, what))

    @property
    def generated(self) -> tuple[str, ...]:
        """What the resolvers' names are, for messages (``"a generated person pop<seed>-<index>"``)."""
        self._load()
        return tuple(what for _, what in self._resolvers)

    def _resolve(self, name: str) -> T | None:
        for resolve, _ in self._resolvers:
            obj = resolve(name)
            if obj is not None:
                return obj
        return None

    # -- lookup ------------------------------------------------------------
    def _load(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        for module in self._modules:
            importlib.import_module(module)

    def names(self) -> tuple[str, ...]:
        """Registered names, sorted."""
        self._load()
        return tuple(sorted(self._entries))

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._entries or (isinstance(name, str) and self._resolve(name) is not None)

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    def get(self, name_or_path: str) -> T:
        """The object registered as ``name_or_path``, or imported from ``module:Name``.

        Raises:
            ConfigError: unknown name (the message lists the registered names)
                or an import path that does not resolve.
        """
        self._load()
        if not isinstance(name_or_path, str):
            raise ConfigError(f"{self.kind} must be a name or import path string (got {_shown(name_or_path)})")
        if ":" in name_or_path:
            return import_object(name_or_path)  # type: ignore[no-any-return]
        try:
            return self._entries[name_or_path]
        except KeyError:
            obj = self._resolve(name_or_path)
            if obj is not None:
                return obj
            raise ConfigError(
                f"unknown {self.kind} {_shown(name_or_path)}; {self.describe_allowed()}"
            ) from None

    def describe_allowed(self) -> str:
        """Human-readable list of what ``get`` accepts, for error messages."""
        names = ", ".join(self.names()) or "none registered"
        more = "".join(f", {what}" for _, what in self._resolvers)
        return f"registered {self.kind}s: {names}{more}, or an import path 'package.module:Name'"

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, names={list(self._entries)})"


def _qualname(obj: Any) -> str:
    return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', repr(obj))}"


SYSTEMS: Registry[Any] = Registry("system", modules=("hit_sim.systems",))
LOW_TRACKERS: Registry[Any] = Registry("low-level tracker", modules=("hit_sim.intention.mif", "hit_sim.intention.hmm"))
SUBJECTS: Registry[Any] = Registry("subject", modules=("hit_sim.human.subjects", "hit_sim.human.population"))
