"""A URDF arm's visual geometry in a recording, so that a UR5 looks like a UR5 and not like sticks.

Each ``<visual>`` of a link in the chain is logged once, static, in its link's frame: a mesh as
``Asset3D`` (a file rerun reads: .stl, .obj, .glb, .gltf; ``package://``, ``file://`` and relative
names are looked up in the URDF file's folder and the one above it, and only there: a recording may
be shared, and a mesh is embedded in it; at most ``MAX_MESH_BYTES`` each), a box, cylinder or sphere
as ``Boxes3D``, ``Cylinders3D`` or ``Ellipsoids3D``, with the visual's origin as a static transform.
The link's placement at every sample time (Pinocchio's kinematics,
:meth:`alcpso.models.robot.URDFArm.link_placements`) is one ``Transform3D`` column over the
timeline, so the geometry moves with the sticks. URDF metres become the recording's millimetres.

Entities: ``/arm/visuals/{link}`` (the link's placement over time) and ``/arm/visuals/{link}/{k}``
(its k-th visual, k = 0, 1, ...).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..models.urdf import read_urdf

DEFAULT_COLOR = (170, 170, 170, 255)
MESH_SUFFIXES = (".stl", ".obj", ".glb", ".gltf")
MAX_MESH_BYTES = 64 << 20        # a mesh is copied into the recording: the largest arm meshes are a few MB


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of a URDF link, read without Pinocchio.

    Attributes
    ----------
    link : str
        The link it belongs to.
    kind : {"box", "cylinder", "sphere", "mesh"}
        Its geometry.
    size : tuple of float
        Box: x, y, z edges; cylinder: radius, length; sphere: radius; mesh: the scale per axis (m).
    origin : array (4, 4)
        Its placement in the link's frame, translation in m.
    color : tuple of int or None
        RGBA, 0..255, from its material; None without one (a primitive is drawn grey, a mesh in its
        own colours).
    mesh : Path or None
        The mesh file, found beside the URDF file; None for a primitive.
    """

    link: str
    kind: str
    size: tuple[float, ...]
    origin: np.ndarray
    color: tuple[int, int, int, int] | None
    mesh: Path | None = None


def _floats(text: str | None, default: str) -> list[float]:
    return [float(v) for v in (text or default).split()]


