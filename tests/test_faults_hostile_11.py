"""Hostile input, round eleven: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import one_error

from apf_mj.cli import main

MAP = ("image: {image}\nresolution: {resolution}\norigin: [0, 0, 0]\nnegate: 0\n"
       "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def _map(folder: Path, text: str = MAP, image: str = "m.pgm", resolution: str = "0.1") -> Path:
    """A map of 30 x 30 free cells (``m.pgm``) and its YAML, ``text`` filled in."""
    (folder / "m.pgm").write_bytes(b"P5\n30 30\n255\n" + bytes([254]) * 900)
    source = folder / "map.yaml"
    source.write_text(text.format(image=image, resolution=resolution))
    return source


def _import(source: Path, out: Path, start: str = "1.5,1.5,0", goal: str = "2,2") -> int:
    return main(["world", "import-map", str(source), "-o", str(out), "--start", start,
                 "--goal", goal])


@pytest.mark.parametrize(("text", "said"), [
    # Before: the second value silently won (map_server's reader may take the first).
    (MAP + "resolution: 0.05\n", "key resolution is given twice (lines 2 and 7); keep one"),
    # Before: ValueError (embedded null byte), a traceback.
    (MAP.replace("{image}", '"m\\0.pgm"'), "image must be a file name, got 'm\\x00.pgm'"),
])
def test_a_map_yaml_with_a_key_twice_or_a_nul_in_its_image_is_refused(tmp_path, capsys, text,
                                                                      said):
    source = _map(tmp_path, text)
    assert _import(source, tmp_path / "w.xml") == 2
    assert one_error(capsys) == f"apf-mj: error: map {source}: {said}"
    assert not (tmp_path / "w.xml").exists()


def test_a_start_far_off_a_map_of_tiny_cells_is_off_the_map_without_a_warning(tmp_path,
                                                                               capsys):
    # Before: a RuntimeWarning (invalid value encountered in cast) above the error line.
    source = _map(tmp_path, resolution="1e-300")
    assert _import(source, tmp_path / "w.xml") == 2
    assert one_error(capsys).startswith(f"apf-mj: error: map {source}: start (1.5, 1.5) is "
                                        "off the map")


def test_a_map_with_a_byte_order_mark_and_one_of_each_key_still_imports(tmp_path, capsys):
    source = _map(tmp_path)
    source.write_bytes(b"\xef\xbb\xbf" + source.read_bytes())
    assert _import(source, tmp_path / "w.xml") == 0
    assert (tmp_path / "w.xml").is_file()
