"""Scenario files: YAML → validated :class:`~hit_sim.config.Scenario`, and back.

The schema is the dataclass tree in :mod:`hit_sim.config`; field metadata
(``lo``/``hi`` inclusive bounds, ``choices``, ``doc``) drives validation, so
this module holds no second copy of the parameters. Every problem raises
:class:`~hit_sim.errors.ConfigError` with one line::

    <file>: <key.path>: <what is wrong> (got <value>; expected <what is allowed>)

Typing rules: ``bool`` is not a number; an ``int`` is accepted for a
``float``; YAML lists become tuples (nested ones too); floats must be finite.
A file may start with ``base: other.yaml`` (relative to the file) to inherit
from another scenario; mappings merge key by key, everything else replaces.
Wherever a scenario or sweep file is named (the command lines, ``base:``, the
Gymnasium and dm_env faces), a shipped file may be named instead: ``hit`` or
``hit.yaml`` is ``scenarios/hit.yaml`` unless a file of that name exists there
(:func:`find_file`).

Command line: ``python -m hit_sim.scenario --reference`` prints the commented
reference scenario (committed as ``scenarios/reference.yaml``);
``python -m hit_sim.scenario FILE [--set k=v ...]`` validates a file and
prints the resolved scenario.
"""

from __future__ import annotations

if __name__ == "__main__":  # a stop signal while this command loads waits for interrupt.command
    from hit_sim.interrupt import hold_while_loading

    hold_while_loading()

import contextlib
import dataclasses
import difflib
import math
import re
import sys
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from hit_sim import config
from hit_sim.cli import OneLineParser, fail
from hit_sim.config import Scenario
from hit_sim.constants import CAMERAS, NUM_PARTS, SCENARIOS_DIR
from hit_sim.errors import ConfigError
from hit_sim.registry import LOW_TRACKERS, SUBJECTS, SYSTEMS, Registry, import_object

__all__ = [
    "apply_overrides",
    "dump_scenario",
    "find_file",
    "load_scenario",
    "load_yaml",
    "parse_override",
    "read_limited",
    "reference_yaml",
    "scenario_from_dict",
    "scenario_to_dict",
    "set_dotted",
    "shipped_names",
]

# Keys whose string value must name a registry entry (or be an import path).
_REGISTRY_KEYS: dict[str, Registry[Any]] = {
    "system": SYSTEMS,
    "human.subject": SUBJECTS,
    "tracking.low.kind": LOW_TRACKERS,
}


# --------------------------------------------------------------------------
# YAML
# --------------------------------------------------------------------------
class _StrictLoader(yaml.SafeLoader):
    """Safe loader that rejects duplicate keys and reads ``1e-3`` as a float.

    PyYAML follows YAML 1.1, where a float needs a dot (``1.0e-3``); people
    write ``1e-3`` and mean a number.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode):  # `? [a, b]`: a list or mapping as a key
                raise yaml.constructor.ConstructorError(
                    None, None, "a key must be a plain name, not a list or mapping", key_node.start_mark
                )
            key = self.construct_object(key_node, deep=True)  # type: ignore[no-untyped-call]
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_FLOAT_RE = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_StrictLoader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_RE, list("-+0123456789."))


def _yaml_error_line(source: str, exc: yaml.YAMLError) -> str:
    """One line for a YAML error: position, and the problem (tags get a plain explanation)."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc)
    problem = " ".join(str(problem).split())
    if "could not determine a constructor for the tag" in problem:
        tag = problem.split("tag", 1)[-1].strip().strip("'\"")
        tag = tag.removeprefix("'").replace("tag:yaml.org,2002:", "!!")
        return (
            f"{source}: {where}YAML tag not allowed (got {tag}; expected plain YAML: "
            "mappings, lists, numbers, strings, booleans, null)"
        )
    context = getattr(exc, "context", None)
    detail = f"{' '.join(str(context).split())}, {problem}" if context else problem
    return f"{source}: {where}malformed YAML: {detail}"


def shipped_names() -> list[str]:
    """The names of the scenario and sweep files that ship with hit_sim (``hit``, ``ablation``, ...)."""
    return sorted(p.stem for p in SCENARIOS_DIR.glob("*.yaml"))


