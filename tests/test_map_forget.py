"""What escape's map forgets among movers: the small blobs of cells (no MuJoCo)."""

import numpy as np

from apf_mj.nav.map_forget import small_blobs


def _grid():
    occupied = np.zeros((40, 40), dtype=bool)
    occupied[5, 2:30] = True  # a wall
    occupied[6:9, 29] = True  # its corner: the same blob
    occupied[20:23, 20:23] = True  # where a person stood, 3 x 3
    occupied[30:32, 5] = True  # a post, 2 x 1
    occupied[12:19, 10] = True  # 7 long: too long for a person
    occupied[9, 30] = True  # diagonal to the corner: joins the wall
    return occupied


def test_only_the_blobs_a_person_fits_are_found():
    cells = small_blobs(_grid(), 6)
    found = {tuple(c) for c in cells.tolist()}
    assert found == {(i, j) for i in range(20, 23) for j in range(20, 23)} | {(30, 5), (31, 5)}
    assert len(found) == len(cells)  # each once


def test_a_wider_limit_takes_the_longer_blob_and_never_the_wall():
    found = {tuple(c) for c in small_blobs(_grid(), 7).tolist()}
    assert {(i, 10) for i in range(12, 19)} <= found
    assert (5, 2) not in found and (9, 30) not in found


def test_nothing_occupied_or_no_size_finds_nothing():
    assert small_blobs(np.zeros((5, 5), dtype=bool), 6).shape == (0, 2)
    assert small_blobs(_grid(), 0).shape == (0, 2)


def _blobs_oracle(occupied, most):
    """Each 8-connected blob at most ``most`` cells wide, as sets of cells, by flood fill."""
    left = {tuple(c) for c in np.argwhere(occupied).tolist()}
    kept = []
    while left:
        blob, frontier = set(), [left.pop()]
        while frontier:
            i, j = frontier.pop()
            blob.add((i, j))
            near = {(i + a, j + b) for a in (-1, 0, 1) for b in (-1, 0, 1)} & left
            left -= near
            frontier.extend(near)
        rows, cols = zip(*blob, strict=True)
        if max(rows) - min(rows) < most and max(cols) - min(cols) < most:
            kept.append(blob)
    return kept


def test_the_blobs_are_a_flood_fills_on_random_maps():
    rng = np.random.default_rng(5)
    for case in range(200):
        occupied = rng.random(tuple(rng.integers(1, 30, 2))) < rng.uniform(0.02, 0.5)
        most = int(rng.integers(1, 8))
        cells = small_blobs(occupied, most)
        want = _blobs_oracle(occupied, most)
        assert {tuple(c) for c in cells.tolist()} == set().union(*want), case
        assert len(cells) == sum(len(b) for b in want), case  # each cell once
