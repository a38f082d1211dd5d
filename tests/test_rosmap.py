import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from apf_mj.errors import InputError, ParameterError
from apf_mj.model.resources import default_robot
from apf_mj.model.rosmap import MapImportParams, convert, read_map, read_pgm
from apf_mj.model.world import load_scenario

FREE, WALL, UNKNOWN = 254, 0, 205
RES = 0.1


def _room(rows: int = 30, cols: int = 40) -> np.ndarray:
    """A 4 x 3 m room, walls one cell thick, cut in two by a wall with a 1 m door.

    Row 0 is the top of the image (the map's upper edge).
    """
    image = np.full((rows, cols), FREE, dtype=np.uint8)
    image[[0, -1], :] = WALL
    image[:, [0, -1]] = WALL
    image[:, 20] = WALL
    image[10:20, 20] = FREE  # the door: map y from 1.0 to 2.0 m
    return image


def _closed() -> np.ndarray:
    image = _room()
    image[10:20, 20] = WALL
    return image


def _pgm(path: Path, image: np.ndarray, binary: bool = True) -> Path:
    rows, cols = image.shape
    if binary:
        path.write_bytes(f"P5\n# made by a test\n{cols} {rows}\n255\n".encode()
                         + image.tobytes())
    else:
        body = "\n".join(" ".join(str(v) for v in row) for row in image)
        path.write_text(f"P2\n{cols} {rows}\n# a comment\n255\n{body}\n")
    return path


def _yaml(path: Path, image: str, **changes) -> Path:
    keys = {"image": image, "resolution": RES, "origin": "[0.0, 0.0, 0.0]", "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196}
    keys.update(changes)
    path.write_text("".join(f"{k}: {v}\n" for k, v in keys.items() if v is not None))
    return path


def _map(tmp_path: Path, image: np.ndarray | None = None, **changes) -> Path:
    _pgm(tmp_path / "map.pgm", _room() if image is None else image)
    return _yaml(tmp_path / "map.yaml", "map.pgm", **changes)


START, GOAL = (1.0, 1.5, 0.0), (3.0, 1.5)


def _covered(path: Path, shape: tuple[int, int], origin=(0.0, 0.0)) -> np.ndarray:
    """Which map cells (nx, ny) have their centre inside a box of the written world."""
    model = mujoco.MjModel.from_xml_path(str(path))
    covered = np.zeros(shape, dtype=bool)
    ii, jj = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    centres = np.stack([(ii + 0.5) * RES + origin[0], (jj + 0.5) * RES + origin[1]], axis=-1)
    for g in range(model.ngeom):
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        lo = model.geom_pos[g][:2] - model.geom_size[g][:2]
        hi = model.geom_pos[g][:2] + model.geom_size[g][:2]
        covered |= np.all((centres > lo) & (centres < hi), axis=-1)
    return covered


def test_walls_are_the_occupied_cells_merged_into_few_boxes(tmp_path):
    source = _map(tmp_path)
    result = convert(source, tmp_path / "room.xml", START, GOAL)
    expected = _room()[::-1].T == WALL
    assert np.array_equal(_covered(tmp_path / "room.xml", expected.shape), expected)
    assert result.boxes <= 8  # 4 outer walls and the two halves of the inner wall, or so
    assert result.length == pytest.approx(2.0, abs=0.3)


def test_p2_p5_and_png_read_the_same(tmp_path):
    image = _room()
    binary = read_pgm(_pgm(tmp_path / "a.pgm", image))
    text = read_pgm(_pgm(tmp_path / "b.pgm", image, binary=False))
    from PIL import Image

    Image.fromarray(image).save(tmp_path / "c.png")
    _yaml(tmp_path / "c.yaml", "c.png")
    _yaml(tmp_path / "a.yaml", "a.pgm")
    assert np.array_equal(binary, image) and np.array_equal(text, image)
    assert np.array_equal(read_map(tmp_path / "a.yaml").cells, read_map(tmp_path / "c.yaml").cells)


def test_sixteen_bit_pgm_is_scaled(tmp_path):
    image = (_room().astype(">u2") * 257)
    path = tmp_path / "w.pgm"
    path.write_bytes(b"P5 40 30 65535\n" + image.tobytes())
    assert np.array_equal(read_pgm(path), _room())


def test_thresholds_negate_and_unknown(tmp_path):
    image = _room()
    image[5, 5] = UNKNOWN
    cells = read_map(_map(tmp_path, image)).cells
    assert cells[5, 30 - 1 - 5] == -1 and cells[0, 0] == 1 and cells[5, 5] == 0
    flipped = read_map(_map(tmp_path, 255 - image, negate=1)).cells
    assert np.array_equal(flipped, cells)


def test_origin_moves_the_map_and_yaw_turns_it(tmp_path):
    source = _map(tmp_path, origin="[-2.0, 5.0, 0.0]")
    convert(source, tmp_path / "moved.xml", (-1.0, 6.5, 0.0), (1.0, 6.5))
    expected = _room()[::-1].T == WALL
    assert np.array_equal(_covered(tmp_path / "moved.xml", expected.shape, (-2.0, 5.0)), expected)
    turned = _map(tmp_path, origin=f"[0.0, 0.0, {math.pi / 2}]")
    # Turned a quarter left, the map's x axis is the world's y axis.
    convert(turned, tmp_path / "turned.xml", (-1.5, 1.0, 0.0), (-1.5, 3.0))
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "turned.xml"))
    xy = model.geom_pos[1:, :2]
    assert xy[:, 0].max() <= 0.0 + 1e-6 and xy[:, 1].min() >= 0.0 - 1e-6


