"""Tests for hit_sim.registry: registration, lookup by name and import path, lazy loading."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import pytest

from hit_sim.errors import ConfigError
from hit_sim.registry import LOW_TRACKERS, SUBJECTS, SYSTEMS, Registry, import_object


def test_register_get_names() -> None:
    reg: Registry[type] = Registry("widget")

    @reg.register("b")
    class B: ...

    @reg.register("a")
    class A: ...

    assert reg.get("a") is A and reg.get("b") is B
    assert reg.names() == ("a", "b")
    assert "a" in reg and "c" not in reg
    assert len(reg) == 2


def test_unknown_name_lists_registered() -> None:
    reg: Registry[int] = Registry("widget")
    reg.register("one")(1)
    reg.register("two")(2)
    with pytest.raises(ConfigError, match=r"^unknown widget 'three'; registered widgets: one, two, or an import path"):
        reg.get("three")


def test_taken_name_rejected_but_same_object_is_idempotent() -> None:
    reg: Registry[object] = Registry("widget")

    def f() -> None: ...

    reg.register("f")(f)
    reg.register("f")(f)  # re-import of the same module
    with pytest.raises(ConfigError, match="already registered"):
        reg.register("f")(lambda: None)
    with pytest.raises(ConfigError, match=r"^widget name must be a non-empty string without ':' \(got 'a:b'\)$"):
        reg.register("a:b")
    with pytest.raises(ConfigError, match=r"^Registry kind must be a non-empty string, got ''$"):
        Registry("")


def test_import_path() -> None:
    reg: Registry[object] = Registry("widget")
    assert reg.get("hit_sim.registry:Registry") is Registry
    assert import_object("hit_sim.registry:Registry.get") is Registry.get
    with pytest.raises(ConfigError, match="cannot import module 'no_such_mod_xyz'"):
        reg.get("no_such_mod_xyz:Thing")
    with pytest.raises(ConfigError, match="module 'hit_sim.registry' has no attribute 'Nope'"):
        reg.get("hit_sim.registry:Nope")
    with pytest.raises(ConfigError, match="malformed import path"):
        import_object("hit_sim.registry:")


def test_lazy_modules(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "lazy_reg_mod.py").write_text(textwrap.dedent("""
        from tests_lazy_holder import REG
        @REG.register("lazy")
        class Lazy: ...
    """))
    (tmp_path / "broken_reg_mod.py").write_text("import no_such_dependency_xyz\n")
    holder = type(sys)("tests_lazy_holder")
    reg: Registry[type] = Registry("widget", modules=("lazy_reg_mod",))
    holder.REG = reg  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "tests_lazy_holder", holder)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "lazy_reg_mod" not in sys.modules  # nothing imported at construction
    assert reg.names() == ("lazy",)  # imported on the first lookup

    for module in ("absent_reg_mod_xyz", "broken_reg_mod"):
        broken: Registry[type] = Registry("widget", modules=(module,))
        with pytest.raises(ModuleNotFoundError):
            broken.names()  # a built-in module that does not import is a bug, not tolerated
    monkeypatch.delitem(sys.modules, "lazy_reg_mod", raising=False)


def test_builtin_registries_kinds() -> None:
    assert (SYSTEMS.kind, LOW_TRACKERS.kind, SUBJECTS.kind) == ("system", "low-level tracker", "subject")
    for reg in (SYSTEMS, LOW_TRACKERS, SUBJECTS):
        assert reg.names()  # the built-in modules import and register something
