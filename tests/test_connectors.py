"""Tests for hit_sim.cell.connectors: meshes, collision boxes, fit and determinism."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from hit_sim.cell import connectors
from hit_sim.cell.connectors import (
    DEFAULT_GEOMETRY,
    Box,
    ConnectorGeometry,
    aligned_offset,
    box_union_mesh,
    female_collision_boxes,
    male_collision_boxes,
    seated_offset,
)
from hit_sim.config import InsertionConfig
from hit_sim.errors import ConfigError

G = DEFAULT_GEOMETRY


def _penetration(a: Box, a_offset: np.ndarray, b: Box) -> float:
    """Smallest overlap [m] of two axis-aligned boxes (<= 0 when they do not overlap)."""
    gap = np.abs((a.pos + a_offset) - b.pos) - (a.half_size + b.half_size)
    return float(-np.max(gap))


def _max_penetration(male: list[Box], offset: np.ndarray, female: list[Box]) -> float:
    return max(_penetration(m, offset, f) for m in male for f in female)


def _rotated_z180(boxes: list[Box]) -> list[Box]:
    flip = np.array([-1.0, -1.0, 1.0])
    return [Box(b.name, b.half_size, b.pos * flip) for b in boxes]


def test_sizes_and_masses_in_range() -> None:
    assert 0.003 <= G.male_mass <= 0.006
    assert 0.005 <= G.female_mass <= 0.010
    assert 0.0002 <= G.clearance <= 0.0005
    assert 0.01 <= max(G.female_size) <= 0.06
    assert 0.01 <= G.male_height <= 0.06
    assert G.insertion_travel == pytest.approx(G.plug_height - G.lead_in)
    assert InsertionConfig().capture_tolerance > G.clearance  # the chamfer reaches past the play


def test_offsets_differ_by_the_insertion_travel() -> None:
    np.testing.assert_allclose(aligned_offset() - seated_offset(), [0.0, 0.0, G.insertion_travel])
    # Seated: the housing shoulder (bottom of the housing box) is level with the rim.
    housing = next(b for b in male_collision_boxes() if b.name == "housing")
    shoulder_z = seated_offset()[2] + housing.pos[2] - housing.half_size[2]
    assert shoulder_z == pytest.approx(G.female_size[2])
    # Aligned: the plug tip is lead_in below the rim.
    assert aligned_offset()[2] == pytest.approx(G.female_size[2] - G.lead_in)


def test_collision_boxes_do_not_overlap_within_a_part() -> None:
    for boxes in (male_collision_boxes(), female_collision_boxes()):
        for i, a in enumerate(boxes):
            assert np.all(a.half_size > 0.0)
            for b in boxes[i + 1:]:
                assert _penetration(a, np.zeros(3), b) <= 1e-12, (a.name, b.name)


@pytest.mark.parametrize("offset_fn", [seated_offset, aligned_offset])
def test_male_fits_with_the_stated_clearance(offset_fn) -> None:
    male, female = male_collision_boxes(), female_collision_boxes()
    offset = offset_fn()
    assert _max_penetration(male, offset, female) <= 1e-12
    eps = 1e-5
    for axis in (0, 1):
        for sign in (-1.0, 1.0):
            shift = np.zeros(3)
            shift[axis] = sign * (G.clearance - eps)
            assert _max_penetration(male, offset + shift, female) <= 1e-12, shift
            shift[axis] = sign * (G.clearance + eps)
            assert _max_penetration(male, offset + shift, female) > 0.5 * eps, shift


def test_key_makes_the_fit_one_way() -> None:
    male_turned = _rotated_z180(male_collision_boxes())
    # Turned by 180 degrees the rib runs into the -y wall by key_depth - clearance.
    overlap = _max_penetration(male_turned, seated_offset(), female_collision_boxes())
    assert overlap == pytest.approx(G.key_depth - G.clearance)


def test_meshes_are_watertight_and_match_dimensions(tmp_path: Path) -> None:
    paths = connectors.generate(tmp_path)
    assert set(paths) == {"male", "female"}
    male = trimesh.load(paths["male"], process=False)
    female = trimesh.load(paths["female"], process=False)
    for mesh in (male, female):
        assert mesh.is_watertight and mesh.is_winding_consistent
        assert mesh.volume > 0.0
    hx, hy, hz = G.male_housing_size
    np.testing.assert_allclose(male.bounds, [[-hx / 2, -hy / 2, 0.0],
                                             [hx / 2, hy / 2, G.plug_height + hz]], atol=1e-7)
    fx, fy, fz = G.female_size
    np.testing.assert_allclose(female.bounds, [[-fx / 2, -fy / 2, 0.0], [fx / 2, fy / 2, fz]],
                               atol=1e-7)
    # The female has a real socket: its volume is the housing less cavity and key slot.
    cx, cy = G.cavity_size
    hollow = (cx * cy + G.key_width * G.key_depth) * G.cavity_depth
    assert female.volume == pytest.approx(fx * fy * fz - hollow, rel=1e-6)


def test_regeneration_is_deterministic_and_matches_committed(tmp_path: Path) -> None:
    first = connectors.generate(tmp_path / "a")
    second = connectors.generate(tmp_path / "b")
    committed = connectors.mesh_paths()
    for name in ("male", "female"):
        assert first[name].read_bytes() == second[name].read_bytes()
        assert first[name].read_bytes() == committed[name].read_bytes(), \
            f"{committed[name]} is stale: run python -m hit_sim.cell.connectors"


def test_box_union_of_touching_boxes_is_one_closed_box() -> None:
    a = Box("a", np.array([0.5, 0.5, 0.5]), np.array([0.5, 0.5, 0.5]))
    b = Box("b", np.array([0.5, 0.5, 0.5]), np.array([1.5, 0.5, 0.5]))
    vertices, faces = box_union_mesh([a, b])
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(2.0)
    assert len(vertices) == 12  # 2 x 1 x 1 grid: 3 x 2 x 2 nodes


def test_invalid_geometry_is_rejected_with_the_value() -> None:
    with pytest.raises(ConfigError, match=r"clearance=0.003"):
        dataclasses.replace(G, clearance=0.003)
    with pytest.raises(ConfigError, match=r"^male_mass must be > 0, got -1.0$"):
        ConnectorGeometry(male_mass=-1.0)
    with pytest.raises(ConfigError, match=r"plug_height=0.02"):
        ConnectorGeometry(plug_height=0.02)


def test_male_dropped_aligned_seats_in_mujoco() -> None:
    """The boxes collide cleanly: a male released aligned settles on the rim, seated."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    female = spec.worldbody.add_body(name="female_1")
    for b in female_collision_boxes():
        female.add_geom(name=f"female_{b.name}", type=mujoco.mjtGeom.mjGEOM_BOX,
                        size=b.half_size, pos=b.pos)
    male = spec.worldbody.add_body(name="male_1", pos=aligned_offset())
    male.add_freejoint()
    for b in male_collision_boxes():
        male.add_geom(name=f"male_{b.name}", type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=b.half_size, pos=b.pos, density=1000.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(500):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qpos[:3], seated_offset(), atol=G.clearance + 1e-4)
