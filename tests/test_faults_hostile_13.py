"""Hostile input, round thirteen: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import one_error

from apf_mj.cli import main

_MAP = ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: {negate}\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def _import_map(tmp_path: Path, pixels: str, negate: int = 0) -> list[str]:
    """``world import-map`` of a 3 x 3 text PGM whose first pixel is ``pixels``."""
    (tmp_path / "m.pgm").write_text(f"P2\n3 3\n255\n{pixels} " + "254 " * 8 + "\n")
    (tmp_path / "m.yaml").write_text(_MAP.format(negate=negate))
    return ["world", "import-map", str(tmp_path / "m.yaml"), "-o", str(tmp_path / "w.xml"),
            "--start", "0.15,0.15,0", "--goal", "0.25,0.25", "--clearance", "0.01"]


@pytest.mark.parametrize("pixel", ["-1", "1.5", "nan", "inf", "-inf"])
@pytest.mark.parametrize("negate", [0, 1])
def test_a_text_pgm_pixel_that_is_no_whole_number_in_range_is_refused(tmp_path, capsys,
                                                                      pixel, negate):
    # Before: -1, 1.5 and nan were taken (nan as an unknown cell, -1 negated as more than
    # white), so a corrupt map became a world without a word.
    assert main(_import_map(tmp_path, pixel, negate)) == 2
    line = one_error(capsys)
    assert f"image {tmp_path / 'm.pgm'}: the PGM has a pixel that is not a whole number" in line \
        or (pixel == "inf" and "above its maximum" in line), line
    assert not (tmp_path / "w.xml").exists()


def test_a_text_pgm_of_whole_pixels_still_imports(tmp_path, capsys):
    assert main(_import_map(tmp_path, "0")) == 0
    assert (tmp_path / "w.xml").is_file()
