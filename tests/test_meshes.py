import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
import pytest
import trimesh

from etsim.scene.meshes import (
    MESH_SHAPES,
    SMOOTH_SHAPES,
    box,
    convex_hull,
    extrusion,
    icosphere,
    make_mesh,
    mujoco_mesh_arrays,
    torus,
)
from etsim.scene.textures import make_texture

SIZE = (0.3, 0.2, 0.1)


@pytest.mark.parametrize("shape", list(MESH_SHAPES))
def test_extents_match_size(shape):
    mesh = make_mesh(shape, np.random.default_rng(0), SIZE)
    np.testing.assert_allclose(mesh.extents, SIZE, rtol=1e-6)
    np.testing.assert_allclose(mesh.bounds.mean(axis=0), 0.0, atol=1e-9)
    assert mesh.is_watertight
    assert mesh.volume > 0  # outward-facing winding


@pytest.mark.parametrize("shape", ["box", "hull"])
def test_box_and_hull_are_convex(shape):
    mesh = make_mesh(shape, np.random.default_rng(1), SIZE)
    assert mesh.is_watertight and mesh.is_convex
    assert mesh.volume == pytest.approx(mesh.convex_hull.volume, rel=1e-9)


def test_builders():
    assert icosphere(0.5).extents == pytest.approx([1.0, 1.0, 1.0], rel=1e-6)
    assert torus(0.5, 0.1).extents == pytest.approx([1.2, 1.2, 0.2], rel=1e-3)
    assert torus(0.5, 0.1).volume == pytest.approx(2 * np.pi**2 * 0.5 * 0.1**2, rel=0.02)
    assert box((1.0, 2.0, 3.0)).volume == pytest.approx(6.0)
    hull = convex_hull(np.random.default_rng(0), (1.0, 1.0, 1.0), n_points=30)
    assert np.all(np.linalg.norm(hull.vertices - hull.vertices.mean(axis=0), axis=1) < 1.0)
    prism = extrusion(np.random.default_rng(0), 0.5, 0.2, n_vertices=7)
    assert prism.is_watertight and prism.extents[2] == pytest.approx(0.2)
    assert len(prism.faces) == 4 * 7  # two fans of 7 plus 7 side quads


def test_mesh_is_deterministic():
    a = make_mesh("extrusion", np.random.default_rng(5), SIZE)
    b = make_mesh("extrusion", np.random.default_rng(5), SIZE)
    c = make_mesh("extrusion", np.random.default_rng(6), SIZE)
    assert a.vertices.tobytes() == b.vertices.tobytes()
    assert a.vertices.tobytes() != c.vertices.tobytes()


def test_unknown_shape():
    with pytest.raises(ValueError, match=r"'teapot'.*box.*extrusion"):
        make_mesh("teapot", np.random.default_rng(0), SIZE)


@pytest.mark.parametrize("shape", list(MESH_SHAPES))
@pytest.mark.parametrize("smooth", [False, True])
def test_arrays_layout(shape, smooth):
    mesh = make_mesh(shape, np.random.default_rng(2), SIZE)
    arrays = mujoco_mesh_arrays(mesh, 0.05, smooth)
    n_vert = 3 * len(mesh.faces)
    assert arrays["uservert"].shape == (3 * n_vert,)
    assert arrays["usertexcoord"].shape == (2 * n_vert,)
    assert arrays["usernormal"].shape == (3 * n_vert,)
    np.testing.assert_array_equal(arrays["userface"], np.arange(n_vert))
    assert np.all(np.isfinite(arrays["usertexcoord"]))
    normals = arrays["usernormal"].reshape(-1, 3)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)
    if not smooth:  # flat normals: the three corners of a face share its normal
        np.testing.assert_allclose(normals.reshape(-1, 3, 3), np.repeat(mesh.face_normals[:, None], 3, 1))