def test_unknown_cells_block_unless_free(tmp_path):
    image = _room()
    image[10:20, 20] = UNKNOWN  # the door is unknown
    source = _map(tmp_path, image)
    with pytest.raises(InputError, match="no free path"):
        convert(source, tmp_path / "shut.xml", START, GOAL)
    assert not (tmp_path / "shut.xml").exists()
    convert(source, tmp_path / "open.xml", START, GOAL, MapImportParams(unknown="free"))
    assert (tmp_path / "open.xml").is_file()


def test_inflation_grows_walls_and_can_close_a_door(tmp_path):
    source = _map(tmp_path)
    convert(source, tmp_path / "grown.xml", START, GOAL, MapImportParams(inflate=0.2))
    grown = _covered(tmp_path / "grown.xml", (40, 30))
    assert grown.sum() > (_room() == WALL).sum() + 100
    with pytest.raises(InputError, match="no free path"):
        convert(source, tmp_path / "closed.xml", START, GOAL, MapImportParams(inflate=0.35))


def test_height_sets_the_boxes_height(tmp_path):
    convert(_map(tmp_path), tmp_path / "tall.xml", START, GOAL, MapImportParams(height=1.2))
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "tall.xml"))
    boxes = model.geom_type == mujoco.mjtGeom.mjGEOM_BOX
    assert np.allclose(model.geom_size[boxes, 2], 0.6)


@pytest.mark.parametrize("make, start, goal, message", [
    (lambda d: _yaml(d / "map.yaml", "missing.pgm"), START, GOAL, "image .*missing.pgm: no such"),
    (lambda d: (d / "map.yaml").write_text("image: [unclosed\n") and d / "map.yaml",
     START, GOAL, "map .*map.yaml: not valid YAML"),
    (lambda d: _map(d, resolution=None), START, GOAL, "missing key resolution"),
    (lambda d: _map(d, negate=2), START, GOAL, "negate must be 0 or 1"),
    (lambda d: _map(d, mode="fancy"), START, GOAL, "mode must be one of"),
    (lambda d: _map(d, free_thresh=0.9), START, GOAL, "thresholds"),
    (lambda d: _yaml(d / "map.yaml", "junk.pgm") and (d / "junk.pgm").write_bytes(b"P5 4")
     and d / "map.yaml", START, GOAL, "junk.pgm: the PGM header"),
    (lambda d: _yaml(d / "map.yaml", "junk.png") and (d / "junk.png").write_bytes(b"nope")
     and d / "map.yaml", START, GOAL, "junk.png: not a PGM"),
    (_map, (2.05, 0.5, 0.0), GOAL, r"start \(2.05, 0.5\) is in a wall \(an occupied"),
    (_map, START, (9.0, 1.5), r"goal \(9, 1.5\) is off the map"),
    (_map, (0.15, 1.5, 0.0), GOAL, r"start \(0.15, 1.5\) is .* from a wall"),
    (lambda d: _map(d, image=_closed()), START, GOAL, "no free path"),
])
def test_bad_input_is_refused_and_nothing_is_written(tmp_path, make, start, goal, message):
    source = make(tmp_path)
    target = tmp_path / "out.xml"
    with pytest.raises(InputError, match=message):
        convert(source, target, start, goal)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("out")) == []


@pytest.mark.parametrize("changes, message", [
    # Before: resolution 1e9 wrote a world 40 km across, whose walls no run would load.
    ({"resolution": "1e9"}, r"reaches beyond 10000 m of the origin \(40 x 30 cells of 1e\+09 m"),
    # Before: a RuntimeWarning from NumPy, then an off-the-map message at 1e+300.
    ({"origin": "[1.0e300, 0, 0]"}, "reaches beyond 10000 m of the origin"),
    # Before: "must be a number, got nan", as if nan were no number.
    ({"occupied_thresh": ".nan"}, "occupied_thresh must be a finite number, got nan"),
])
def test_a_map_out_of_any_world_s_reach_is_refused(tmp_path, changes, message):
    with pytest.raises(InputError, match=message):
        convert(_map(tmp_path, **changes), tmp_path / "out.xml", START, GOAL)
    assert not (tmp_path / "out.xml").exists()


