"""Shipped models, robots and the layout are found by name, in a checkout and installed."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from apf_mj.errors import InputError
from apf_mj.model import resources
from apf_mj.model.robot import Robot
from apf_mj.model.world import load_scenario


def test_shipped_robots_are_the_robot_files_not_their_scenes():
    robots = resources.shipped_robots()
    assert {"diffbot", "jackal"} <= set(robots)
    assert robots["jackal"] == resources.models_dir() / "jackal" / "jackal.xml"
    assert not any(name.startswith("scene") for name in robots)
    assert "worlds" not in {p.parent.name for p in robots.values()}


@pytest.mark.parametrize("name", sorted(resources.shipped_robots()))
def test_every_shipped_robot_meets_the_robot_contract(name):
    scenario = load_scenario(resources.builtin_worlds()["empty"], resources.robot_path(name))
    assert isinstance(scenario.robot, Robot)


def test_robot_path_takes_a_file_a_name_or_a_checkout_path(tmp_path, monkeypatch):
    own = tmp_path / "mine.xml"
    own.write_text("<mujoco/>")
    assert resources.robot_path(str(own)) == own
    assert resources.robot_path("jackal") == resources.shipped_robots()["jackal"]
    monkeypatch.chdir(tmp_path)  # models/... is no file here: the installed copy is used
    assert resources.robot_path("models/jackal/jackal.xml") == resources.shipped_robots()["jackal"]
    with pytest.raises(InputError,
                       match=r"no shipped robot of that name \(shipped: diffbot, .*jackal"):
        resources.robot_path("nonesuch")


def test_an_installed_package_finds_its_shipped_files(tmp_path, monkeypatch):
    # The wheel's layout: models, layouts and profiles inside the package folder.
    package = tmp_path / "site-packages" / "apf_mj"
    checkout = Path(resources.__file__).resolve().parents[2]
    shutil.copytree(checkout / "models", package / "models")
    shutil.copytree(checkout / "layouts", package / "layouts")
    monkeypatch.setattr(resources, "_PACKAGE", package)
    monkeypatch.chdir(tmp_path)
    assert resources.models_dir() == package / "models"
    assert resources.shipped_robots()["jackal"] == package / "models" / "jackal" / "jackal.xml"
    assert resources.robot_path("models/jackal/jackal.xml") == resources.shipped_robots()["jackal"]
    assert resources.layout_file() == package / "layouts" / "apf_mj_layout.json"
    assert resources.layout_file().is_file()


def test_models_command_lists_everything_shipped_with_its_path(capsys):
    from apf_mj.cli.main import main

    assert main(["models", "--json"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["robots"]["jackal"] == str(resources.shipped_robots()["jackal"])
    assert found["worlds"]["gnron"] == str(resources.builtin_worlds()["gnron"])
    assert found["suites"]["paper"]["worlds"] == ["paper_env1", "paper_env2", "paper_env3"]
    assert "barn" in found["profiles"] and Path(found["profiles"]["barn"]).is_file()
    assert Path(found["layout"]).is_file() and found["layout"].endswith("apf_mj_layout.json")
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    assert "robots (--robot NAME)" in text and str(resources.layout_file()) in text


def test_every_command_takes_a_robot_by_name(tmp_path, monkeypatch, capsys):
    from apf_mj.cli.main import main

    monkeypatch.chdir(tmp_path)  # not in a checkout: names and models/... resolve to the install
    for robot in ("jackal", "models/jackal/jackal.xml"):
        assert main(["run", "--world", "empty", "--robot", robot, "--no-record", "--json",
                     "--time-limit", "1"]) in (0, 1)
        assert json.loads(capsys.readouterr().out)["status"] == "timeout"
    assert main(["run", "--world", "empty", "--robot", "nonesuch", "--no-record"]) == 2
    assert "no shipped robot of that name (shipped: diffbot" in capsys.readouterr().err
