"""Gazebo SDF import on small hand-written worlds."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from apf_mj.cli.main import main
from apf_mj.errors import InputError
from apf_mj.model.resources import default_robot
from apf_mj.model.sdf import convert, pose_matrix, read_sdf
from apf_mj.model.world import load_scenario

WORLD = """<?xml version="1.0"?>
<sdf version="1.6">
  <world name="default">
    <model name="ground_plane">
      <static>1</static>
      <link name="link">
        <collision name="collision">
          <geometry><plane><normal>0 0 1</normal><size>100 100</size></plane></geometry>
        </collision>
      </link>
    </model>
    <model name="crate">
      <static>true</static>
      <pose frame="">2 1 0.5 0 0 0.5</pose>
      <link name="link">
        <pose>0.2 0 0 0 0 0.3</pose>
        <collision name="collision">
          <pose>0 0.1 0 0 0 0</pose>
          <geometry><box><size>0.4 1.0 1.0</size></box></geometry>
        </collision>
        <visual name="visual"><geometry><box><size>0.4 1.0 1.0</size></box></geometry></visual>
      </link>
    </model>
    <model name="yard">
      <static>1</static>
      <pose>-2 3 0 0 0 1.5708</pose>
      <model name="post">
        <pose>1 0 0.5 0 0 0</pose>
        <link name="link">
          <collision name="c"><geometry><cylinder><radius>0.2</radius>
            <length>1</length></cylinder></geometry></collision>
        </link>
      </model>
    </model>
    <model name="statue">
      <static>1</static>
      <link name="link">
        <collision name="c"><geometry><mesh><uri>model://statue.dae</uri></mesh></geometry>
        </collision>
      </link>
    </model>
    <model name="rover">
      <pose>5 5 0 0 0 0</pose>
      <link name="link">
        <collision name="c"><geometry><box><size>1 1 1</size></box></geometry></collision>
      </link>
    </model>
    <plugin name="wind" filename="libwind.so"/>
  </world>
