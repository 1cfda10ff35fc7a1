"""Textured mesh geometry made with trimesh, ready for MuJoCo's ``MjSpec.add_mesh``.

Builders return ``trimesh.Trimesh`` objects centred at the origin (bounding-box centre), in metres.
``mujoco_mesh_arrays`` unmerges vertices per face and gives every vertex triplanar (box-projected)
texture coordinates in units of ``texture_size_m``, so texel density is uniform in metres on every
shape and the tiling texture repeats every ``texture_size_m``.

MuJoCo 4.0.1 facts this relies on (checked by rendering): ``add_mesh(uservert=, userface=,
usertexcoord=, usernormal=)`` with one texcoord and one normal per vertex keeps all three arrays
as given (no vertex merging, no UV flip; ``userfacetexcoord`` defaults to ``userface``). MuJoCo moves
the mesh to its inertial frame and compensates in the geom pose, which does not affect the UVs. The
material's ``texrepeat`` multiplies these UVs (keep it at its default (1, 1)); ``texuniform`` must stay
off, it rescales mesh UVs. For non-convex meshes (torus, extrusion) as free bodies, set the mesh's
``inertia`` to ``mjMESH_INERTIA_EXACT``: the default (legacy) uses the convex hull volume.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import trimesh

SMOOTH_SHAPES = frozenset({"icosphere", "torus"})  # shapes that look right with smooth vertex normals

# Triplanar projection: for a face whose dominant normal axis is a, (u, v) are the coordinates along
# _UV_AXES[a]; the axes are cyclic so that e_u x e_v = +e_a (textures are not mirrored on +a faces).
_UV_AXES = np.array([[1, 2], [2, 0], [0, 1]])


def box(size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Axis-aligned box with full extents ``size`` (x, y, z) in metres."""
    return trimesh.creation.box(extents=np.asarray(size, dtype=float))


def icosphere(radius: float, subdivisions: int = 3) -> trimesh.Trimesh:
    """Icosphere of ``radius`` metres; 3 subdivisions give 1280 faces."""
    return trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)


def torus(major_radius: float, minor_radius: float) -> trimesh.Trimesh:
    """Torus around the z axis, tube centre at ``major_radius`` and tube radius ``minor_radius``."""
    return trimesh.creation.torus(
        major_radius=major_radius, minor_radius=minor_radius, major_sections=48, minor_sections=24
    )


