"""Tests for hit_sim.scenario: schema validation, messages, overrides, inheritance, reference."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from hit_sim.config import Scenario
from hit_sim.errors import ConfigError
from hit_sim.registry import SYSTEMS
from hit_sim.scenario import (
    apply_overrides,
    dump_scenario,
    load_scenario,
    parse_override,
    parse_yaml,
    reference_yaml,
    scenario_from_dict,
    scenario_to_dict,
)

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"
SWEEP_FILES = {"ablation.yaml", "ablation_ssm.yaml", "sensitivity.yaml", "ssm_iso13855.yaml"}


@pytest.mark.parametrize(
    "path", sorted(p.name for p in SCENARIOS.glob("*.yaml") if p.name not in SWEEP_FILES)
)
def test_shipped_scenarios_validate(path: str) -> None:
    s = load_scenario(SCENARIOS / path)
    assert isinstance(s, Scenario)
    assert load_scenario_roundtrip(s) == s


def test_the_ssm_sweeps_pair_with_the_ablation() -> None:
    """ablation_ssm holds the ablation's 150 trials and the two monitored systems at the same (seed,
    subject) pairs; ssm_iso13855 the monitored systems with ISO 13855's 1.6 m/s."""
    from hit_sim.study.sweep import expand, load_sweep

    five = expand(load_sweep(SCENARIOS / "ablation_ssm.yaml"))
    conservative = expand(load_sweep(SCENARIOS / "ssm_iso13855.yaml"))
    assert len(five) == 250 and len(conservative) == 100
    assert {t.overrides["system"] for t in five} == {"coexistence", "cooperation", "hit", "coexistence_ssm",
                                                     "hit_ssm"}
    assert {t.overrides["ssm.human_speed"] for t in conservative} == {"iso13855"}
    assert {t.scenario["ssm"]["human_speed"] for t in five} == {"tracked"}
    pairs = {(t.overrides["seed"], t.overrides["human.subject"]) for t in five}
    assert pairs == {(t.overrides["seed"], t.overrides["human.subject"]) for t in conservative} and len(pairs) == 50
    # The three paper systems' trials are the ablation's, to the resolved scenario.
    ablation = {t.trial_id for t in expand(load_sweep(SCENARIOS / "ablation.yaml"))}
    assert ablation <= {t.trial_id for t in five}


def test_sensitivity_sweep_varies_one_choice_at_a_time() -> None:
    from hit_sim.study.sweep import expand, load_sweep

    trials = expand(load_sweep(SCENARIOS / "sensitivity.yaml"))
    assert len(trials) == 210
    varied = [{k: v for k, v in t.overrides.items() if k not in ("system", "human.subject", "seed")} for t in trials]
    assert all(len(v) <= 1 for v in varied)
    assert sorted({json.dumps(v, sort_keys=True) for v in varied}) == sorted(json.dumps(v) for v in (
        {}, {"control.nominal_tcp_speed": 0.15}, {"control.nominal_tcp_speed": 0.4},
        {"control.push_goal_noise": 0.002}, {"control.push_goal_noise": 0.006},
        {"human.align_error_scale": 0.5}, {"human.align_error_scale": 2.0}))
    # Its default setting is the ablation's trials of seeds 0 and 1, to the resolved scenario.
    ablation = {t.trial_id for t in expand(load_sweep(SCENARIOS / "ablation.yaml"))}
    defaults = [t.trial_id for t, v in zip(trials, varied, strict=True) if not v]
    assert len(defaults) == 30 and set(defaults) <= ablation


def load_scenario_roundtrip(s: Scenario) -> Scenario:
    return scenario_from_dict(parse_yaml(dump_scenario(s), "<dump>"))


def test_shipped_scenarios_content() -> None:
    for name in ("hit", "coexistence", "cooperation"):
        s = load_scenario(SCENARIOS / f"{name}.yaml")
        assert (s.name, s.system) == (name, name)
    default = load_scenario(SCENARIOS / "default.yaml")
    assert default.system == "hit" and default.output.video is True
    assert dataclasses.replace(default, name="hit", output=Scenario().output) == load_scenario(SCENARIOS / "hit.yaml")


