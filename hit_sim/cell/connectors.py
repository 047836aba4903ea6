"""Male and female connector parts: dimensions, collision boxes and visual meshes.

The parts are shaped after the Misumi waterproof E-model crimp wire
connectors the paper's subjects assembled (paper §V): a rectangular female
receptacle with a deep socket and a male plug with a shoulder housing on top.
A key rib on one long side of the plug, off the centre line, runs in a
matching slot in the socket wall, so the male fits one way only (the shape
has no mirror or rotational symmetry). The exact Misumi drawings are not
reproduced: every dimension below is chosen to be of the right size (a few
centimetres, a few grams) and is marked so.

Frames (both z up, metres):

- female body frame: origin at the bottom centre of its housing; the socket
  opens towards +z, the key slot is in the +y wall at ``x = key_offset_x``.
- male body frame: origin at the bottom centre of its plug; the housing sits
  on top of the plug, the key rib is on the plug's +y face.

Collision geometry is made of boxes only (MuJoCo collides convex shapes; the
socket is concave, so it is a floor, four walls and a thinned wall behind the
key slot). The visual meshes are the exact union of the same boxes, written
as watertight OBJ files by ``python -m hit_sim.cell.connectors``.

Insertion model (what the scene and push logic build on): the human leaves
the male *aligned*, its plug tip ``lead_in`` deep in the socket mouth
(:func:`aligned_offset`); the robot pushes it down ``insertion_travel`` until
the housing shoulder rests on the socket rim (:func:`seated_offset`). The
lateral play of the plug in the socket is ``clearance`` per side; a chamfered
mouth (not modelled in the boxes) captures a plug whose axis is off by up to the
insertion model's ``capture_tolerance`` (``hit_sim.config.InsertionConfig``).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hit_sim.constants import CONNECTOR_DIR
from hit_sim.errors import ConfigError

__all__ = [
    "DEFAULT_GEOMETRY",
    "Box",
    "ConnectorGeometry",
    "MESH_NAMES",
    "aligned_offset",
    "box_union_mesh",
    "female_collision_boxes",
    "generate",
    "male_collision_boxes",
    "mesh_paths",
    "seated_offset",
]

MESH_NAMES: tuple[str, ...] = ("male", "female")


class Box(NamedTuple):
    """An axis-aligned box in a part's body frame.

    Attributes:
        name: suffix for the MuJoCo geom name (e.g. ``"plug"``).
        half_size: (3,) half extents [m].
        pos: (3,) centre in the part's body frame [m].
    """

    name: str
    half_size: np.ndarray
    pos: np.ndarray


@dataclass(frozen=True)
class ConnectorGeometry:
    """Dimensions [m] and masses [kg] of one male/female connector pair.

    All values are chosen to resemble a two-pole Misumi waterproof E-model
    crimp connector; none is taken from a drawing.

    Attributes:
        female_size: (x, y, z) outer size of the female housing [m].
        female_wall: thickness of the socket walls [m].
        female_floor: thickness of the socket floor [m].
        key_width: x extent of the key slot in the female +y wall [m].
        key_depth: how far the key slot cuts into the +y wall [m].
        key_offset_x: x of the key slot's centre, off centre for asymmetry [m].
        clearance: lateral play of the plug in the socket, per side [m].
        plug_height: height of the male plug below its housing shoulder [m].
        male_housing_size: (x, y, z) size of the male housing above the plug [m].
        lead_in: depth of the plug tip in the socket mouth when aligned [m].
        male_mass: [kg].
        female_mass: [kg].
    """

    female_size: tuple[float, float, float] = (0.028, 0.020, 0.016)  # chosen
    female_wall: float = 0.0025  # chosen
    female_floor: float = 0.003  # chosen
    key_width: float = 0.004  # chosen
    key_depth: float = 0.0012  # chosen
    key_offset_x: float = 0.006  # chosen: off centre, so no symmetry maps the key onto itself
    clearance: float = 0.0003  # chosen: 0.3 mm per side, a tight hand-assembly fit
    plug_height: float = 0.010  # chosen
    male_housing_size: tuple[float, float, float] = (0.028, 0.020, 0.010)  # chosen: flush with the female
    lead_in: float = 0.002  # chosen
    male_mass: float = 0.004  # chosen [kg], a few grams of PA66
    female_mass: float = 0.007  # chosen [kg]

    def __post_init__(self) -> None:
        for name in ("female_size", "male_housing_size"):
            size = getattr(self, name)
            if len(size) != 3 or min(size) <= 0.0:
                raise ConfigError(f"{name} must be three positive lengths [m], got {size!r}")
        positive = ("female_wall", "female_floor", "key_width", "key_depth", "clearance",
                    "plug_height", "lead_in", "male_mass", "female_mass")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)!r}")
        fx, fy, fz = self.female_size
        if 2.0 * self.female_wall >= min(fx, fy):
            raise ConfigError(f"female_wall={self.female_wall} leaves no socket in {self.female_size}")
        if self.female_floor >= fz:
            raise ConfigError(f"female_floor={self.female_floor} must be < female height {fz}")
        if self.key_depth >= self.female_wall:
            raise ConfigError(f"key_depth={self.key_depth} must be < female_wall={self.female_wall}")
        if 2.0 * self.clearance >= min(self.key_width, self.key_depth):
            raise ConfigError(f"clearance={self.clearance} too large for the key "
                              f"({self.key_width} x {self.key_depth})")
        cx, _ = self.cavity_size
        if abs(self.key_offset_x) + 0.5 * self.key_width >= 0.5 * cx:
            raise ConfigError(f"key_offset_x={self.key_offset_x} puts the key slot outside the "
                              f"socket (half width {0.5 * cx})")
        if self.plug_height >= self.cavity_depth:
            raise ConfigError(f"plug_height={self.plug_height} must be < socket depth "
                              f"{self.cavity_depth} so the shoulder seats on the rim")
        if not 0.0 < self.lead_in < self.plug_height:
            raise ConfigError(f"lead_in={self.lead_in} must be in (0, plug_height={self.plug_height})")
        hx, hy, _ = self.male_housing_size
        if hx <= cx or hy <= self.cavity_size[1] + 2.0 * self.key_depth:
            raise ConfigError(f"male_housing_size={self.male_housing_size} must overhang the "
                              f"socket {self.cavity_size} so the shoulder rests on the rim")

    @property
    def cavity_size(self) -> tuple[float, float]:
        """(x, y) inner size of the socket, without the key slot [m]."""
        fx, fy, _ = self.female_size
        return (fx - 2.0 * self.female_wall, fy - 2.0 * self.female_wall)

    @property
    def cavity_depth(self) -> float:
        """Depth of the socket from rim to floor [m]."""
        return self.female_size[2] - self.female_floor

    @property
    def plug_size(self) -> tuple[float, float, float]:
        """(x, y, z) size of the male plug: the socket less the clearance on each side [m]."""
        cx, cy = self.cavity_size
        return (cx - 2.0 * self.clearance, cy - 2.0 * self.clearance, self.plug_height)

    @property
    def rib_size(self) -> tuple[float, float, float]:
        """(x, y, z) size of the key rib on the plug's +y face [m].

        The rib is narrower than the slot by the clearance on each side and its
        outer face stops the clearance short of the slot's back wall.
        """
        return (self.key_width - 2.0 * self.clearance, self.key_depth, self.plug_height)

    @property
    def insertion_travel(self) -> float:
        """Depth the male moves from aligned (tip in the mouth) to fully seated [m]."""
        return self.plug_height - self.lead_in

    @property
    def male_height(self) -> float:
        """Total height of the male, plug plus housing [m]."""
        return self.plug_height + self.male_housing_size[2]


DEFAULT_GEOMETRY = ConnectorGeometry()


def _box(name: str, lo: Sequence[float], hi: Sequence[float]) -> Box:
    lo_arr = np.asarray(lo, dtype=float)
    hi_arr = np.asarray(hi, dtype=float)
    return Box(name, 0.5 * (hi_arr - lo_arr), 0.5 * (hi_arr + lo_arr))


def female_collision_boxes(geom: ConnectorGeometry = DEFAULT_GEOMETRY) -> list[Box]:
    """The female housing as boxes in its body frame (origin at the bottom centre).

    Returns floor, the -x/+x walls (full depth in y), the -y wall, the +y wall
    in two pieces either side of the key slot, and the thinned wall behind the
    slot (``key_back``). Adjacent boxes touch; none overlap.
    """
    fx, fy, fz = geom.female_size
    ax, ay = 0.5 * fx, 0.5 * fy
    cx, cy = 0.5 * geom.cavity_size[0], 0.5 * geom.cavity_size[1]
    t = geom.female_floor
    k0 = geom.key_offset_x - 0.5 * geom.key_width
    k1 = geom.key_offset_x + 0.5 * geom.key_width
    slot_back = cy + geom.key_depth
    return [
        _box("floor", (-ax, -ay, 0.0), (ax, ay, t)),
        _box("wall_xn", (-ax, -ay, t), (-cx, ay, fz)),
        _box("wall_xp", (cx, -ay, t), (ax, ay, fz)),
        _box("wall_yn", (-cx, -ay, t), (cx, -cy, fz)),
        _box("wall_yp_a", (-cx, cy, t), (k0, ay, fz)),
        _box("wall_yp_b", (k1, cy, t), (cx, ay, fz)),
        _box("key_back", (k0, slot_back, t), (k1, ay, fz)),
    ]


def male_collision_boxes(geom: ConnectorGeometry = DEFAULT_GEOMETRY) -> list[Box]:
    """The male part as boxes in its body frame (origin at the bottom centre of the plug).

    Returns the housing (on top of the plug), the plug and the key rib on the
    plug's +y face at ``x = key_offset_x``.
    """
    px, py, ph = geom.plug_size
    hx, hy, hz = geom.male_housing_size
    rx, ry, _ = geom.rib_size
    xo = geom.key_offset_x
    return [
        _box("housing", (-0.5 * hx, -0.5 * hy, ph), (0.5 * hx, 0.5 * hy, ph + hz)),
        _box("plug", (-0.5 * px, -0.5 * py, 0.0), (0.5 * px, 0.5 * py, ph)),
        _box("key_rib", (xo - 0.5 * rx, 0.5 * py, 0.0), (xo + 0.5 * rx, 0.5 * py + ry, ph)),
    ]


def seated_offset(geom: ConnectorGeometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """(3,) position [m] of the male frame in the female frame when fully seated.

    Seated means the housing shoulder rests on the socket rim.
    """
    return np.array([0.0, 0.0, geom.female_size[2] - geom.plug_height])


def aligned_offset(geom: ConnectorGeometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """(3,) position [m] of the male frame in the female frame when aligned, not inserted.

    Aligned means on the socket axis with the plug tip ``lead_in`` deep in the
    mouth; it lies ``insertion_travel`` above :func:`seated_offset`.
    """
    return seated_offset(geom) + np.array([0.0, 0.0, geom.insertion_travel])


# --- Meshes -------------------------------------------------------------------


def box_union_mesh(boxes: Sequence[Box]) -> tuple[np.ndarray, np.ndarray]:
    """The exact surface of a union of axis-aligned boxes.

    The boxes' faces define a rectilinear grid; a grid cell is solid when its
    centre lies in any box, and every face between a solid and an empty cell
    becomes two outward-facing triangles. Vertices sit on grid nodes only, so
    there are no T-junctions and the surface is closed.

    Args:
        boxes: the solid boxes.

    Returns:
        vertices (v, 3) [m] and faces (f, 3) int, counter-clockwise seen from outside.
    """
    lo = np.array([b.pos - b.half_size for b in boxes])
    hi = np.array([b.pos + b.half_size for b in boxes])
    # Round to 1e-9 m so that coordinates that agree physically give one grid line.
    axes = [np.unique(np.round(np.concatenate([lo[:, a], hi[:, a]]), 9)) for a in range(3)]
    centres = [0.5 * (ax[1:] + ax[:-1]) for ax in axes]
    cx, cy, cz = np.meshgrid(*centres, indexing="ij")
    solid = np.zeros(cx.shape, dtype=bool)
    for b_lo, b_hi in zip(lo, hi, strict=True):
        solid |= ((cx > b_lo[0]) & (cx < b_hi[0]) & (cy > b_lo[1]) & (cy < b_hi[1])
                  & (cz > b_lo[2]) & (cz < b_hi[2]))
    padded = np.pad(solid, 1, constant_values=False)

    node_index: dict[tuple[int, int, int], int] = {}
    vertices: list[tuple[float, float, float]] = []
    faces: list[tuple[int, int, int]] = []

    def node(i: int, j: int, k: int) -> int:
        key = (i, j, k)
        if key not in node_index:
            node_index[key] = len(vertices)
            vertices.append((axes[0][i], axes[1][j], axes[2][k]))
        return node_index[key]

    for axis in range(3):
        u, w = (axis + 1) % 3, (axis + 2) % 3  # (axis, u, w) is right-handed
        diff = np.diff(padded.astype(np.int8), axis=axis)
        # diff == -1: solid below, empty above along +axis -> outward normal +axis.
        for sign in (-1, 1):
            for idx in np.argwhere(diff == sign):
                # idx is in padded coordinates along every axis; the face sits on
                # grid line idx[axis] along `axis` and spans cell idx-1 along u, w.
                plane = int(idx[axis])
                iu, iw = int(idx[u]) - 1, int(idx[w]) - 1
                corners = []
                for du, dw in ((0, 0), (1, 0), (1, 1), (0, 1)):
                    ijk = [0, 0, 0]
                    ijk[axis], ijk[u], ijk[w] = plane, iu + du, iw + dw
                    corners.append(node(*ijk))
                if sign == 1:  # empty below, solid above: normal -axis, reverse winding
                    corners.reverse()
                a, b, c, d = corners
                faces.append((a, b, c))
                faces.append((a, c, d))
    return np.array(vertices, dtype=float), np.array(faces, dtype=np.int64)


def _write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Write the mesh with trimesh's OBJ exporter, as ``robot/ur5e_model.py`` writes the robot's."""
    import trimesh  # only the mesh generator needs it (the simulation reads the files)

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    path.write_text(trimesh.exchange.obj.export_obj(mesh, include_normals=False), encoding="ascii",
                    newline="\n")