def find_file(ref: str | Path, folder: Path | None = None) -> Path:
    """The file a scenario or sweep reference names: a path (relative to ``folder``, else the working
    directory) where that file exists, else for a bare name (``hit`` or ``hit.yaml``) that name's
    ``.yaml`` file there, else the shipped file of that name.

    A file beside the referring one wins over a shipped file of the same name; a reference with a
    folder in it is only ever that path. One that names nothing comes back as the path it names, for
    the caller's "file not found".
    """
    p = Path(ref)
    candidate = p if folder is None or p.is_absolute() else folder / p
    if candidate.is_file() or p.parent != Path("."):
        return candidate
    name = p.name if p.suffix == ".yaml" else f"{p.name}.yaml"
    for found in (candidate.with_name(name), SCENARIOS_DIR / name):
        if found.is_file():
            return found
    return candidate


def _or_shipped() -> str:
    return f"or a shipped name: {', '.join(shipped_names())}"


def relative_or_shipped(folder: Path) -> str:
    """What a ``base:`` reference in ``folder`` may name, for an error's "expected" part."""
    return f"a scenario file relative to {folder}, {_or_shipped()}"


def _not_found(p: Path, what: str) -> str:
    return f"{p}: file not found (got {p}; expected an existing {what} YAML file, {_or_shipped()})"


def read_limited(path: Path, limit: int, expected: str) -> bytes:
    """The bytes of ``path``, read no further than ``limit`` (a device or a pipe has no size to check
    first).

    Raises:
        ConfigError: the file holds more than ``limit`` bytes (one line; ``expected`` says what
            it should be).
        OSError: as ``open`` and ``read`` raise it.
    """
    with path.open("rb") as fh:
        raw = fh.read(limit + 1)
    if len(raw) > limit:
        raise ConfigError(f"{path}: too large (got more than {limit} bytes; expected {expected} of at most "
                          f"{limit} bytes)")
    return raw


def load_yaml(path: str | Path, what: str = "scenario") -> Any:
    """Read one YAML document with the strict safe loader.

    Raises:
        ConfigError: missing/unreadable file or malformed YAML (one line).
    """
    p = Path(path)
    try:
        text = read_limited(p, MAX_YAML_BYTES, f"a {what} file").decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(_not_found(p, what)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read {what} file ({type(exc).__name__}: {exc})") from None
    return parse_yaml(text, str(p))


# Bounds on what a scenario or sweep file may expand to: far beyond any real file, far below
# what a few hundred bytes of nested aliases ("billion laughs") or brackets would build.
MAX_YAML_BYTES = 1_000_000  # a file is read no further than this (the reference scenario is 13 kB)
MAX_YAML_VALUES = 20_000
MAX_YAML_DEPTH = 40
MAX_BASE_CHAIN = 16


def parse_yaml(text: str, source: str) -> Any:
    """Parse YAML text with the strict safe loader; errors name ``source``.

    The document, with its aliases expanded, may hold at most ``MAX_YAML_VALUES``
    values nested at most ``MAX_YAML_DEPTH`` deep.
    """
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - _StrictLoader is a SafeLoader
    except yaml.YAMLError as exc:
        raise ConfigError(_yaml_error_line(source, exc)) from None
    except RecursionError:
        raise ConfigError(f"{source}: nested too deeply (expected at most {MAX_YAML_DEPTH} levels)") from None
    _check_size(data, source)
    return data


def _check_size(data: Any, source: str) -> None:
    """Count the values of ``data`` as a tree (an alias counts each time it is used)."""
    count = 0
    stack: list[tuple[Any, int]] = [(data, 0)]
    while stack:
        value, depth = stack.pop()
        count += 1
        if count > MAX_YAML_VALUES:
            raise ConfigError(f"{source}: too large once its aliases are expanded (got more than "
                              f"{MAX_YAML_VALUES} values; expected a scenario or sweep file)")
        if depth > MAX_YAML_DEPTH:
            raise ConfigError(f"{source}: nested too deeply (expected at most {MAX_YAML_DEPTH} levels)")
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value)


# --------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------
def _fmt(value: Any) -> str:
    text = repr(value) if isinstance(value, str) else yaml_flow(value)
    return text if len(text) <= 80 else text[:77] + "..."