def test_reference_file_is_generated() -> None:
    assert (SCENARIOS / "reference.yaml").read_text(encoding="utf-8") == reference_yaml(), (
        "regenerate: python -m hit_sim.scenario --reference -o scenarios/reference.yaml"
    )


def test_reference_lists_every_key_with_default() -> None:
    text = reference_yaml()
    assert scenario_from_dict(parse_yaml(text, "reference")) == Scenario()
    assert ("# MIF mutation probability p per update (alpha = 1 - p); authors' 0.01, calibrated "
            "[float; 0.0 <= value <= 1.0]") in text
    assert "\n    mutation_prob: 0.03\n" in text


def test_dict_roundtrip_non_defaults() -> None:
    s = apply_overrides(Scenario(), ["human.task_sequence=[2, 3, 1, 4]", "seed=7",
                                     "scene.region_centers=[[-0.3, 0.4], [-0.1, 0.4], [0.1, 0.4], [0.3, 0.4]]"])
    d = scenario_to_dict(s)
    assert d["human"]["task_sequence"] == [2, 3, 1, 4]
    assert s.human.task_sequence == (2, 3, 1, 4)
    assert s.scene.region_centers[0] == (-0.3, 0.4)
    assert scenario_from_dict(d) == s
    assert load_scenario_roundtrip(s) == s


def test_types_coerced() -> None:
    s = scenario_from_dict({"time_limit": 5, "control": {"push_force": 1e1}, "scene": {"prep_center": [0, 0.7]}})
    assert s.time_limit == 5.0 and isinstance(s.time_limit, float)
    assert s.scene.prep_center == (0.0, 0.7) and isinstance(s.scene.prep_center, tuple)
    assert parse_yaml("a: 1e-3", "x") == {"a": 0.001}  # YAML 1.1 would read a string


def _msg(data: object) -> str:
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(data, "f.yaml")
    text = str(info.value)
    assert "\n" not in text
    return text