def mesh_paths(directory: Path = CONNECTOR_DIR) -> dict[str, Path]:
    """Paths of the committed visual meshes: ``{"male": ..., "female": ...}``."""
    return {name: Path(directory) / f"{name}.obj" for name in MESH_NAMES}


def generate(out_dir: Path | str = CONNECTOR_DIR,
             geom: ConnectorGeometry = DEFAULT_GEOMETRY) -> dict[str, Path]:
    """Write ``male.obj`` and ``female.obj`` (metres, body frames as above) into out_dir.

    The output depends on ``geom`` only: the same geometry gives identical bytes.

    Returns:
        ``{"male": path, "female": path}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = mesh_paths(out)
    for name, boxes in (("male", male_collision_boxes(geom)),
                        ("female", female_collision_boxes(geom))):
        vertices, faces = box_union_mesh(boxes)
        _write_obj(paths[name], vertices, faces)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    """Regenerate the connector meshes (``python -m hit_sim.cell.connectors [--out DIR]``)."""
    parser = argparse.ArgumentParser(prog="python -m hit_sim.cell.connectors",
                                     description="Write the connector visual meshes.")
    parser.add_argument("--out", type=Path, default=CONNECTOR_DIR, help="output folder")
    args = parser.parse_args(argv)
    for path in generate(args.out).values():
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