def yaml_flow(value: Any) -> str:
    """``value`` written as a one-line YAML flow scalar/collection."""
    if isinstance(value, tuple):
        value = _to_plain(value)
    text = yaml.safe_dump(value, default_flow_style=True, width=10**6, sort_keys=False).strip()
    return text.removesuffix("\n...").removesuffix("...").strip()


def _error(source: str, key: str, what: str, got: Any, expected: str) -> ConfigError:
    loc = f"{source}: {key}: " if key else f"{source}: "
    return ConfigError(f"{loc}{what} (got {_fmt(got)}; expected {expected})")


_HINTS_CACHE: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS_CACHE:
        _HINTS_CACHE[cls] = typing.get_type_hints(cls, vars(config))
    return _HINTS_CACHE[cls]


def _type_name(tp: Any) -> str:
    if tp is type(None):
        return "null"
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_type_name(args[0])}"
        return f"[{', '.join(_type_name(a) for a in args)}]"
    return {float: "float", int: "int", str: "string", bool: "true/false"}.get(tp, str(tp))


def _bounds_text(meta: Mapping[str, Any]) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and hi is not None:
        return f"{lo} <= value <= {hi}"
    return f"value >= {lo}" if lo is not None else f"value <= {hi}"


def _convert(value: Any, tp: Any, key: str, source: str, meta: Mapping[str, Any]) -> Any:
    """Check ``value`` against the annotation ``tp`` and return it in canonical form."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, key, source)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None:
            if type(None) in args:
                return None
            raise _error(source, key, "null not allowed", value, _type_name(tp))
        others = [a for a in args if a is not type(None)]
        last: ConfigError | None = None
        for arg in others:
            try:
                return _convert(value, arg, key, source, meta)
            except ConfigError as exc:
                last = exc
        if len(others) == 1 and last is not None:
            raise last
        raise _error(source, key, "wrong type", value, _type_name(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise _error(source, key, "wrong type", value, _type_name(tp))
        if len(args) == 2 and args[1] is Ellipsis:
            item_types = [args[0]] * len(value)
        else:
            if len(value) != len(args):
                raise _error(
                    source, key, f"wrong length {len(value)}", value, _type_name(tp)
                )
            item_types = list(args)
        return tuple(
            _convert(v, t, f"{key}[{i}]", source, meta)
            for i, (v, t) in enumerate(zip(value, item_types, strict=True))
        )
    if tp is bool:
        if not isinstance(value, bool):
            raise _error(source, key, "wrong type", value, "true or false")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _error(source, key, "wrong type", value, "an integer")
        _check_range(value, key, source, meta)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _error(source, key, "wrong type", value, "a number")
        number = float(value)
        if not math.isfinite(number):
            raise _error(source, key, "not a finite number", value, "a finite number")
        _check_range(number, key, source, meta)
        return number
    if tp is str:
        if not isinstance(value, str):
            raise _error(source, key, "wrong type", value, "a string")
        if not value:
            raise _error(source, key, "empty string", value, "a non-empty string")
        return value
    raise TypeError(f"hit_sim.scenario cannot validate annotation {tp!r} of {key}")


def _check_range(number: float, key: str, source: str, meta: Mapping[str, Any]) -> None:
    lo, hi = meta.get("lo"), meta.get("hi")
    if (lo is not None and number < lo) or (hi is not None and number > hi):
        raise _error(source, key, "out of range", number, _bounds_text(meta))


def _unknown_key(source: str, key: str, name: Any, allowed: Sequence[str]) -> ConfigError:
    close = difflib.get_close_matches(str(name), allowed, n=1, cutoff=0.6)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    if key in ("grid", "list", "seeds"):  # a sweep's own keys at the top level
        hint = "; this is a sweep file: run it with python -m hit_sim.sweep"
    return ConfigError(
        f"{source}: {key}: unknown key{hint} (got {_fmt(name)}; expected one of {', '.join(allowed)})"
    )


def _build(cls: type, data: Any, prefix: str, source: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise _error(source, prefix or "(top level)", "wrong type", data, "a mapping of keys to values")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = _hints(cls)
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        key = f"{prefix}.{name}" if prefix else str(name)
        if name not in fields:
            raise _unknown_key(source, key, name, list(fields))
        f = fields[name]
        converted = _convert(value, hints[name], key, source, f.metadata)
        choices = f.metadata.get("choices")
        if choices is not None and converted is not None and converted not in choices:
            raise _error(source, key, "not an allowed value", converted,
                         "one of " + ", ".join(map(str, choices)))
        kwargs[name] = converted
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: {prefix or '(top level)'}: {exc}") from None


# The person's shoulder lies at most this far (horizontally) from every task region: an arm (about
# 0.7 m, hit_sim.human.anthropometry) and the trunk's lean toward the table (chosen).
SHOULDER_REACH = 1.2  # [m]
# ... and at most this far above the table top (chosen: a tall person's shoulder standing).
SHOULDER_ABOVE_TABLE = 1.0  # [m]


def _check_geometry(scene: config.SceneConfig, source: str) -> None:
    """The cell's layout holds together: the task regions and the preparation area lie on the
    table top, the regions within the UR5e's reach of its base (at the table's near edge), and the
    person's shoulder beyond the table's far edge, above the table and within an arm's reach of
    every region."""
    from hit_sim.constants import TABLE_CENTER_Y, TABLE_HALF, UR5E_REACH

    x_max, y_min, y_max = TABLE_HALF[0], TABLE_CENTER_Y - TABLE_HALF[1], TABLE_CENTER_Y + TABLE_HALF[1]
    table = f"inside the table top (x in [{-x_max}, {x_max}], y in [{y_min:.2f}, {y_max:.2f}] m)"
    h = scene.region_half_size
    for i, (x, y) in enumerate(scene.region_centers):
        key = f"scene.region_centers[{i}]"
        if not (abs(x) + h <= x_max and y_min <= y - h and y + h <= y_max):
            raise _error(source, key, "off the table", [x, y], f"a region of half size {h} m {table}")
        if math.hypot(x, y) > UR5E_REACH:
            raise _error(source, key, "out of the robot's reach", [x, y],
                         f"within the UR5e's {UR5E_REACH} m of its base at (0, 0)")
    (px, py), (hx, hy) = scene.prep_center, scene.prep_half_size
    if not (abs(px) + hx <= x_max and y_min <= py - hy and py + hy <= y_max):
        raise _error(source, "scene.prep_center", "off the table", [px, py],
                     f"a preparation area of half sizes [{hx}, {hy}] m {table}")
    centers = scene.region_centers
    for i, (x, y) in enumerate(centers):
        for j in range(i):
            if abs(x - centers[j][0]) < 2 * h and abs(y - centers[j][1]) < 2 * h:
                raise _error(source, f"scene.region_centers[{i}]", f"overlaps region {j + 1}", [x, y],
                             f"regions apart by at least their side, {2 * h} m, in x or y")
        if abs(x - px) < h + hx and abs(y - py) < h + hy:
            raise _error(source, f"scene.region_centers[{i}]", "overlaps the preparation area", [x, y],
                         f"clear of the area around {[px, py]} (half sizes [{hx}, {hy}] m)")
    sx, sy, sz = scene.human_shoulder
    if sy <= y_max or not scene.table_height < sz <= scene.table_height + SHOULDER_ABOVE_TABLE:
        raise _error(source, "scene.human_shoulder", "not where a person at the table stands", [sx, sy, sz],
                     f"beyond the table's far edge (y > {y_max:.2f} m) and 0-{SHOULDER_ABOVE_TABLE} m above "
                     "its top")
    far = max(math.hypot(sx - x, sy - y) for x, y in scene.region_centers)
    if far > SHOULDER_REACH:
        raise _error(source, "scene.human_shoulder", "out of arm's reach of a task region", [sx, sy, sz],
                     f"within {SHOULDER_REACH} m (horizontally) of every region")


def _check_semantics(s: Scenario, source: str, *, import_plugins: bool = True) -> None:
    """Cross-field rules that the per-field metadata cannot express (``import_plugins``: see
    :func:`scenario_from_dict`)."""
    flat = {"system": s.system, "human.subject": s.human.subject, "tracking.low.kind": s.tracking.low.kind}
    for key, registry in _REGISTRY_KEYS.items():
        name = flat[key]
        if ":" in name:
            module, _, attr = name.partition(":")
            if not re.fullmatch(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*", module) or not re.fullmatch(
                    r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*", attr):
                raise _error(source, key, "malformed import path", name, "'package.module:Name'")
            if not import_plugins:
                continue
            try:
                import_object(name)
            except ConfigError as exc:
                raise _error(source, key, f"import path does not resolve: {exc}", name,
                             "'package.module:Name'") from None
        elif name not in registry:
            close = difflib.get_close_matches(name, registry.names(), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise _error(source, key, f"unknown {registry.kind}{hint}", name,
                         "one of " + ", ".join(registry.names() + registry.generated)
                         + " or an import path 'package.module:Name'")
    low = s.tracking.low
    if low.model is not None and low.kind != "hmm":
        raise _error(source, "tracking.low.model", f"only a learned tracker reads it (tracking.low.kind is {low.kind!r})",
                     low.model, "null, or tracking.low.kind hmm")
    if low.kind == "hmm":
        from hit_sim.intention.hmm import HMMModel

        if low.model is None:
            raise _error(source, "tracking.low.model", "the hmm tracker needs its learned model", None,
                         "the path of a file hit_sim.intention.hmm.learn_hmm(...).save wrote")
        try:
            HMMModel.load(low.model)
        except ConfigError as exc:  # its message names the file, what is wrong and what was expected
            raise ConfigError(f"{source}: tracking.low.model: {exc}") from None
    if s.tracking.low.transition != "uniform":
        from hit_sim.intention.prior import TaskPrior

        try:
            TaskPrior.load(s.tracking.low.transition)
        except ConfigError as exc:  # its message names the file, what is wrong and what was expected
            raise ConfigError(f"{source}: tracking.low.transition: {exc}") from None
    n_regions = len(s.scene.region_centers)
    if n_regions != NUM_PARTS:
        raise _error(source, "scene.region_centers", f"wrong number of regions {n_regions}",
                     s.scene.region_centers, f"{NUM_PARTS} [x, y] pairs, one per part")
    _check_geometry(s.scene, source)
    seq = s.human.task_sequence
    if seq is not None and sorted(seq) != list(range(1, n_regions + 1)):
        raise _error(source, "human.task_sequence", "not a permutation of the parts", seq,
                     f"each of 1..{n_regions} exactly once, or null")
    for i, view in enumerate(s.output.views):
        if view not in CAMERAS:
            raise _error(source, f"output.views[{i}]", "unknown camera", view,
                         "one of " + ", ".join(CAMERAS))
    if not s.output.views:
        raise _error(source, "output.views", "no camera", [], "at least one of top, side")


def scenario_from_dict(data: Any, source: str = "<dict>", *, import_plugins: bool = True) -> Scenario:
    """Validate a plain mapping (as read from YAML) into a :class:`Scenario`.

    A system, tracker or subject named by import path (``package.module:Name``) is a plug-in, and
    resolving it imports its module, which runs that module's code (from the working directory
    too). ``import_plugins=False`` checks such a path's form only and imports nothing: what
    ``python -m hit_sim.scenario`` and ``render`` do, neither of which runs a trial.

    Raises:
        ConfigError: one line, ``<source>: <key.path>: ...``.
    """
    scenario: Scenario = _build(Scenario, data, "", source)
    _check_semantics(scenario, source, import_plugins=import_plugins)
    return scenario


def _to_plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [_to_plain(v) for v in value]
    return value


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """Plain nested dict (lists for tuples) with every key; round-trips through
    :func:`scenario_from_dict`."""
    out: dict[str, Any] = _to_plain(scenario)
    return out


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text, every key explicit; :func:`load_scenario` reads it back equal."""
    return yaml.safe_dump(scenario_to_dict(scenario), sort_keys=False, default_flow_style=None, width=100)


