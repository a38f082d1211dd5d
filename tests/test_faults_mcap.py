"""Torn and damaged recordings: how many messages survive each fault, and no traceback.

A matrix of faults on one short recording: truncations at many offsets, a flipped byte in every
part of every record kind, blocks of random bytes. The target: a flipped byte costs at most the
chunk it is in, a cut costs at most the chunk it cuts, and ``info`` never calls a damaged file
complete.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from apf_mj.cli import main
from apf_mj.record.reader import read_info, salvage

CHUNK = 0x06


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A 5 s run, several chunks: its bytes, records, and the messages of each chunk."""
    folder = tmp_path_factory.mktemp("faults")
    path = folder / "run.mcap"
    assert main(["run", "--world", "gnron", "--time-limit", "5", "--out", str(path),
                 "--json"]) == 1
    data = path.read_bytes()
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    with path.open("rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    counts = [sum(isinstance(r, Message) for r in breakup_chunk(c)) for c in chunks]
    spans = [(i.chunk_start_offset, i.chunk_start_offset + i.chunk_length)
             for i in summary.chunk_indexes]
    assert len(spans) == len(counts) >= 5
    return data, _records(data), spans, counts, summary.statistics.message_count


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, length) of every top-level record of an intact file."""
    records, pos = [], 8
    while pos < len(data) - 8:
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        records.append((pos, op, length))
        pos += 9 + length
    return records


def _survivors(tmp_path, data: bytes, name: str = "bad.mcap"):
    path = tmp_path / name
    path.write_bytes(data)
    return path, salvage(path)


def test_an_intact_file_is_complete_and_whole(recording, tmp_path):
    data, _, _, _, total = recording
    path, found = _survivors(tmp_path, data)
    assert found.complete and not found.damaged and found.chunks_dropped == 0
    assert len(found.messages) == total
    assert read_info(path).complete


def test_truncation_at_many_offsets_keeps_every_chunk_before_the_cut(recording, tmp_path):
    data, _, spans, counts, _ = recording
    cuts = sorted({*range(8, 80), *range(8, len(data), 2999), len(data) - 1, len(data) - 8,
                   len(data) - 37, 30, *(end for _, end in spans), *(s + 1 for s, _ in spans)})
    for cut in cuts:
        _, found = _survivors(tmp_path, data[:cut])
        kept = sum(n for (_, end), n in zip(spans, counts, strict=True) if end <= cut)
        assert not found.complete, cut
        assert len(found.messages) == kept, cut


@pytest.mark.parametrize("cut", [30, 1000, -1])
def test_torn_files_give_a_summary_not_a_traceback(recording, tmp_path, capsys, cut):
    data = recording[0]
    path = tmp_path / "torn.mcap"
    path.write_bytes(data[:cut])
    assert main(["info", str(path)]) == 0
    captured = capsys.readouterr()
    assert "TORN" in captured.out and captured.err == ""
    fixed = tmp_path / "fixed.mcap"
    if salvage(path).messages:
        assert main(["recover", str(path), str(fixed)]) == 0
        assert "was torn" in capsys.readouterr().out
    else:  # cut before the first chunk's end: nothing to salvage, and no file written
        assert main(["recover", str(path), str(fixed)]) == 2
        assert "nothing to salvage" in capsys.readouterr().err and not fixed.exists()


def test_a_file_cut_inside_its_magic_is_not_mcap(recording, tmp_path, capsys):
    path = tmp_path / "stub.mcap"
    path.write_bytes(recording[0][:5])
    assert main(["info", str(path)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err


def _places(op: int, length: int) -> list[tuple[str, int]]:
    """Where in a record to flip a byte: its opcode, its length, its first and middle bytes."""
    places = [("opcode", 0), ("length", 1), ("length high byte", 8)]
    if length:
        places += [("first content byte", 9), ("middle", 9 + length // 2),
                   ("last byte", 9 + length - 1)]
    return places


def test_one_flipped_byte_costs_at_most_its_chunk(recording, tmp_path):
    data, records, spans, counts, total = recording
    kinds = {op for _, op, _ in records}
    assert {0x01, 0x03, 0x04, 0x06, 0x07, 0x08, 0x0B, 0x0C, 0x0D, 0x0F, 0x02} <= kinds
    tried: dict[int, int] = {}
    for pos, op, length in records:
        tried[op] = tried.get(op, 0) + 1
        if tried[op] > 2 and op != CHUNK:
            continue
        own = counts[[s for s, _ in spans].index(pos)] if op == CHUNK else 0
        for where, offset in _places(op, length):
            bad = bytearray(data)
            bad[pos + offset] ^= 0x5A
            _, found = _survivors(tmp_path, bytes(bad))
            label = f"record {op:#04x} at {pos}, {where}"
            assert not found.complete, label
            assert len(found.messages) >= total - own, label
            if op == CHUNK and where == "middle":
                assert len(found.messages) == total - own, label
                assert found.chunks_dropped == 1 and found.messages_dropped == own, label


def test_a_flipped_closing_magic_or_footer_loses_nothing(recording, tmp_path):
    data, _, _, _, total = recording
    for offset in (len(data) - 1, len(data) - 20, len(data) - 37):
        bad = bytearray(data)
        bad[offset] ^= 0xFF
        _, found = _survivors(tmp_path, bytes(bad))
        assert not found.complete and len(found.messages) == total


def test_a_corrupted_header_loses_nothing(recording, tmp_path):
    data, records, _, _, total = recording
    pos, op, length = records[0]
    assert op == 0x01
    bad = bytearray(data)
    bad[pos + 1:pos + 9 + length] = b"\xff" * (8 + length)
    _, found = _survivors(tmp_path, bytes(bad))
    assert len(found.messages) == total and found.damaged


def test_a_corrupt_zstd_frame_drops_its_chunk_only(recording, tmp_path, capsys):
    data, _, spans, counts, total = recording
    start = spans[1][0]
    frame = data.index(b"\x28\xb5\x2f\xfd", start)  # the zstd frame's magic
    bad = bytearray(data)
    bad[frame:frame + 4] = b"\x00\x00\x00\x00"
    path = tmp_path / "zstd.mcap"
    path.write_bytes(bytes(bad))
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["complete"] is False and info["damaged"] is True
    assert info["chunks_dropped"] == 1 and info["messages_dropped"] == counts[1]
    assert sum(t["count"] for t in info["topics"]) == total - counts[1]
    assert main(["info", str(path)]) == 0
    assert "DAMAGED" in capsys.readouterr().out


def test_recover_skips_a_bad_chunk_and_resynchronises(recording, tmp_path, capsys):
    data, _, spans, counts, total = recording
    bad = bytearray(data)
    for chunk in (0, 3):  # the first chunk holds the schemas and channels
        start, end = spans[chunk]
        bad[(start + end) // 2] ^= 0x01
    source, fixed = tmp_path / "bad.mcap", tmp_path / "fixed.mcap"
    source.write_bytes(bytes(bad))
    assert main(["recover", str(source), str(fixed)]) == 0
    out = capsys.readouterr().out
    lost = counts[0] + counts[3]
    assert f"dropped 2 chunks and {lost} messages" in out
    with fixed.open("rb") as f:
        reader = make_reader(f)
        kept = sum(1 for _ in reader.iter_messages())
        topics = {c.topic for c in reader.get_summary().channels.values()}
    assert kept == total - lost
    assert "/scan" in topics  # the channels came back from the summary
    assert read_info(fixed).complete


def test_a_torn_file_with_a_bad_chunk_keeps_the_chunks_after_it(recording, tmp_path):
    data, _, spans, counts, _ = recording
    cut = spans[-2][1]
    bad = bytearray(data[:cut])
    start, end = spans[2]
    bad[(start + end) // 2] ^= 0x01
    _, found = _survivors(tmp_path, bytes(bad))
    assert len(found.messages) == sum(counts[:-1]) - counts[2]
    assert found.chunks_dropped == 1 and found.messages_dropped == counts[2]


def test_channels_defined_in_a_lost_chunk_come_back_from_their_copies(recording, tmp_path,
                                                                      capsys):
    # Torn, so no summary: the chunk that defined the channels took their messages along
    # (3 of 3,466 kept). The writer's copies of the definitions, outside the chunks, give
    # them back.
    data, _, spans, counts, _ = recording
    bad = bytearray(data[:spans[-2][1]])
    start, end = spans[1]
    bad[(start + end) // 2] ^= 0x01
    source, fixed = tmp_path / "bad.mcap", tmp_path / "fixed.mcap"
    source.write_bytes(bytes(bad))
    found = salvage(source)
    assert found.orphans == 0 and found.messages_dropped == counts[1]
    assert len(found.messages) == sum(counts[:-1]) - counts[1]
    assert main(["recover", str(source), str(fixed)]) == 0
    assert f"dropped 1 chunk and {counts[1]} messages" in capsys.readouterr().out
    with fixed.open("rb") as f:
        reader = make_reader(f)
        kept = sum(1 for _ in reader.iter_messages())
        topics = {c.topic for c in reader.get_summary().channels.values()}
        names = {m.name for m in reader.iter_metadata()}
    assert kept == len(found.messages) and "/scan" in topics
    assert "scenario" in names and "apf_mj.definitions" not in names  # real channels now


def test_messages_whose_channels_are_lost_are_counted_and_said(recording, tmp_path, capsys):
    # A file without the copies (an older writer's): the text said only that a chunk was lost.
    data, _, spans, counts, _ = recording
    bad = bytearray(data[:spans[-2][1]].replace(b"apf_mj.definitions", b"apf_mj.definitionX"))
    start, end = spans[1]
    bad[(start + end) // 2] ^= 0x01
    source = tmp_path / "bad.mcap"
    source.write_bytes(bytes(bad))
    found = salvage(source)
    kept = len(found.messages)
    assert found.messages_dropped == sum(counts[:-1]) - kept
    assert found.orphans == found.messages_dropped - counts[1] > 0
    said = f"{found.orphans} messages of intact chunks dropped: their channels were defined " \
           "only in a lost chunk"
    assert main(["recover", str(source), str(tmp_path / "fixed.mcap")]) == 0
    assert said in capsys.readouterr().out
    assert main(["info", str(source)]) == 0
    assert said in capsys.readouterr().out
    assert main(["info", str(source), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["messages_without_channel"] == found.orphans


@pytest.mark.parametrize("seed", range(6))
def test_random_blocks_cost_only_the_chunks_they_touch(recording, tmp_path, seed):
    data, _, spans, counts, total = recording
    rng = np.random.default_rng(seed)
    at = int(rng.integers(8, len(data) - 64))
    bad = bytearray(data)
    bad[at:at + 64] = rng.bytes(64)
    _, found = _survivors(tmp_path, bytes(bad))
    touched = sum(n for (s, e), n in zip(spans, counts, strict=True) if s < at + 64 and at < e)
    assert len(found.messages) >= total - touched


def test_random_bytes_after_the_magic_are_no_crash(tmp_path, capsys):
    rng = np.random.default_rng(0)
    path = tmp_path / "noise.mcap"
    path.write_bytes(b"\x89MCAP0\r\n" + rng.bytes(50_000))
    assert main(["info", str(path)]) == 0
    assert "Traceback" not in capsys.readouterr().err
    # Noise holds no message: nothing to salvage, said in one line, and no file written.
    assert main(["recover", str(path), str(tmp_path / "out.mcap")]) == 2
    assert "nothing to salvage" in capsys.readouterr().err
    assert not (tmp_path / "out.mcap").exists()


@pytest.mark.parametrize("how", ["a chunk twice", "two copies joined"])
def test_recover_keeps_each_message_once(recording, tmp_path, how):
    # A chunk seen twice wrote its messages twice: 4 089 or 7 564 of 3 782.
    data, _, spans, counts, total = recording
    if how == "a chunk twice":
        start, end = spans[1]
        doubled = data[:end] + data[start:end] + data[end:]
    else:
        doubled = data + data
    source, fixed = tmp_path / "twice.mcap", tmp_path / "fixed.mcap"
    source.write_bytes(doubled)
    assert main(["recover", str(source), str(fixed)]) == 0
    with fixed.open("rb") as f:
        messages = [(c.topic, m.sequence, m.log_time)
                    for _, c, m in make_reader(f).iter_messages()]
    assert len(messages) == total == len(set(messages))


def test_info_reads_a_huge_file_in_bounded_memory(recording, tmp_path):
    # 200 KB of MCAP and then zeros, 3 GB in all: it took 3.1 GB (a MemoryError under 2.5 GB).
    import resource
    import subprocess
    import sys

    data, _, _, counts, total = recording
    path = tmp_path / "huge.mcap"
    path.write_bytes(data)
    with path.open("r+b") as f:
        f.truncate(1 << 30)  # sparse: no disk taken; whole, it would not fit under the cap

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (600 << 20, 600 << 20))

    done = subprocess.run([sys.executable, "-m", "apf_mj", "info", str(path), "--json"],
                          preexec_fn=cap, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    info = json.loads(done.stdout)
    assert not info["complete"] and sum(t["count"] for t in info["topics"]) == total
