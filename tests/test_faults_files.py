"""Output files: never an input, never a special file, never silently replaced, one writer.

Special files are a FIFO made in a temporary folder; no test writes to a system device.
"""

from __future__ import annotations

import errno
import json
import multiprocessing
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from apf_mj.cli import main
from apf_mj.model.resources import builtin_worlds
from apf_mj.outputs import (
    OutputBusy,
    OutputExists,
    OutputFile,
    SameAsInput,
    WriteFailed,
    write_reason,
    write_whole,
)
from apf_mj.record import background
from apf_mj.record.reader import read_info, salvage

SDF = """<?xml version="1.0"?>
<sdf version="1.6"><world name="w">
  <model name="crate"><static>1</static><pose>2 0 0.5 0 0 0</pose>
    <link name="l"><collision name="c"><geometry><box><size>1 1 1</size></box></geometry>
    </collision></link></model>
</world></sdf>
"""
RUN = ["run", "--world", "empty", "--time-limit", "0.5"]


@pytest.fixture
def world(tmp_path):
    path = tmp_path / "w.xml"
    shutil.copy(builtin_worlds()["empty"], path)
    return path


def test_run_never_records_over_its_world(world, capsys):
    before = world.read_bytes()
    for force in ([], ["--force"]):
        assert main(["run", "--world", str(world), "--time-limit", "0.5", "--out", str(world),
                     *force]) == 2
        # A world is named .xml, which a recording may not be (test_faults_hostile_15).
        assert "named as a world (.xml), but it is an MCAP recording" in capsys.readouterr().err
    assert world.read_bytes() == before