def convex_hull(
    rng: np.random.Generator, size: tuple[float, float, float], n_points: int = 24
) -> trimesh.Trimesh:
    """Convex hull of ``n_points`` random points in the ellipsoid of full extents ``size``, centred.

    Half the points lie on the ellipsoid surface, so the hull is not a sliver.
    """
    directions = rng.standard_normal((n_points, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    radii = np.where(np.arange(n_points) % 2 == 0, 1.0, rng.uniform(0.0, 1.0, n_points) ** (1.0 / 3.0))
    points = directions * radii[:, None] * (0.5 * np.asarray(size, dtype=float))
    hull = trimesh.convex.convex_hull(points)
    hull.apply_translation(-hull.bounds.mean(axis=0))
    return hull


def extrusion(rng: np.random.Generator, radius: float, height: float, n_vertices: int = 9) -> trimesh.Trimesh:
    """Random star-shaped polygon (radii in [0.45, 1] x ``radius``) extruded ``height`` along z, centred.

    The polygon is star-shaped about the origin, so a triangle fan from the origin triangulates it.
    """
    angles = 2.0 * np.pi * (np.arange(n_vertices) + rng.uniform(-0.3, 0.3, n_vertices)) / n_vertices
    radii = radius * rng.uniform(0.45, 1.0, n_vertices)
    outline = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    vertices = np.vstack([[0.0, 0.0], outline])  # (1 + n, 2); vertex 0 is the fan centre
    ring = np.arange(1, n_vertices + 1)
    faces = np.column_stack([np.zeros(n_vertices, dtype=int), ring, np.roll(ring, -1)])  # counter-clockwise
    mesh = trimesh.creation.extrude_triangulation(vertices=vertices, faces=faces, height=height)
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    return mesh


MESH_SHAPES: dict[str, Callable[[np.random.Generator], trimesh.Trimesh]] = {
    "box": lambda rng: box((1.0, 1.0, 1.0)),
    "icosphere": lambda rng: icosphere(0.5),
    "torus": lambda rng: torus(0.5, 0.18),
    "hull": lambda rng: convex_hull(rng, (1.0, 1.0, 1.0)),
    "extrusion": lambda rng: extrusion(rng, 0.5, 1.0),
}


def make_mesh(shape: str, rng: np.random.Generator, size: tuple[float, float, float]) -> trimesh.Trimesh:
    """Build one of ``MESH_SHAPES`` and scale it per axis so its bounding box is exactly ``size`` (metres).

    Raises:
        ValueError: If ``shape`` is unknown or ``size`` is not three positive extents.
    """
    if shape not in MESH_SHAPES:
        raise ValueError(f"unknown mesh shape {shape!r}; valid shapes: {', '.join(MESH_SHAPES)}")
    target = np.asarray(size, dtype=float)
    if target.shape != (3,) or not np.all(target > 0):
        raise ValueError(f"mesh size must be three positive extents in metres, got {size!r}")
    mesh = MESH_SHAPES[shape](rng)
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    transform = np.eye(4)
    transform[:3, :3] = np.diag(target / mesh.extents)
    mesh.apply_transform(transform)
    return mesh


def triplanar_uv(corners: np.ndarray, face_normals: np.ndarray, texture_size_m: float) -> np.ndarray:
    """Box-projected UVs for each face's corners: the two coordinates off its dominant normal axis.

    Args:
        corners: (F, 3, 3) face corner positions, metres.
        face_normals: (F, 3) unit face normals.
        texture_size_m: Side of one texture tile on the surface, metres.

    Returns:
        (F, 3, 2) texture coordinates; one UV unit = ``texture_size_m`` metres.
    """
    axis = np.argmax(np.abs(face_normals), axis=1)  # (F,)
    uv_axes = _UV_AXES[axis]  # (F, 2)
    uv = np.take_along_axis(corners, uv_axes[:, None, :], axis=2)  # (F, 3, 2) m
    sign = np.sign(face_normals[np.arange(len(axis)), axis])
    uv[:, :, 0] *= np.where(sign == 0, 1.0, sign)[:, None]  # do not mirror the texture on -a faces
    return uv / texture_size_m


def mujoco_mesh_arrays(mesh: trimesh.Trimesh, texture_size_m: float, smooth: bool) -> dict[str, np.ndarray]:
    """Flattened vertex, face, texcoord and normal arrays for ``spec.add_mesh(**arrays)``.

    Vertices are unmerged (each face owns its 3 vertices) so each face can have its own triplanar UVs
    and, when ``smooth`` is False, flat normals; with ``smooth`` the mesh's vertex normals are used.

    Args:
        mesh: Triangle mesh in metres.
        texture_size_m: Surface length over which the texture repeats once, metres.
        smooth: Use interpolated vertex normals (spheres, tori) instead of face normals.

    Returns:
        Dict with ``uservert`` (3V,), ``userface`` (3F,), ``usertexcoord`` (2V,), ``usernormal`` (3V,),
        where V = 3F.
    """
    if texture_size_m <= 0:
        raise ValueError(f"texture_size_m must be positive, got {texture_size_m}")
    corners = mesh.vertices[mesh.faces]  # (F, 3, 3) m
    face_normals = np.asarray(mesh.face_normals)  # (F, 3)
    if smooth:
        normals = np.asarray(mesh.vertex_normals)[mesh.faces]  # (F, 3, 3)
    else:
        normals = np.repeat(face_normals[:, None, :], 3, axis=1)  # (F, 3, 3)
    return {
        "uservert": corners.reshape(-1).astype(np.float64),
        "userface": np.arange(corners.shape[0] * 3, dtype=np.int32),
        "usertexcoord": triplanar_uv(corners, face_normals, texture_size_m).reshape(-1),
        "usernormal": normals.reshape(-1).astype(np.float64),
    }