</sdf>
"""


@pytest.fixture
def sdf(tmp_path):
    path = tmp_path / "small.world"
    path.write_text(WORLD)
    return path


def test_poses_compose_model_link_and_collision(sdf):
    conversion = read_sdf(sdf)
    crate = next(s for s in conversion.shapes if s.name.startswith("crate"))
    expected = pose_matrix("2 1 0.5 0 0 0.5") @ pose_matrix("0.2 0 0 0 0 0.3") @ pose_matrix(
        "0 0.1 0 0 0 0")
    np.testing.assert_allclose(crate.pos, expected[:3, 3], atol=1e-12)
    assert crate.kind == "box" and crate.size == pytest.approx((0.2, 0.5, 0.5))
    yaw = 2 * math.atan2(crate.quat[3], crate.quat[0])
    assert yaw == pytest.approx(0.8)


def test_nested_model_cylinder(sdf):
    post = next(s for s in read_sdf(sdf).shapes if s.kind == "cylinder")
    assert post.name == "yard/post/link/c"
    np.testing.assert_allclose(post.pos, [-2.0, 4.0, 0.5], atol=1e-4)  # (1, 0) turned 90 deg
    assert post.size == pytest.approx((0.2, 0.5))


def test_unsupported_parts_are_reported_by_name(sdf):
    conversion = read_sdf(sdf)
    skipped = "\n".join(conversion.skipped)
    assert "statue/link/c" in skipped and "mesh geometry" in skipped
    assert "model 'rover': not static" in skipped
    assert "world plugin 'wind'" in skipped
    assert conversion.floor
    assert len(conversion.shapes) == 2


def test_pose_matrix_is_roll_pitch_yaw_about_fixed_axes():
    t = pose_matrix("0 0 0 0.3 -0.2 1.1")
    rx = np.array([[1, 0, 0], [0, math.cos(0.3), -math.sin(0.3)], [0, math.sin(0.3),
                   math.cos(0.3)]])
    ry = np.array([[math.cos(-0.2), 0, math.sin(-0.2)], [0, 1, 0],
                   [-math.sin(-0.2), 0, math.cos(-0.2)]])
    rz = np.array([[math.cos(1.1), -math.sin(1.1), 0], [math.sin(1.1), math.cos(1.1), 0],
                   [0, 0, 1]])
    np.testing.assert_allclose(t[:3, :3], rz @ ry @ rx, atol=1e-12)


def test_converted_world_loads_with_the_obstacles_in_place(sdf, tmp_path):
    out = tmp_path / "small.xml"
    convert(sdf, out, start=(0.0, 0.0, 0.0), goal=(4.0, -2.0))
    scenario = load_scenario(out, default_robot())
    crate = next(o for o in scenario.obstacles if "crate" in o.name)
    expected = pose_matrix("2 1 0.5 0 0 0.5") @ pose_matrix("0.2 0 0 0 0 0.3") @ pose_matrix(
        "0 0.1 0 0 0 0")
    np.testing.assert_allclose(crate.pos, expected[:3, 3], atol=1e-6)
    np.testing.assert_allclose(crate.rot, expected[:3, :3], atol=1e-6)
    assert int(scenario.model.geom_type[crate.geom]) == mujoco.mjtGeom.mjGEOM_BOX
    assert "left out: collision 'statue/link/c'" in out.read_text()


def test_cli_import_reports_what_it_left_out(sdf, tmp_path, capsys):
    out = tmp_path / "w.xml"
    assert main(["world", "import-sdf", str(sdf), "-o", str(out), "--start", "0,0,0",
                 "--goal", "4,-2"]) == 0
    printed = capsys.readouterr().out
    assert "2 obstacles" in printed and "left out: model 'rover': not static" in printed
    assert out.is_file()


def test_malformed_sdf_names_file_and_line(tmp_path, capsys):
    bad = tmp_path / "bad.world"
    bad.write_text("<sdf version='1.6'>\n<world name='x'>\n<model name='m'>\n</world>\n</sdf>\n")
    with pytest.raises(InputError, match=r"bad.world: malformed XML at line 4"):
        read_sdf(bad)
    assert main(["world", "import-sdf", str(bad), "-o", str(tmp_path / "o.xml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("apf-mj: error: SDF file") and "line 4" in err
    assert not (tmp_path / "o.xml").exists()


def test_an_sdf_world_given_to_run_is_told_how_to_convert(sdf, capsys):
    assert main(["run", "--world", str(sdf), "--no-record"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "a Gazebo SDF file, not MJCF" in err and "apf-mj world import-sdf" in err


def test_an_sdf_robot_or_a_path_with_spaces_is_told_plainly(sdf, tmp_path, capsys):
    assert main(["run", "--robot", str(sdf), "--no-record"]) == 2
    err = capsys.readouterr().err
    assert "robot file" in err and "not MJCF" in err and "import-sdf" not in err
    spaced = tmp_path / "a world.world"
    spaced.write_text(sdf.read_text())
    assert main(["run", "--world", str(spaced), "--no-record"]) == 2
    assert f"import-sdf '{spaced}' -o" in capsys.readouterr().err


def _one_box(name: str = "crate", pose: str = "1 1 0.5 0 0 0", size: str = "0.4 0.4 1") -> str:
    return (f'<model name="{name}"><static>1</static><pose>{pose}</pose><link name="l">'
            f'<collision name="c"><geometry><box><size>{size}</size></box></geometry>'
            '</collision></link></model>')


def _world(tmp_path, models: str):
    path = tmp_path / "hostile.world"
    path.write_text(f'<sdf version="1.6"><world name="w">{models}</world></sdf>')
    return path


def test_models_nested_without_end_are_refused_in_one_line(tmp_path):
    # 5 000 nested models gave a RecursionError traceback.
    deep = ('<model name="m"><static>1</static>' * 5000) + _one_box() + "</model>" * 5000
    with pytest.raises(InputError, match="nested more than 100 deep"):
        read_sdf(_world(tmp_path, deep))


def test_a_model_s_name_cannot_break_out_of_the_world_file(tmp_path):
    import xml.etree.ElementTree as ET

    name = '"/><include file="/etc/passwd"/><x a="'
    source = _world(tmp_path, _one_box(name.replace('"', "&quot;").replace("<", "&lt;")))
    target = tmp_path / "w.xml"
    convert(source, target, (0.0, 0.0, 0.0), (3.0, 0.0))
    geoms = [g for g in ET.parse(target).iter("geom") if g.get("class") != "floor"]
    assert [g.get("name") for g in geoms if name in (g.get("name") or "")] != []
    assert not list(ET.parse(target).iter("include"))


@pytest.mark.parametrize(("pose", "size"), [("1e308 0 0 0 0 0", "1 1 1"),
                                            ("0 0 0 0 0 0", "1e9 1 1")])
def test_poses_and_sizes_beyond_reason_are_refused_when_converted(tmp_path, pose, size):
    # Converted without a word, and only refused when run.
    with pytest.raises(InputError, match="beyond 10000 m"):
        read_sdf(_world(tmp_path, _one_box(pose=pose, size=size)))
