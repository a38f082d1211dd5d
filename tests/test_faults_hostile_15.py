"""Hostile input, round fifteen: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

from conftest import one_error

from apf_mj.cli import main
from apf_mj.errors import did_you_mean


def test_did_you_mean_is_one_ending_in_two_styles():
    assert did_you_mean("etaa", ["eta", "k"]) == "; did you mean 'eta'?"
    assert did_you_mean("ETA", ["eta", "k"], aside=True) == " (did you mean 'eta'?)"
    assert did_you_mean("zzzzzz", ["eta", "k"]) == ""
    assert did_you_mean("maps/etaa", ["eta"]) == ""  # a path, not a name


def test_no_module_but_errors_builds_a_did_you_mean():
    from pathlib import Path

    import apf_mj

    root = Path(apf_mj.__file__).parent
    builders = sorted(str(p.relative_to(root)) for p in root.rglob("*.py")
                      if "get_close_matches" in p.read_text() or "close!r" in p.read_text())
    assert builders == ["errors.py"]


def test_sweep_grid_suggests_the_parameter_meant(tmp_path, capsys):
    # Before: "unknown parameter 'etaa'" with no word of eta, as --set says.
    assert main(["sweep", "--grid", "etaa=1,2", "--out", str(tmp_path / "s")]) == 2
    assert one_error(capsys) == ("apf-mj: error: --grid 'etaa=1,2': unknown parameter 'etaa'; "
                                 "did you mean 'eta'?")