def test_numbers_that_yaml_1_1_reads_as_text_are_taken_as_numbers(tmp_path):
    # YAML 1.1 reads 1e-1 (no point before the exponent) as text; map_server reads 0.1.
    # Before: "resolution must be a number, got '1e-1'".
    plain = read_map(_map(tmp_path))
    spelt = read_map(_map(tmp_path, resolution="1e-1", origin="[0, 0, 0e0]"))
    assert spelt.resolution == plain.resolution == pytest.approx(0.1)
    assert spelt.origin == plain.origin == (0.0, 0.0, 0.0)


def test_parameters_are_checked_up_front():
    with pytest.raises(ParameterError, match="unknown cells must be 'wall' or 'free'"):
        MapImportParams(unknown="maybe")
    with pytest.raises(ParameterError, match="inflation"):
        MapImportParams(inflate=-0.1)
    with pytest.raises(ParameterError, match="height"):
        MapImportParams(height=0.0)


def test_an_existing_world_is_kept_unless_overwriting(tmp_path):
    target = tmp_path / "room.xml"
    target.write_text("keep me")
    with pytest.raises(InputError, match="exists"):
        convert(_map(tmp_path), target, START, GOAL)
    assert target.read_text() == "keep me"
    convert(_map(tmp_path), target, START, GOAL, overwrite=True)
    assert target.read_text().startswith("<mujoco")


def test_an_imported_map_loads_with_the_robot(tmp_path):
    convert(_map(tmp_path), tmp_path / "room.xml", START, GOAL)
    scenario = load_scenario(tmp_path / "room.xml", default_robot())
    assert scenario.start.x == pytest.approx(1.0) and scenario.goal == pytest.approx(GOAL)
    assert len(scenario.obstacles) >= 5


def test_the_command_converts_a_map_and_refuses_a_bad_one(tmp_path, capsys):
    from apf_mj.cli import main

    source = _map(tmp_path)
    out = tmp_path / "room.xml"
    assert main(["world", "import-map", str(source), "-o", str(out), "--start", "1,1.5,0",
                 "--goal", "3,1.5", "--inflate", "0.05", "--unknown", "free"]) == 0
    assert "wall boxes" in capsys.readouterr().out and out.is_file()
    assert main(["world", "import-map", str(source), "-o", str(tmp_path / "bad.xml"),
                 "--start", "2.05,0.5,0", "--goal", "3,1.5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "start (2.05, 0.5) is in a wall" in err[0]
    assert not (tmp_path / "bad.xml").exists()
    assert main(["world", "import-map", str(source), "-o", str(tmp_path / "bad.xml"),
                 "--start", "1,1.5,0", "--goal", "3,1.5", "--height", "20"]) == 2
    assert capsys.readouterr().err.startswith("apf-mj: error: --height: ")


def test_cells_are_covered_exactly_by_few_rectangles():
    from apf_mj.model.rectangles import merge_cells

    rng = np.random.default_rng(0)
    for _ in range(50):
        grid = rng.random(tuple(rng.integers(1, 25, 2))) < rng.random()
        count = np.zeros(grid.shape, dtype=int)
        for i0, j0, i1, j1 in merge_cells(grid):
            count[i0:i1, j0:j1] += 1
        assert np.array_equal(count, grid.astype(int))
    walls = np.zeros((60, 40), dtype=bool)
    walls[[0, -1], :] = walls[:, [0, -1]] = True
    walls[30, :] = True
    assert len(merge_cells(walls)) <= 7


def _png_header(path: Path, width: int, height: int) -> Path:
    """A PNG that declares ``width`` x ``height`` pixels and holds none."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IEND", b""))
    return path


@pytest.mark.parametrize("size", [(100_000, 100_000), (10_500, 10_000)])
def test_an_image_that_declares_too_many_pixels_is_refused_before_decoding(tmp_path, size):
    # 100 000 x 100 000 gave a DecompressionBombError traceback; below Pillow's own bound,
    # the pixels were decoded before anything was checked.
    _png_header(tmp_path / "map.png", *size)
    with pytest.raises(InputError, match="pixels"):
        read_map(_yaml(tmp_path / "map.yaml", "map.png"))


def test_a_map_file_with_yaml_aliases_is_refused(tmp_path):
    # A few nested aliases expand to gigabytes: 40 s into a MemoryError, or without bound.
    _pgm(tmp_path / "map.pgm", _room())
    bomb = "".join(f'{chr(98 + k)}: &{chr(98 + k)} [{", ".join([f"*{chr(97 + k)}"] * 9)}]\n'
                   for k in range(9))
    (tmp_path / "map.yaml").write_text(
        'a: &a ["x"]\n' + bomb + "image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with pytest.raises(InputError, match="aliases"):
        read_map(tmp_path / "map.yaml")
