"""Hostile input, round four: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import pytest

from apf_mj.cli import main

QUICK = ["--time-limit", "0.2", "--no-record"]

MOVER_WORLD = """<mujoco><worldbody><geom name="floor" type="plane" size="8 8 .1"/>
<site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>{body}</worldbody>
<custom><text name="apf_mj:mover:{text}" data="{data}"/></custom></mujoco>"""
PERSON = '<body name="p" mocap="true" pos="0 3 0.86"><geom type="capsule" size="0.25 0.6"/></body>'


def one_error(capsys) -> str:
    """The one line a refused command printed on stderr, with nothing on stdout."""
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("apf-mj: error: "), captured.err
    assert captured.out == ""
    return lines[0]


@pytest.mark.parametrize(("data", "body", "message"), [
    # Before: nan positions (a route of no length has a period of 0) and a RuntimeWarning.
    ("motion=path speeds=1 mode=bounce points=0,2;0,2", PERSON,
     "motion path needs points that are not all the same"),
    ("motion=curve speeds=1 points=1,1;1,1;1,1", PERSON,
     "motion curve needs points that are not all the same"),
    # Before: an overflow warning, then a run with the mover nowhere.
    ("motion=path speeds=1 points=1e300,0;0,0", PERSON,
     "every point must be finite and within 10000 m of the origin"),
    # Before: the second points= won silently.
    ("motion=path speeds=1 points=0,2;0,-2 points=1,1;2,2", PERSON, "points= is given twice"),
    # Before: ignored in a world with no mocap body at all.
    ("motion=still", "", "custom text apf_mj:mover:p names no mocap body"),
])
def test_a_broken_mover_text_is_refused_naming_the_mover(tmp_path, capsys, data, body,
                                                        message):
    world = tmp_path / "movers.xml"
    world.write_text(MOVER_WORLD.format(body=body, text="p", data=data))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    line = one_error(capsys)
    assert f"world file {world}: " in line and message in line
