"""Scene YAML validation: bad input names the file, the field and the value; bundled scenes are valid."""

from __future__ import annotations

import pytest
import yaml

from etsim.config import dump_yaml
from etsim.errors import ConfigError
from etsim.scene import SceneSpec, build_scene
from etsim.scene.generate import generate_scene
from etsim.scene.library import bundled_scenes, load_scene_file, resolve_scene


def _write(tmp_path, data) -> str:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.fixture
def good() -> dict:
    return generate_scene(0, "tabletop").model_dump(mode="json")


def test_unknown_key_is_named(tmp_path, good):
    good["camera"]["fov"] = 70
    with pytest.raises(ConfigError, match=r"bad\.yaml: camera\.fov: unknown key 'fov'"):
        load_scene_file(_write(tmp_path, good))


def test_bad_value_is_named_with_its_value(tmp_path, good):
    good["objects"][2]["size"] = [0.1, -0.2, 0.1]
    with pytest.raises(ConfigError, match=r"bad\.yaml: objects\.2\.size\.1: .*greater than 0 \(got -0\.2\)"):
        load_scene_file(_write(tmp_path, good))


def test_bad_enum_and_reference_are_named(tmp_path, good):
    good["objects"][0]["shape"] = "teapot"
    with pytest.raises(ConfigError, match=r"objects\.0\.shape: .*'teapot'"):
        load_scene_file(_write(tmp_path, good))
    good["objects"][0]["shape"] = "box"
    good["objects"][1]["material"] = "nope"
    with pytest.raises(ConfigError, match=r"objects\.1\.material: unknown material 'nope'"):
        load_scene_file(_write(tmp_path, good))


def test_yaml_syntax_error_names_the_line(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\ncamera: {width: 3\n")
    with pytest.raises(ConfigError, match=r"broken\.yaml:\d+:\d+: invalid YAML"):
        load_scene_file(path)


def test_unknown_scene_lists_the_bundled_ones():
    with pytest.raises(ConfigError, match=r"bundled: .*office"):
        resolve_scene("no_such_scene")


def test_same_seed_same_spec_bytes_and_roundtrip():
    for kind in ("room", "tabletop", "outdoor", "objects"):
        a, b = dump_yaml(generate_scene(11, kind)), dump_yaml(generate_scene(11, kind))
        assert a == b
        assert a != dump_yaml(generate_scene(12, kind))
        assert SceneSpec.model_validate(yaml.safe_load(a)) == generate_scene(11, kind)


@pytest.mark.parametrize("name", ["office", "tabletop", "yard", "objects"])
def test_bundled_scene_builds(name):
    assert name in bundled_scenes()
    scene = build_scene(resolve_scene(name))
    assert scene.model.ngeom == len(scene.spec.objects)
    assert scene.model.vis.headlight.active == 0
    assert scene.model.nlight >= 1


def test_randomize_keeps_layout_and_changes_looks():
    from etsim.scene.randomize import randomize

    base = resolve_scene("objects")
    a, b = randomize(base, 4), randomize(base, 4)
    assert a == b and a != randomize(base, 5) and a.seed == 4
    assert [o.pos for o in a.objects] == [o.pos for o in base.objects]
    assert [o.shape for o in a.objects] == [o.shape for o in base.objects]
    assert all(a.textures[k].seed != base.textures[k].seed for k in base.textures)
    assert a.lighting.lights[0].dir != base.lighting.lights[0].dir


def test_path_geometry_errors_name_the_file_and_field(tmp_path, good):
    positions = good["trajectory"]["positions"]
    positions[1] = list(positions[0])
    coincide = r"bad\.yaml: trajectory: positions\[0\] and positions\[1\] coincide"
    with pytest.raises(ConfigError, match=coincide):
        load_scene_file(_write(tmp_path, good))
    scene = resolve_scene("objects")
    moving = next(o for o in scene.objects if o.motion.kind == "path")
    waypoints = [list(moving.motion.waypoints[0])] * len(moving.motion.waypoints)
    broken = scene.model_copy(
        update={
            "objects": [
                o.model_copy(update={"motion": o.motion.model_copy(update={"waypoints": waypoints})})
                if o.name == moving.name
                else o
                for o in scene.objects
            ]
        }
    )
    named = rf"scene 'objects': objects\['{moving.name}'\]\.motion: .*coincide"
    with pytest.raises(ConfigError, match=named):
        build_scene(broken)
