"""Hostile input, round nine: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import pytest
from conftest import one_error

from apf_mj.cli import main

QUICK = ["--time-limit", "0.2", "--no-record"]


@pytest.mark.parametrize("tail", [b"", b"\x00" * 7, b"\xff" * 300])
def test_recover_of_a_file_with_nothing_to_salvage_fails_and_writes_nothing(tmp_path, capsys,
                                                                          tail):
    # Before: "0 messages on 0 topics (... was torn; salvaged 0 complete chunks)", exit 0,
    # and an empty recording written as if something had been saved.
    source, target = tmp_path / "torn.mcap", tmp_path / "fixed.mcap"
    source.write_bytes(b"\x89MCAP0\r\n" + tail)
    assert main(["recover", str(source), str(target)]) == 2
    line = one_error(capsys)
    assert line.startswith(f"apf-mj: error: recording {source}: nothing to salvage: ")
    assert line.endswith("no complete chunk holds a message, so nothing was written")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["torn.mcap"]