# --------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------
def parse_override(text: str, source: str = "--set") -> tuple[str, Any]:
    """Split ``a.b.c=value``; the value is parsed as a YAML scalar or flow collection."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ConfigError(
            f"{source}: malformed override (got {text!r}; expected key.path=value, e.g. human.subject=s2)"
        )
    value = parse_yaml(raw, f"{source} {key}") if raw.strip() else ""
    return key, value


def _check_key_path(key: str, source: str) -> bool:
    """Check that ``key`` names a scenario key; returns whether it names a whole section."""
    cls: Any = Scenario
    walked: list[str] = []
    for part in key.split("."):
        here = ".".join([*walked, part])
        if not dataclasses.is_dataclass(cls):
            raise _error(source, here, "not a section", ".".join(walked), "a key path into the scenario sections")
        names = [f.name for f in dataclasses.fields(cls)]
        if part not in names:
            raise _unknown_key(source, here, part, names)
        cls = _hints(cls)[part]
        walked.append(part)
    return dataclasses.is_dataclass(cls)


def set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    """Set ``data[a][b][c] = value`` for ``key = "a.b.c"``, creating mappings on the way."""
    parts = key.split(".")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child
    node[parts[-1]] = value


def apply_overrides(
    scenario: Scenario | Mapping[str, Any],
    overrides: Sequence[str] | Mapping[str, Any],
    source: str = "--set",
    *,
    import_plugins: bool = True,
) -> Scenario:
    """Return ``scenario`` with dotted-key overrides applied and validated (``import_plugins``: see
    :func:`scenario_from_dict`).

    Args:
        scenario: a :class:`Scenario` or a plain mapping (validated as well).
        overrides: ``"key.path=value"`` strings (YAML-parsed values) or a
            mapping ``{"key.path": value}`` of already-parsed values.
        source: names the origin of the overrides in error messages.
    """
    if isinstance(scenario, Scenario):
        data = scenario_to_dict(scenario)
    else:
        data = _deep_copy(scenario)
    items = overrides.items() if isinstance(overrides, Mapping) else [parse_override(o, source) for o in overrides]
    for key, value in items:
        if _check_key_path(key, source):  # a section: its keys merge into it, as with base:
            if not isinstance(value, Mapping):
                raise _error(source, key, "a section takes a mapping of its keys", value,
                             "{key: value, ...}, merged into the section")
            current: Any = data
            for part in key.split("."):
                current = current.get(part) if isinstance(current, Mapping) else None
            value = _merge(current if isinstance(current, Mapping) else {}, value)
        set_dotted(data, key, value)
    return scenario_from_dict(data, source, import_plugins=import_plugins)


def _deep_copy(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _deep_copy(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_deep_copy(v) for v in value]
    return value


# --------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------
def _merge(base: Mapping[str, Any], child: Mapping[str, Any]) -> dict[str, Any]:
    """``child`` over ``base``: mappings merge key by key; an empty (null) section changes nothing."""
    out = _deep_copy(base)
    for key, value in child.items():
        if isinstance(out.get(key), Mapping) and (value is None or isinstance(value, Mapping)):
            out[key] = _merge(out[key], value or {})
        else:
            out[key] = _deep_copy(value)
    return out


def load_scenario_data(path: str | Path, _chain: tuple[Path, ...] = ()) -> dict[str, Any]:
    """The raw mapping of a scenario file with its ``base:`` chain merged in (not validated).

    A file without ``name`` is named after its file stem. An empty file (or one of
    comments only) is refused: a truncated file must not run the defaults; ``{}``
    asks for them. A ``base:`` chain may be at most ``MAX_BASE_CHAIN`` files long.
    """
    p = find_file(path)
    source = str(p)
    if len(_chain) >= MAX_BASE_CHAIN:
        raise ConfigError(f"{_chain[0]}: base: inheritance chain too long (got more than {MAX_BASE_CHAIN} files; "
                          f"expected at most {MAX_BASE_CHAIN})")
    data = load_yaml(p)
    if data is None:
        raise _error(source, "", "empty file", None, "a mapping of scenario keys; {} for every default")
    if not isinstance(data, dict):
        raise _error(source, "(top level)", "wrong type", data, "a mapping of scenario keys")
    data = dict(data)
    resolved = p.resolve()
    if resolved in _chain:
        raise ConfigError(f"{source}: base: inheritance cycle ({' -> '.join(str(c) for c in (*_chain, resolved))})")
    own_name = "name" in data
    base_ref = data.pop("base", None)
    if base_ref is not None:
        if not isinstance(base_ref, str) or not base_ref:
            raise _error(source, "base", "wrong type", base_ref, "a path to another scenario file")
        base_path = find_file(base_ref, p.parent)
        if not base_path.is_file():
            raise _error(source, "base", "file not found", base_ref, relative_or_shipped(p.parent))
        data = _merge(load_scenario_data(base_path, (*_chain, resolved)), data)
    if not own_name:
        data["name"] = p.stem
    return data


def load_scenario(path: str | Path, overrides: Sequence[str] | Mapping[str, Any] = (), *,
                  import_plugins: bool = True) -> Scenario:
    """Load, inherit (``base:``), override (``key=value`` strings) and validate a scenario file
    (``import_plugins``: see :func:`scenario_from_dict`).

    Raises:
        ConfigError: one line naming the file (or ``--set``), the key path and what is allowed.
    """
    data = load_scenario_data(path)
    scenario = scenario_from_dict(data, str(path), import_plugins=import_plugins)
    if overrides:
        scenario = apply_overrides(scenario, overrides, import_plugins=import_plugins)
    return scenario


# --------------------------------------------------------------------------
# Reference scenario
# --------------------------------------------------------------------------
def _allowed_text(f: dataclasses.Field[Any], tp: Any) -> str:
    meta = f.metadata
    parts = [_type_name(tp)]
    if "choices" in meta:
        parts.append("one of " + ", ".join(map(str, meta["choices"])))
    if "lo" in meta or "hi" in meta:
        parts.append(_bounds_text(meta))
    return "; ".join(parts)


def _reference_lines(cls: type, indent: int) -> list[str]:
    pad = "  " * indent
    lines: list[str] = []
    hints = _hints(cls)
    default = cls()
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            doc = (tp.__doc__ or "").strip().splitlines()[0] if tp.__doc__ else ""
            if doc and not doc.startswith(tp.__name__ + "("):
                lines.append(f"{pad}# {doc}")
            lines.append(f"{pad}{f.name}:")
            lines.extend(_reference_lines(tp, indent + 1))
            continue
        doc = f.metadata.get("doc", "")
        lines.append(f"{pad}# {doc} [{_allowed_text(f, tp)}]")
        lines.append(f"{pad}{f.name}: {yaml_flow(getattr(default, f.name))}")
    return lines


def reference_yaml() -> str:
    """The commented reference scenario: every key, its default, its doc and what is allowed."""
    header = [
        "# hit_sim reference scenario: every key with its default value.",
        "# Generated by `python -m hit_sim.scenario --reference`; do not edit by hand.",
        "# Each comment gives the key's meaning and [type; allowed values].",
        "# A scenario file sets only the keys it changes; `base: other.yaml` inherits another file.",
        "",
    ]
    return "\n".join(header + _reference_lines(Scenario, 0)) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hit_sim.scenario``: print the reference, or validate a file (a plug-in named by
    import path is checked for its form, not imported: validating a file runs none of its code)."""
    parser = OneLineParser(prog="python -m hit_sim.scenario",
                            description="Validate a scenario file and print it resolved, or print the reference "
                                        "scenario (every key with its default, units and range).")
    parser.add_argument("file", nargs="?", help="scenario file to validate and print resolved")
    parser.add_argument("--reference", action="store_true", help="print the commented reference scenario")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override one dotted key of FILE (repeatable), as python -m hit_sim.run takes it")
    parser.add_argument("-o", "--output", help="write to this file instead of stdout")
    args = parser.parse_args(argv)
    try:
        if args.reference:
            if args.file or args.overrides:
                what = f"FILE {args.file!r}" if args.file else f"--set {args.overrides[0]!r}"
                parser.error(f"--reference prints the defaults and takes no FILE or --set (got {what}; expected "
                             "--reference alone, or FILE [--set KEY=VALUE ...])")
            text = reference_yaml()
        elif args.file:
            text = dump_scenario(load_scenario(args.file, args.overrides, import_plugins=False))
        else:
            parser.error("nothing to do (got no FILE and no --reference; expected a scenario FILE or --reference)")
    except ConfigError as exc:
        return fail(exc, 2)
    if args.output:
        out = Path(args.output)
        partial = out.with_name(f".{out.name}.partial")
        try:  # written whole or not at all
            partial.write_text(text, encoding="utf-8")
            partial.replace(out)
        except OSError as exc:
            with contextlib.suppress(OSError):  # (under a file, there is nothing to remove)
                partial.unlink(missing_ok=True)
            what = "a folder" if out.is_dir() else (exc.strerror or str(exc))
            return fail(f"-o: cannot write {str(out)!r} (got {what}; expected the path of a file to write)", 2)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    from hit_sim.interrupt import command

    raise SystemExit(command(main))