def _origin(element) -> np.ndarray:
    """A URDF ``<origin xyz rpy>`` as a 4 x 4 placement (rpy: fixed-axis roll, pitch, yaw)."""
    xyz = _floats(None if element is None else element.get("xyz"), "0 0 0")
    r, p, y = _floats(None if element is None else element.get("rpy"), "0 0 0")
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    out = np.eye(4)
    out[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                   [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                   [-sp, cp * sr, cp * cr]]
    out[:3, 3] = xyz
    return out


def _color(material, named: dict[str, tuple[int, int, int, int]]) -> tuple[int, int, int, int] | None:
    if material is None:
        return None
    rgba = material.find("color")
    if rgba is not None:
        values = _floats(rgba.get("rgba"), "0.7 0.7 0.7 1")
        return tuple(int(round(255 * min(max(v, 0.0), 1.0))) for v in values)
    return named.get(material.get("name"))


def _mesh_file(urdf: Path, filename: str) -> tuple[Path | None, str]:
    """``package://pkg/rest``, ``file://...`` or a relative name, looked up in the URDF file's folder and
    the one above it (where a ROS package's ``meshes/`` sits beside its ``urdf/``), and never outside
    those two: the file and why it is not drawn (empty when it is)."""
    folders = [urdf.resolve().parent]
    folders.append(folders[0].parent)
    if filename.startswith("file://"):
        candidates = [Path(filename[len("file://"):])]
    else:
        rest = filename.split("://", 1)[1].split("/", 1)[-1] if "://" in filename else filename
        candidates = [folder / rest for folder in folders]
    found = next((c.resolve() for c in candidates if c.is_file()), None)
    if found is None:
        return None, "not found"
    if not any(found.is_relative_to(folder) for folder in folders):
        return None, f"outside the URDF's folder and the one above it ({folders[1]})"
    if found.suffix.lower() not in MESH_SUFFIXES:
        return None, f"a {found.suffix} file, which rerun does not read"
    if found.stat().st_size > MAX_MESH_BYTES:
        return None, f"larger than {MAX_MESH_BYTES >> 20} MiB"
    return found, ""


def urdf_visuals(path, links) -> list[Visual]:
    """The visuals of the named ``links`` of a URDF file, in the file's order.

    A mesh that is not found, lies outside the URDF's folders, is too large or that rerun cannot read
    is left out (one warning for all of them), so a recording is still written; the sticks show the
    arm in any case.

    Examples
    --------
    >>> from alcpso.base import resources
    >>> v = urdf_visuals(resources.data("robots", "ur5.urdf"), ["base_link"])
    >>> v[0].kind, v[0].size
    ('cylinder', (0.075, 0.06))
    """
    path = Path(path)
    root = read_urdf(path).root
    named = {m.get("name"): _color(m, {}) for m in root.findall("material") if m.find("color") is not None}
    wanted = set(links)
    out, left_out = [], []
    for link in root.findall("link"):
        name = link.get("name")
        if name not in wanted:
            continue
        for visual in link.findall("visual"):
            geometry = visual.find("geometry")
            shape = None if geometry is None or len(geometry) == 0 else geometry[0]
            if shape is None:
                continue
            color, origin = _color(visual.find("material"), named), _origin(visual.find("origin"))
            if shape.tag == "box":                    # every number was checked by read_urdf
                out.append(Visual(name, "box", tuple(_floats(shape.get("size"), "0 0 0")), origin, color))
            elif shape.tag == "cylinder":
                size = (float(shape.get("radius", 0)), float(shape.get("length", 0)))
                out.append(Visual(name, "cylinder", size, origin, color))
            elif shape.tag == "sphere":
                out.append(Visual(name, "sphere", (float(shape.get("radius", 0)),), origin, color))
            elif shape.tag == "mesh":
                filename = shape.get("filename", "")
                mesh, why = _mesh_file(path, filename)
                if mesh is None:
                    left_out.append(f"{filename!r} of link {name!r} is {why}")
                    continue
                scale = tuple(_floats(shape.get("scale"), "1 1 1"))
                out.append(Visual(name, "mesh", scale, origin, color, mesh))
    if left_out:
        more = f" (and {len(left_out) - 1} more)" if len(left_out) > 1 else ""
        warnings.warn(f"{path.name}: {len(left_out)} mesh{'es are' if len(left_out) > 1 else ' is'} not drawn: "
                      f"{left_out[0]}{more}", RuntimeWarning, stacklevel=2)
    return out


def log_visuals(rr, rec, arm, q, index) -> None:
    """The arm's visuals (static, in their links' frames) and its links' placements at the angles ``q``
    (radians, one row per time of ``index``)."""
    visuals = urdf_visuals(arm.path, _chain_links(arm))
    if not visuals:
        return
    links = list(dict.fromkeys(v.link for v in visuals))
    placements = arm.link_placements(q, links)                         # (T, links, 4, 4) mm
    for i, link in enumerate(links):
        rec.send_columns(f"arm/visuals/{link}", index,
                         rr.Transform3D.columns(translation=placements[:, i, :3, 3],
                                                mat3x3=placements[:, i, :3, :3]), strict=True)
    count: dict[str, int] = {}
    for v in visuals:
        k = count[v.link] = count.get(v.link, -1) + 1
        entity = f"arm/visuals/{v.link}/{k}"
        scale = 1000.0 * np.asarray(v.size) if v.kind == "mesh" else None
        rec.log(entity, rr.Transform3D(translation=1000.0 * v.origin[:3, 3], mat3x3=v.origin[:3, :3],
                                       scale=scale), static=True, strict=True)
        rec.log(entity, _shape(rr, v), static=True, strict=True)


def _shape(rr, v: Visual):
    if v.kind == "mesh":
        return rr.Asset3D(path=v.mesh, albedo_factor=v.color)
    solid, color = rr.components.FillMode.Solid, [v.color or DEFAULT_COLOR]
    mm = [1000.0 * s for s in v.size]
    if v.kind == "box":
        return rr.Boxes3D(half_sizes=[[s / 2.0 for s in mm]], colors=color, fill_mode=solid)
    if v.kind == "cylinder":
        return rr.Cylinders3D(radii=[mm[0]], lengths=[mm[1]], colors=color, fill_mode=solid)
    return rr.Ellipsoids3D(half_sizes=[[mm[0]] * 3], colors=color, fill_mode=solid)


def _chain_links(arm) -> list[str]:
    """Every link of the file from the base link to the tip link: their visuals move with the chain."""
    root = read_urdf(arm.path).root
    parent_of = {j.find("child").get("link"): j.find("parent").get("link") for j in root.findall("joint")}
    links, link = [arm.tip_link], arm.tip_link
    while link != arm.base_link and link in parent_of:
        link = parent_of[link]
        links.append(link)
    return links[::-1]