@pytest.mark.parametrize("texture_size_m", [0.05, 0.25])
def test_uv_scale_on_box_faces(texture_size_m):
    mesh = box(SIZE)
    arrays = mujoco_mesh_arrays(mesh, texture_size_m, smooth=False)
    xyz = arrays["uservert"].reshape(-1, 3, 3)  # (F, 3 corners, 3)
    uv = arrays["usertexcoord"].reshape(-1, 3, 2)
    for a, b in [(0, 1), (1, 2), (2, 0)]:  # every triangle edge lies in a box face
        length_m = np.linalg.norm(xyz[:, a] - xyz[:, b], axis=1)
        length_uv = np.linalg.norm(uv[:, a] - uv[:, b], axis=1)
        np.testing.assert_allclose(length_uv, length_m / texture_size_m, rtol=1e-9)


def test_uv_scale_on_hull_is_projected_length():
    # On a slanted face the UV length is the edge's projection onto the face's dominant-axis plane.
    mesh = make_mesh("hull", np.random.default_rng(3), SIZE)
    arrays = mujoco_mesh_arrays(mesh, 0.1, smooth=False)
    xyz = arrays["uservert"].reshape(-1, 3, 3)
    uv = arrays["usertexcoord"].reshape(-1, 3, 2)
    axis = np.argmax(np.abs(mesh.face_normals), axis=1)
    edge = xyz[:, 1] - xyz[:, 0]
    edge[np.arange(len(axis)), axis] = 0.0
    np.testing.assert_allclose(
        np.linalg.norm(uv[:, 1] - uv[:, 0], axis=1), np.linalg.norm(edge, axis=1) / 0.1
    )


def _render_center(shape: str, texture: np.ndarray, texture_size_m: float) -> np.ndarray:
    """Render a textured mesh (free body) from 0.6 m above with a fixed light and no headlight."""
    spec = mujoco.MjSpec()
    spec.visual.headlight.active = 0
    tex = spec.add_texture(
        name="tex",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        width=texture.shape[1],
        height=texture.shape[0],
        nchannel=3,
    )
    tex.data = texture.tobytes()
    material = spec.add_material(name="mat")
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "tex"
    mesh = make_mesh(shape, np.random.default_rng(0), (0.3, 0.3, 0.1))
    mjmesh = spec.add_mesh(name="mesh", **mujoco_mesh_arrays(mesh, texture_size_m, shape in SMOOTH_SHAPES))
    mjmesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_EXACT
    body = spec.worldbody.add_body(name="obj")
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="mesh", material="mat")
    spec.worldbody.add_light(
        pos=[0.2, 0.2, 2.0], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    spec.worldbody.add_camera(name="top", pos=[0, 0, 0.6], fovy=45)
    model = spec.compile()
    assert model.mesh_vertnum[0] == model.mesh_texcoordnum[0] == 3 * len(mesh.faces)  # not re-merged
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, 120, 160) as renderer:
        renderer.update_scene(data, camera="top")
        image = renderer.render().astype(float).mean(axis=2)
    return image[40:80, 60:100]  # inside the top face of the mesh


@pytest.fixture(scope="module")
def checker() -> np.ndarray:
    return make_texture("checker", np.random.default_rng(1), 128, scale=2.0, octaves=1)


def test_texture_shows_on_rendered_mesh(checker):
    textured = _render_center("box", checker, 0.1)
    flat = _render_center("box", np.full_like(checker, 128), 0.1)
    assert flat.std() < 1.0  # flat face, directional light: uniform without texture
    assert textured.std() > 15.0


def test_texture_size_sets_rendered_frequency(checker):
    def roughness(image):
        return np.abs(np.diff(image, axis=1)).mean() / image.std()

    coarse, fine = _render_center("hull", checker, 0.3), _render_center("hull", checker, 0.1)
    assert coarse.std() > 10.0 and fine.std() > 10.0
    assert roughness(fine) > 1.8 * roughness(coarse)


def test_exact_inertia_of_torus_as_free_body():
    mesh = trimesh.creation.torus(0.1, 0.03, major_sections=48, minor_sections=24)
    spec = mujoco.MjSpec()
    mjmesh = spec.add_mesh(name="torus", **mujoco_mesh_arrays(mesh, 0.1, smooth=True))
    mjmesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_EXACT
    body = spec.worldbody.add_body(name="obj")
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="torus", density=1000.0)
    model = spec.compile()
    assert model.body_mass[1] == pytest.approx(1000.0 * mesh.volume, rel=1e-5)