BAD_DICTS = [
    ({"human": {"subjekt": "s1"}},
     "f.yaml: human.subjekt: unknown key; did you mean 'subject'? (got 'subjekt'; expected one of "
     "subject, task_sequence, order_model, variation, align_error_scale, guidance, react_to_robot, max_adjustments, "
     "max_guided_adjustments)"),
    ({"human": {"guidance": "sometimes"}},
     "f.yaml: human.guidance: not an allowed value (got 'sometimes'; expected one of none, recovery, always)"),
    ({"seed": True}, "f.yaml: seed: wrong type (got true; expected an integer)"),
    ({"seed": 1.5}, "f.yaml: seed: wrong type (got 1.5; expected an integer)"),
    ({"time_limit": -3}, "f.yaml: time_limit: out of range (got -3.0; expected 0.1 <= value <= 3600.0)"),
    ({"time_limit": "long"}, "f.yaml: time_limit: wrong type (got 'long'; expected a number)"),
    ({"output": {"video": 1}}, "f.yaml: output.video: wrong type (got 1; expected true or false)"),
    ({"scene": {"prep_center": [1, 2, 3]}},
     "f.yaml: scene.prep_center: wrong length 3 (got [1, 2, 3]; expected [float, float])"),
    ({"scene": {"region_centers": [[0, 0], [0, "x"], [0, 0], [0, 0]]}},
     "f.yaml: scene.region_centers[1][1]: wrong type (got 'x'; expected a number)"),
    ({"human": {"task_sequence": [1, 2, 2, 4]}},
     "f.yaml: human.task_sequence: not a permutation of the parts (got [1, 2, 2, 4]; "
     "expected each of 1..4 exactly once, or null)"),
    ({"perception": {"noise_top": float("nan")}},
     "f.yaml: perception.noise_top: not a finite number (got .nan; expected a finite number)"),
    ({"output": {"views": ["front"]}}, "f.yaml: output.views[0]: unknown camera (got 'front'; expected one of top, side)"),
    ({"control": 3}, "f.yaml: control: wrong type (got 3; expected a mapping of keys to values)"),
    ({"scene": {"region_centers": [[-0.24, 0.45], [-0.08, 0.45], [0.08, 0.45], [100.0, 0.45]]}},
     "f.yaml: scene.region_centers[3]: off the table (got [100.0, 0.45]; expected a region of half size 0.05 m "
     "inside the table top (x in [-0.6, 0.6], y in [-0.25, 0.95] m))"),
    ({"scene": {"region_centers": [[-0.24, 0.45], [-0.08, 0.45], [0.08, 0.45], [0.5, 0.85]]}},
     "f.yaml: scene.region_centers[3]: out of the robot's reach (got [0.5, 0.85]; expected within the UR5e's "
     "0.85 m of its base at (0, 0))"),
    ({"scene": {"region_centers": [[-0.24, 0.45], [-0.24, 0.45], [0.08, 0.45], [0.24, 0.45]]}},
     "f.yaml: scene.region_centers[1]: overlaps region 1 (got [-0.24, 0.45]; expected regions apart by at least "
     "their side, 0.1 m, in x or y)"),
    ({"scene": {"region_centers": [[-0.24, 0.45], [-0.08, 0.45], [0.08, 0.45], [0.0, 0.7]]}},
     "f.yaml: scene.region_centers[3]: overlaps the preparation area (got [0.0, 0.7]; expected clear of the area "
     "around [0.0, 0.72] (half sizes [0.16, 0.05] m))"),
    ({"scene": {"prep_center": [0.0, 5.0]}},
     "f.yaml: scene.prep_center: off the table (got [0.0, 5.0]; expected a preparation area of half sizes "
     "[0.16, 0.05] m inside the table top (x in [-0.6, 0.6], y in [-0.25, 0.95] m))"),
    ({"scene": {"human_shoulder": [1e6, 1.0, 1.3]}},
     "f.yaml: scene.human_shoulder: out of arm's reach of a task region (got [1000000.0, 1.0, 1.3]; expected "
     "within 1.2 m (horizontally) of every region)"),
    ({"scene": {"human_shoulder": [0.0, 0.5, 1.3]}},
     "f.yaml: scene.human_shoulder: not where a person at the table stands (got [0.0, 0.5, 1.3]; expected "
     "beyond the table's far edge (y > 0.95 m) and 0-1.0 m above its top)"),
    ([1, 2], "f.yaml: (top level): wrong type (got [1, 2]; expected a mapping of keys to values)"),
    ({"system": "no_such_mod_xyz:System"},
     "f.yaml: system: import path does not resolve: cannot import module 'no_such_mod_xyz': "
     "ModuleNotFoundError: No module named 'no_such_mod_xyz' "
     "(got 'no_such_mod_xyz:System'; expected 'package.module:Name')"),
]


