"""Hostile input, round sixteen: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import pytest
from conftest import one_error

from apf_mj.cli import main
from apf_mj.cli.main import build_parser

QUICK = ["--time-limit", "0.2", "--no-record"]


@pytest.mark.parametrize(("args", "said"), [
    (["run", "--world", "empty", *QUICK, "--profile", "barn", "--profile", "none"],
     "--profile: given twice, as barn and none"),
    (["run", "--world", "empty", "--no-record", "--time-limit", "2", "--time-limit", "1"],
     "--time-limit: given twice, as 2 and 1"),
    (["run", "--world", "empty", *QUICK, "--start", "0,0,0", "--start", "-1,0,0"],
     "--start: given twice, as 0,0,0 and -1,0,0"),
    (["run", "--world", "empty", "--world", "clutter", *QUICK],
     "--world: given twice, as"),
    (["bench", "--suite", "empty", "--methods", "classic", "--methods", "classic,escape",
      "--out", "OUT"], "--methods: given twice, as classic and classic,escape"),
    (["world", "swap", "-o", "OUT", "--out", "OTHER"], "--out: given twice, as"),
])
def test_an_option_of_one_value_given_twice_is_refused(tmp_path, capsys, args, said):
    # Before: argparse kept the last: --profile barn --profile none ran with no profile, and
    # --time-limit 2 --time-limit 1 for 1 s, without a word.
    args = [str(tmp_path / a) if a in ("OUT", "OTHER") else a for a in args]
    assert main(args) == 2
    line = one_error(capsys)
    assert line.startswith(f"apf-mj: error: {said}") and line.endswith("; give it once"), line
    assert list(tmp_path.iterdir()) == []


def test_an_option_of_a_value_with_parts_given_twice_is_said_without_them(capsys):
    assert main(["bench", "--worlds", "1-2", "--worlds", "3"]) == 2
    assert one_error(capsys) == "apf-mj: error: --worlds: given twice; give it once"


def test_an_option_given_twice_with_one_value_is_taken(capsys):
    assert main(["run", "--world", "empty", *QUICK, "--profile", "barn", "--profile",
                 "barn"]) == 1
    assert "timeout: empty" in capsys.readouterr().out


def test_help_says_an_option_is_given_once(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--help"])
    assert "given twice with two values, it is refused" in " ".join(
        capsys.readouterr().out.split())