def test_run_refuses_an_existing_recording_unless_forced(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    out.write_bytes(b"keep me")
    assert main([*RUN, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "exists; not overwritten" in err and "--force replaces it" in err
    assert out.read_bytes() == b"keep me"
    for flag in ("--force", "--overwrite"):
        assert main([*RUN, "--out", str(out), flag]) == 1
        assert read_info(out).complete
    assert not (tmp_path / "run.mcap.partial").exists()


def test_import_sdf_never_overwrites_its_source(tmp_path, capsys):
    sdf = tmp_path / "w.world"
    sdf.write_text(SDF)
    link = tmp_path / "link.world"
    os.link(sdf, link)  # the same file under another name
    for target in (sdf, link):
        assert main(["world", "import-sdf", str(sdf), "-o", str(target), "--force"]) == 2
        assert "is also an input" in capsys.readouterr().err
    assert sdf.read_text() == SDF


def test_world_writers_refuse_an_existing_file_unless_forced(tmp_path, capsys):
    sdf, out = tmp_path / "w.world", tmp_path / "w.xml"
    sdf.write_text(SDF)
    out.write_text("mine")
    random = ["world", "random", "--size", "8", "-o", str(out)]
    assert main(random) == 2
    assert main(["world", "import-sdf", str(sdf), "-o", str(out)]) == 2
    assert out.read_text() == "mine"
    assert capsys.readouterr().err.count("--force replaces it") == 2
    assert main([*random, "--force"]) == 0
    assert main(["world", "import-sdf", str(sdf), "-o", str(out), "--force"]) == 0
    assert "<mujoco" in out.read_text()


def test_recover_refuses_an_existing_target_unless_forced(tmp_path, capsys):
    source, target = tmp_path / "a.mcap", tmp_path / "b.mcap"
    assert main([*RUN, "--out", str(source)]) == 1
    target.write_bytes(b"precious")
    assert main(["recover", str(source), str(target)]) == 2
    assert target.read_bytes() == b"precious"
    assert main(["recover", str(source), str(target), "--force"]) == 0
    assert read_info(target).complete
    capsys.readouterr()


def test_special_files_are_never_replaced(tmp_path, capsys):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    link = tmp_path / "link.mcap"
    link.symlink_to(tmp_path / "elsewhere.mcap")
    sdf, recording = tmp_path / "w.world", tmp_path / "r.mcap"
    sdf.write_text(SDF)
    assert main([*RUN, "--out", str(recording)]) == 1
    for target in (fifo, link):
        for argv in ([*RUN, "--out", str(target), "--force"],
                     ["world", "random", "--size", "8", "-o", str(target), "--force"],
                     ["world", "import-sdf", str(sdf), "-o", str(target), "--force"],
                     ["recover", str(recording), str(target), "--force"]):
            assert main(argv) == 2, argv
            err = capsys.readouterr().err
            assert "only a regular file is ever replaced" in err, argv
    assert fifo.is_fifo() and link.is_symlink()
    assert list(tmp_path.glob("*.partial")) == []


def test_a_second_writer_to_the_same_output_refuses(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    first = OutputFile(out)
    try:
        with pytest.raises(OutputBusy):
            OutputFile(out, overwrite=True)
        assert main([*RUN, "--out", str(out), "--force"]) == 2
        assert "another process is writing it" in capsys.readouterr().err
    finally:
        first.discard()
    assert main([*RUN, "--out", str(out)]) == 1


def test_write_whole_moves_into_place_and_keeps_nothing_on_failure(tmp_path, monkeypatch):
    out = tmp_path / "a.txt"
    assert write_whole(out, "one") == out and out.read_text() == "one"
    with pytest.raises(OutputExists):
        write_whole(out, "two")
    with pytest.raises(SameAsInput):
        write_whole(out, "two", overwrite=True, inputs=[out])

    def full(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr("apf_mj.outputs.os.write", full)
    with pytest.raises(WriteFailed, match="the disk is full") as raised:
        write_whole(out, "three", overwrite=True)
    assert out.read_text() == "one" and not (tmp_path / "a.txt.partial").exists()
    # It promised "what was written is in a.txt.partial", a file it had just removed.
    assert "a.txt.partial" not in str(raised.value) and "nothing was written" in str(raised.value)


def _spawn_slow_run(out):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    process = subprocess.Popen(
        [sys.executable, "-m", "apf_mj", "run", "--world", "empty", "--time-limit", "20",
         "--out", str(out), "--live", "--live-port", "0", "--live-speed", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    line = process.stderr.readline()
    assert "serving live" in line, line
    return process


def test_concurrent_runs_and_a_killed_run_leave_a_findable_partial_file(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    partial = tmp_path / "run.mcap.partial"
    process = _spawn_slow_run(out)
    try:
        assert main([*RUN, "--out", str(out), "--force"]) == 2
        assert "another process is writing it" in capsys.readouterr().err
        deadline = time.monotonic() + 30
        while partial.stat().st_size < 5000:  # a chunk or two on disk
            assert time.monotonic() < deadline
            time.sleep(0.1)
    finally:
        process.send_signal(signal.SIGKILL)
        process.communicate(timeout=30)
    assert not out.exists() and partial.exists()
    assert main([*RUN, "--out", str(out)]) == 2
    assert "was left by a writer that was stopped" in capsys.readouterr().err
    assert len(salvage(partial).messages) > 0
    assert main(["recover", str(partial), str(out)]) == 0
    assert read_info(out).complete


class _FailingWriter:
    """An MCAP writer whose second chunk flush finds the disk full."""

    def __init__(self, real):
        self.real, self.flushes = real, 0

    def flush(self):
        self.flushes += 1
        if self.flushes == 2:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.real.flush()

    def __getattr__(self, name):
        return getattr(self.real, name)


class _Threads:
    """Stands in for the recording process's start method: the recording runs on a thread of
    this process, where the test's patches reach it."""

    class _Kept:
        """The recording's end of the pipe, which the run's side closes once it has started
        the process (and here must not)."""

        def __init__(self, connection):
            self.connection = connection

        def close(self):
            pass

    @staticmethod
    def Pipe():  # noqa: N802 - multiprocessing's name
        here, there = multiprocessing.Pipe()
        return here, _Threads._Kept(there)

    class Process(threading.Thread):
        def __init__(self, target, args, name):
            super().__init__(target=background.record, args=(args[0].connection, *args[1:]),
                             name=name, daemon=True)
            self.pid = os.getpid()

        def kill(self):  # pragma: no cover - the thread ends with its pipe
            pass


@pytest.mark.parametrize("where", ["in the run's process", "in a recording process"])
def test_a_full_disk_mid_run_still_prints_the_outcome(tmp_path, monkeypatch, capsys, where):
    import foxglove

    real_open = foxglove.open_mcap
    monkeypatch.setattr("apf_mj.record.writer.foxglove.open_mcap",
                        lambda *a, **k: _FailingWriter(real_open(*a, **k)))
    # A live server keeps the recording in the run's process.
    extra = ["--live", "--live-port", "0", "--live-speed", "0"] if "run's" in where else []
    if not extra:
        monkeypatch.setattr(background, "_context", _Threads)
    out = tmp_path / "full.mcap"
    assert main(["run", "--world", "gnron", "--time-limit", "4", "--out", str(out), *extra]) == 3
    captured = capsys.readouterr()
    assert captured.out.startswith("timeout: gnron")
    lines = [line for line in captured.err.strip().splitlines() if "serving live" not in line]
    assert len(lines) == 1 and "the disk is full" in lines[0]
    assert "full.mcap.partial" in lines[0] and "Traceback" not in captured.err
    assert not out.exists()
    # The summary names the file there is, not the one that was never finished.
    assert f"recording       unfinished: {out}.partial" in captured.out
    assert f"recording       {out}\n" not in captured.out
    assert len(salvage(tmp_path / "full.mcap.partial").messages) > 0


def test_a_full_disk_in_a_fleet_run_fails_in_one_line_and_keeps_the_partial(
        tmp_path, monkeypatch, capsys):
    import foxglove

    from apf_mj.model import fleet_scenes

    real_open = foxglove.open_mcap
    monkeypatch.setattr("apf_mj.record.writer.foxglove.open_mcap",
                        lambda *a, **k: _FailingWriter(real_open(*a, **k)))
    world = tmp_path / "corridor.xml"
    world.write_text(fleet_scenes.corridor(0))
    out = tmp_path / "full.mcap"
    assert main(["run", "--world", str(world), "--time-limit", "2.5", "--out", str(out)]) == 3
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "the disk is full" in lines[0], captured.err
    assert "full.mcap.partial" in lines[0] and "Traceback" not in captured.err
    assert not out.exists()
    assert f"recording: unfinished: {out}.partial" in captured.out
    assert len(salvage(tmp_path / "full.mcap.partial").messages) > 0


def test_out_with_no_record_is_refused(tmp_path, capsys):
    assert main([*RUN, "--no-record", "--out", str(tmp_path / "x.mcap")]) == 2
    assert "--out goes with recording" in capsys.readouterr().err


def test_world_random_count_refuses_before_writing_any_file(tmp_path, capsys):
    folder = tmp_path / "worlds"
    folder.mkdir()
    (folder / "random_2.xml").write_text("mine")
    argv = ["world", "random", "--size", "8", "--count", "3", "-o", str(folder)]
    assert main(argv) == 2
    assert "random_2.xml: exists" in capsys.readouterr().err
    assert sorted(p.name for p in folder.iterdir()) == ["random_2.xml"]
    assert main([*argv, "--force"]) == 0
    assert len(list(folder.glob("random_*.xml"))) == 3


def test_a_default_recording_name_taken_meanwhile_moves_on(monkeypatch, capsys):
    import datetime as dt

    from apf_mj.record import writer

    now = dt.datetime(2026, 1, 1, tzinfo=dt.UTC)
    real = writer.default_path
    monkeypatch.setattr(writer, "default_path",
                        lambda folder, world, method, when=None: real(folder, world, method, now))
    logs = Path("logs")
    logs.mkdir()
    # Another run starts in the same second and takes the name between our look and our open.
    checks = iter([False])
    monkeypatch.setattr(writer, "partial_path", lambda target: target.with_name(
        target.name + (".taken" if next(checks, True) is False else ".partial")))
    taken = OutputFile(logs / "20260101T000000Z_empty_modified.mcap")
    try:
        assert main(RUN) == 1
    finally:
        taken.discard()
    assert "logs/20260101T000000Z_empty_modified-2.mcap" in capsys.readouterr().out


@pytest.mark.parametrize("what", ["world", "robot"])
def test_a_model_file_that_is_not_utf8_is_refused_in_one_line(what, tmp_path, capsys):
    # A byte that is not UTF-8 in a geom's name passed MuJoCo's parser and then broke the
    # name's decoding, with a traceback.
    from apf_mj.model.resources import default_robot

    source = builtin_worlds()["gnron"] if what == "world" else default_robot()
    text = source.read_bytes().replace(b'name="', b'name="\xff', 1)
    bad = tmp_path / source.name
    bad.write_bytes(text)
    args = ["run", "--no-record", "--time-limit", "0.2",
            *(["--world", str(bad)] if what == "world" else ["--robot", str(bad)])]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert f"{what} file {bad}: not UTF-8 text" in err and len(err.splitlines()) == 1


def test_an_output_named_like_a_file_being_written_is_refused(tmp_path, capsys):
    # --out X.partial --force replaced the partial file of the run writing X: the first run
    # then moved the second's 1 s recording into place, and its own was lost.
    busy = OutputFile(tmp_path / "run.mcap")
    try:
        assert main(["run", "--world", "empty", "--out", str(busy.partial), "--force",
                     "--time-limit", "0.2"]) == 2
        err = capsys.readouterr().err
        assert "ending in .partial" in err and busy.partial.stat().st_size == 0
    finally:
        busy.discard()


@pytest.mark.parametrize(("attribute", "value"), [("pos", "nan 2 0.5"), ("euler", "NaN 0 0"),
                                                  ("size", "0.4 -nan")])
def test_a_nan_in_a_world_is_refused_in_one_line(attribute, value, tmp_path, capsys):
    # MuJoCo printed its own NaN warning, a blank line and then our error; a NaN rotation
    # passed the checks and the run was refused later, for a wrong reason.
    text = builtin_worlds()["gnron"].read_text()
    old = 'pos="-1 2 0.5" size="0.4 0.5"'
    assert old in text
    changed = {"pos": f'pos="{value}" size="0.4 0.5"', "size": f'pos="-1 2 0.5" size="{value}"',
               "euler": f'{old} euler="{value}"'}[attribute]
    world = tmp_path / "nan.xml"
    world.write_text(text.replace(old, changed))
    assert main(["run", "--world", str(world), "--no-record", "--time-limit", "0.2"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"geom 'post_a' has {attribute}='{value}'" in err
    assert "a NaN" in err


def _limited(args, limit, **kwargs):
    """``apf-mj ARGS`` in a process whose files may grow to ``limit`` bytes (``ulimit -f``)."""
    import resource

    def cap():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run([sys.executable, "-m", "apf_mj", *args], preexec_fn=cap,
                          capture_output=True, text=True, timeout=120, **kwargs)


def _one_line_error(result, *words):
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 3, result.stderr
    assert len(lines) == 1 and lines[0].startswith("apf-mj: error: "), result.stderr
    assert all(word in lines[0] for word in words), lines[0]
    return lines[0]


def test_a_file_size_limit_in_bench_keeps_the_records_whole(tmp_path):
    # It gave an OSError traceback and exit code 1, a half-written PNG, no runs.json.
    # matplotlib builds its font cache at its first use on a machine (a fresh CI machine), and
    # under the limit fontconfig and matplotlib each say they cannot save theirs: built first.
    subprocess.run([sys.executable, "-c", "import matplotlib.font_manager"], check=True,
                   capture_output=True)
    out = tmp_path / "bench"
    result = _limited(["bench", "--suite", "empty", "--methods", "modified", "--time-limit",
                       "0.5", "--jobs", "1", "--out", str(out)], 16_000)
    _one_line_error(result, "summary.png", "too large for the file size limit")
    runs = json.loads((out / "runs.json").read_text())
    assert [r["world"] for r in runs["runs"]] == ["empty"]
    assert (out / "runs.csv").read_text().count("\n") == 2
    assert not list(out.glob("*.partial")) and not (out / "summary.png").exists()


def test_a_full_sweep_log_keeps_whole_records_and_resumes(tmp_path, capsys):
    args = ["sweep", "--suite", "empty", "--methods", "modified", "--grid", "eta=1,2,3,4,5",
            "--time-limit", "0.5", "--jobs", "1", "--no-plots", "--out"]
    assert main([*args, str(tmp_path / "one")]) == 0
    capsys.readouterr()
    lines = (tmp_path / "one" / "runs.jsonl").read_text().splitlines(keepends=True)
    plan = (tmp_path / "one" / "sweep.json").stat().st_size
    # The limit stops the first record after the first that ends beyond the plan's size half
    # way: the plan (written before any record) fits, and that record does not.
    kept_runs = next(k for k in range(1, len(lines))
                     if len("".join(lines[:k])) + len(lines[k]) // 2 > plan)
    assert 0 < kept_runs < len(lines)
    limit = len("".join(lines[:kept_runs])) + len(lines[kept_runs]) // 2
    out = tmp_path / "two"  # a name as long: records of the same size
    result = _limited([*args, str(out)], limit)
    line = _one_line_error(result, "runs.jsonl", f"{kept_runs} of {len(lines)} runs are in",
                           f"apf-mj sweep --resume {out}")
    assert "Traceback" not in line
    kept = (out / "runs.jsonl").read_text()
    assert kept.endswith("\n") and len(kept.splitlines()) == kept_runs  # no half line left
    assert main(["sweep", "--resume", str(out), "--no-plots", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["summary"]["modified"]["runs"] == len(lines)
    ids = [json.loads(line)["run_id"] for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(ids) == len(set(ids)) == len(lines)


def test_the_sdk_s_io_error_is_named_by_its_cause(tmp_path, monkeypatch):
    # The SDK says only "I/O error from writing"; the disk and the limits say why.
    hidden = RuntimeError("FoxgloveError: MCAP error: I/O error from writing, or reading a "
                          "compression stream")
    path = tmp_path / "x.mcap.partial"
    path.write_bytes(b"x" * 4096)
    assert write_reason(hidden, path).startswith("FoxgloveError")  # room, no limit: as said
    import resource

    monkeypatch.setattr(resource, "getrlimit", lambda which: (4096, 4096))
    assert write_reason(hidden, path).startswith("the file is too large")
    monkeypatch.setattr(resource, "getrlimit", lambda which: (resource.RLIM_INFINITY,) * 2)

    class Full:
        f_bavail = f_bfree = 3
        f_frsize = 4096

    monkeypatch.setattr(os, "statvfs", lambda where: Full())
    assert write_reason(hidden, path) == ("the disk is full; FoxgloveError: MCAP error: I/O "
                                          "error from writing, or reading a compression stream")
    assert write_reason(OSError(errno.ENOSPC, "No space left on device")) == "the disk is full"


def test_a_recording_cut_by_a_file_size_limit_says_so(tmp_path):
    out = tmp_path / "r.mcap"
    result = _limited(["run", "--world", "empty", "--time-limit", "20", "--out", str(out)],
                      60_000)
    assert result.stdout.startswith("reached: empty")
    _one_line_error(result, f"{out}.partial", "the file is too large for the file size limit")
    assert len(salvage(f"{out}.partial").messages) > 0


@pytest.mark.parametrize("made", [True, False])
def test_world_random_count_takes_a_folder_s_path_with_its_slash(tmp_path, capsys, made):
    # Before: "-o worlds/" with --count was refused as "expected a file, ... a folder's path",
    # though --count writes a folder and the slash says just that.
    folder = tmp_path / "worlds"
    if made:
        folder.mkdir()
    argv = ["world", "random", "--size", "8", "--seed", "4", "--count", "2", "-o", f"{folder}/"]
    assert main(argv) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["random_4.xml", "random_5.xml"]
    capsys.readouterr()
    assert main(["world", "random", "--size", "8", "-o", f"{tmp_path / 'one.xml'}/"]) == 2
    assert capsys.readouterr().err.rstrip().endswith("a folder's path")
    assert not (tmp_path / "one.xml").exists()