def test_a_huge_import_path_is_a_short_line(tmp_path: Path) -> None:
    """A 900 kB import path (under the 1 MB file limit) is named in a few hundred characters."""
    bad = tmp_path / "f.yaml"
    bad.write_text("system: mymod." + "a" * 900_000 + ":X\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(bad)
    assert len(str(err.value)) < 600 and "(900008 characters)" in str(err.value)


@pytest.mark.parametrize(("data", "message"), BAD_DICTS)
def test_bad_values(data: object, message: str) -> None:
    assert _msg(data) == message


def test_unknown_system_name() -> None:
    added = "test_only_system" not in SYSTEMS
    SYSTEMS.register("test_only_system")(object)
    try:
        message = _msg({"system": "test_only_systen"})
        assert message.startswith("f.yaml: system: unknown system; did you mean 'test_only_system'? "
                                  "(got 'test_only_systen'; expected one of ")
        assert "test_only_system" in message.split("expected")[1]
    finally:
        if added:
            SYSTEMS._entries.pop("test_only_system", None)


def _write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_file_errors(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError, match=r"nope.yaml: file not found \(got .*nope.yaml; expected an existing scenario YAML file, or a shipped name: ablation, .*\)$"):
        load_scenario(missing)
    p = _write(tmp_path, "seed: [1, 2\nname: x\n")
    with pytest.raises(ConfigError, match=r"s.yaml: line \d+, column \d+: malformed YAML: "):
        load_scenario(p)
    p = _write(tmp_path, "seed: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(ConfigError, match=r"s.yaml: line 1, column 7: YAML tag not allowed \(got !!python/object/apply:os.system; expected plain YAML"):
        load_scenario(p)
    p = _write(tmp_path, "seed: 1\nseed: 2\n")
    with pytest.raises(ConfigError, match=r"s.yaml: line 2, column 1: malformed YAML: .*duplicate key 'seed'"):
        load_scenario(p)


def test_base_inheritance(tmp_path: Path) -> None:
    _write(tmp_path, "name: parent\nseed: 3\ncontrol: {push_force: 20.0, push_speed: 0.02}\n", "parent.yaml")
    (tmp_path / "sub").mkdir()
    child = _write(tmp_path, "base: ../parent.yaml\ncontrol: {push_force: 25.0}\n", "sub/child.yaml")
    s = load_scenario(child)
    assert (s.name, s.seed, s.control.push_force, s.control.push_speed) == ("child", 3, 25.0, 0.02)
    _write(tmp_path, "base: b.yaml\n", "a.yaml")
    _write(tmp_path, "base: a.yaml\n", "b.yaml")
    with pytest.raises(ConfigError, match="inheritance cycle"):
        load_scenario(tmp_path / "a.yaml")
    bad = _write(tmp_path, "base: gone.yaml\n", "c.yaml")
    with pytest.raises(ConfigError, match=r"c.yaml: base: file not found \(got 'gone.yaml'"):
        load_scenario(bad)


def test_overrides() -> None:
    assert parse_override("human.subject=s3") == ("human.subject", "s3")
    assert parse_override("scene.prep_center=[0.1, 0.7]") == ("scene.prep_center", [0.1, 0.7])
    s = load_scenario(SCENARIOS / "hit.yaml", ["seed=5", "control.push_force=12", "human.task_sequence=null"])
    assert (s.seed, s.control.push_force, s.human.task_sequence) == (5, 12.0, None)
    with pytest.raises(ConfigError, match=r"^--set: control.push_forse: unknown key; did you mean 'push_force'\?"):
        apply_overrides(s, ["control.push_forse=3"])
    with pytest.raises(ConfigError, match=r"^--set: control.push_force: out of range \(got 0.0; expected 1.0 <= value <= 50.0\)$"):
        apply_overrides(s, ["control.push_force=0"])
    with pytest.raises(ConfigError, match=r"^--set: seed.x: not a section"):
        apply_overrides(s, ["seed.x=1"])
    with pytest.raises(ConfigError, match=r"^--set: malformed override \(got 'seed'; expected key.path=value"):
        apply_overrides(s, ["seed"])
    assert apply_overrides(s, {"human.subject": "s2"}).human.subject == "s2"


def _alias_bomb(levels: int = 9) -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(("text", "message"), [
    (f"base: {SCENARIOS / 'hit.yaml'}\n" + _alias_bomb(), r"too large once its aliases are expanded \(got more than"),
    (_alias_bomb(), r"too large once its aliases are expanded"),
    ("name: " + "[" * 3000 + "]" * 3000 + "\n", r"nested too deeply \(expected at most \d+ levels\)"),
    ("control: " + "[" * 60 + "]" * 60 + "\n", r"nested too deeply"),
    ("? [a, b]\n: 1\n", r"line 1, column 3: malformed YAML: a key must be a plain name, not a list or mapping"),
    ("control:\n  ? {a: 1}\n  : 1\n", r"line 2, column 5: malformed YAML: a key must be a plain name"),
    ("", r"s.yaml: empty file \(got null; expected a mapping of scenario keys; \{\} for every default\)"),
    ("# a truncated file: only its comments made it\n\n", r"s.yaml: empty file"),
    ("scene: {prep_half_size: [-1, -1]}\n", r"scene.prep_half_size\[0\]: out of range \(got -1.0; expected 0.01"),
], ids=["alias bomb with base", "alias bomb", "3000 levels", "60 levels", "list key", "mapping key", "empty",
        "comments only", "negative prep area"])
def test_hostile_files_are_one_quick_config_error(tmp_path: Path, text: str, message: str) -> None:
    import time

    p = _write(tmp_path, text)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=message) as info:
        load_scenario(p)
    assert time.perf_counter() - t0 < 5.0  # (the bomb took 17 s and 580 MB before; a loaded CI machine is slow)
    assert "\n" not in str(info.value)
    assert load_scenario(_write(tmp_path, "{}\n", "ok.yaml")) == dataclasses.replace(Scenario(), name="ok")


def test_a_long_base_chain_is_refused(tmp_path: Path) -> None:
    for i in range(1000):
        _write(tmp_path, f"base: c{i + 1}.yaml\n" if i < 999 else "seed: 1\n", f"c{i}.yaml")
    with pytest.raises(ConfigError, match=r"c0.yaml: base: inheritance chain too long \(got more than 16 files"):
        load_scenario(tmp_path / "c0.yaml")
    assert load_scenario(tmp_path / "c990.yaml").seed == 1  # ten files deep is fine


def test_a_section_override_merges_like_base(tmp_path: Path) -> None:
    child = _write(tmp_path, f"base: {SCENARIOS / 'hit.yaml'}\ncontrol:\n  push_force: 40\n", "child.yaml")
    s = load_scenario(child, ["control={apf_gain: 0.1}"])
    assert (s.control.push_force, s.control.apf_gain) == (40.0, 0.1)
    assert apply_overrides(s, {"control": {"push_speed": 0.02}}).control.push_force == 40.0
    # An empty section in a child file changes nothing.
    grandchild = _write(tmp_path, "base: child.yaml\ncontrol:\n", "grandchild.yaml")
    assert load_scenario(grandchild).control.push_force == 40.0
    with pytest.raises(ConfigError, match=r"^--set: control: a section takes a mapping of its keys \(got null"):
        load_scenario(child, ["control=null"])
    with pytest.raises(ConfigError, match=r"^--set: control.apf_gainn: unknown key"):
        load_scenario(child, ["control={apf_gainn: 0.1}"])


def test_a_shipped_file_is_found_by_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from hit_sim.constants import SCENARIOS_DIR
    from hit_sim.study.sweep import load_sweep

    assert SCENARIOS_DIR == SCENARIOS  # a source checkout reads its own scenarios/
    monkeypatch.chdir(tmp_path)
    shipped = load_scenario(SCENARIOS / "cooperation.yaml")
    assert load_scenario("cooperation") == shipped and load_scenario("cooperation.yaml") == shipped
    assert load_sweep("ablation").name == "ablation"
    # A user's file in another folder inherits a shipped scenario by its name.
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "pushy.yaml").write_text("base: cooperation.yaml\ncontrol:\n  push_force: 40\n")
    mine = load_scenario(tmp_path / "mine" / "pushy.yaml")
    assert mine.system == "cooperation" and mine.control.push_force == 40 and mine.name == "pushy"
    # A file of that name beside the referring file (or in the working directory) wins.
    (tmp_path / "mine" / "cooperation.yaml").write_text("system: coexistence\n")
    assert load_scenario(tmp_path / "mine" / "pushy.yaml").system == "coexistence"
    (tmp_path / "cooperation.yaml").write_text("system: hit\n")
    assert load_scenario("cooperation").system == "hit"
    # A path with a folder in it is only ever that path; an unknown name lists the shipped ones.
    with pytest.raises(ConfigError, match=r"^sub/hit.yaml: file not found"):
        load_scenario("sub/hit.yaml")
    with pytest.raises(ConfigError, match=r"^nope: file not found \(got nope; expected an existing scenario YAML "
                                          r"file, or a shipped name: ablation, ablation_ssm, coexistence, .*hit_ssm"):
        load_scenario("nope")
