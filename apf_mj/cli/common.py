"""What every command shares: exit codes, option types, shared options, errors by option.

Library errors speak library terms; :func:`option` puts the option's name in front of them, so a
user reads the option they typed.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

from apf_mj import stops
from apf_mj.cli.parser import Parser as Parser
from apf_mj.cli.parser import UsageError as UsageError
from apf_mj.errors import ApfMjError, InputError, MissingPoseError, ParameterError, PlacementError
from apf_mj.model.resources import (
    builtin_worlds,
    default_robot,
    file_or_shipped,
    robot_path,
    shipped_robots,
)
from apf_mj.model.world import Pose2D, Scenario, load_scenario
from apf_mj.nav.methods import Settings, check_method, check_once_each
from apf_mj.nav.params import plain_number, shown_number
from apf_mj.outputs import file_in_the_way, make_folder, names_a_folder

EXIT_REACHED = 0
EXIT_NOT_REACHED = 1
EXIT_BAD_INPUT = 2
EXIT_WRITE_FAILED = 3
"""An output could not be written to the end (a full disk); the run's outcome is still printed."""
EXIT_INTERRUPTED = stops.EXIT_CODES["SIGINT"]
EXIT_BROKEN_PIPE = 141
"""The reader of the output went away (``| head``), as for a process ended by SIGPIPE."""
EXIT_TERMINATED = stops.EXIT_CODES["SIGTERM"]

BIG_WORLD = 1_000_000
"""World files from this size on take a second or more to load, and say so [bytes]."""

T = TypeVar("T")

DEFAULT_WORLD = "clutter"
DEFAULT_LOGS = Path("logs")


@contextmanager
def option(name: str, separator: str = ": ") -> Iterator[None]:
    """Name ``name`` (an option, e.g. ``--suite``) in front of a library error raised inside.

    Args:
        name: The option.
        separator: Between the option and the message; a space where the library's message
            starts with the value the option was given (``--suite nowhere: not a suite``).
    """
    from apf_mj.outputs import OutputExists

    try:
        yield
    except ApfMjError as exc:
        # An existing output stays one: ``--force replaces it`` is said of it.
        kind = OutputExists if isinstance(exc, OutputExists) else InputError
        raise kind(f"{name}{separator}{exc}") from None


@contextmanager
def given_poses() -> Iterator[None]:
    """A :class:`PlacementError` of a pose given as an option names it: ``--goal: ...``."""
    try:
        yield
    except PlacementError as exc:
        if exc.given:
            raise PlacementError(f"--{exc.which}: {exc}", exc.which, True) from None
        raise


def load(world: Path, robot: Path, start: Pose2D | None = None,
         goal: tuple[float, float] | None = None) -> Scenario:
    """:func:`~apf_mj.model.world.load_scenario`, a bad ``--start``/``--goal`` named so.

    A world file big enough to take a while to load is announced on stderr, then timed.
    """
    try:
        size = world.stat().st_size
    except OSError:
        size = 0
    started = time.perf_counter()
    if size >= BIG_WORLD:
        print(f"apf-mj: loading {world} ({size / 1e6:.0f} MB) ...", file=sys.stderr, flush=True)
    try:
        with given_poses():
            scenario = load_scenario(world, robot, start=start, goal=goal)
        if size >= BIG_WORLD:
            print(f"apf-mj: loaded {len(scenario.obstacles)} obstacles in "
                  f"{time.perf_counter() - started:.1f} s", file=sys.stderr)
        return scenario
    except MissingPoseError as exc:
        text = str(exc).removesuffix(f"no {exc.which} given")
        raise MissingPoseError(f"{text}no --{exc.which} given", exc.which) from None


@contextmanager
def parameters_as_options(options: dict[str, str]) -> Iterator[None]:
    """A :class:`ParameterError` about a parameter named in ``options`` names its option.

    Args:
        options: Option by parameter name, e.g. ``{"density": "--density"}``.
    """
    try:
        yield
    except ParameterError as exc:
        if exc.parameter in options:
            raise ParameterError(f"{options[exc.parameter]}: {exc}", exc.parameter) from None
        raise


def _floats(text: str, count: int, flag: str, names: str) -> tuple[float, ...]:
    parts = text.split(",")
    try:
        values = tuple(float(plain_number(p)) for p in parts)
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{flag} takes {names} as {count} finite numbers, "
                                         f"got {shown_number(text)}")
    return values


def path(text: str) -> Path:
    """A file or folder path, not empty (the current folder) nor ``-`` (not stdin or stdout)."""
    dash = ": no stdin or stdout here, only files; give ./- for a file of that name"
    if not text.strip() or text == "-":
        raise argparse.ArgumentTypeError(f"expected a path, got {text!r}{dash * (text == '-')}")
    return Path(text)


def file_path(text: str) -> Path:
    """A file's path (:func:`path`): not one that is a folder's (:func:`names_a_folder`)."""
    if names_a_folder(text):
        raise argparse.ArgumentTypeError(f"expected a file, got {text!r}, a folder's path")
    return path(text)


def not_empty(text: str, option: str, what: str) -> str:
    """``text``, or an :class:`InputError` naming ``option`` when it is empty or blank.

    Args:
        text: The option's value.
        option: The option, e.g. ``--world``.
        what: What it takes, e.g. ``a world file or a shipped world's name``.
    """
    if not text.strip():
        raise InputError(f"{option}: empty; give {what}")
    return text


def suite(text: str) -> str:
    """A suite's name, a folder of worlds or a world file, not empty."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a suite, a folder or a world file, got "
                                         f"{text!r}")
    return text


def start_pose(text: str) -> Pose2D:
    """``X,Y,YAW`` [m, m, rad] as a pose."""
    x, y, yaw = _floats(text, 3, "--start", "X,Y,YAW [m, m, rad]")
    return Pose2D(x, y, yaw)


def goal_point(text: str) -> tuple[float, float]:
    """``X,Y`` [m] as a point."""
    x, y = _floats(text, 2, "--goal", "X,Y [m]")
    return (x, y)


def _number(text: str, zero_ok: bool) -> float:
    try:
        value = float(plain_number(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {shown_number(text)}") from None
    if not (math.isfinite(value) and (value >= 0 if zero_ok else value > 0)):
        bound = ">= 0" if zero_ok else "> 0"
        raise argparse.ArgumentTypeError(f"expected a finite number {bound}, got {text!r}")
    return value


def positive(text: str) -> float:
    """A finite number > 0."""
    return _number(text, zero_ok=False)


def non_negative(text: str) -> float:
    """A finite number >= 0."""
    return _number(text, zero_ok=True)


def port(text: str) -> int:
    """A TCP port, 0 to 65535 (0: any free one)."""
    try:
        value = int(plain_number(text))
    except ValueError:
        value = -1  # no port
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port, 0 to 65535, got {shown_number(text)}")
    return value


def method(text: str) -> str:
    """A method name from :data:`~apf_mj.nav.methods.METHOD_NAMES`, or ``policy:SPEC``.

    A policy's spec is loaded when the command runs, not here.
    """
    try:
        return check_method(text)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def methods(text: str) -> list[str]:
    """Comma-separated method names, each known and given once."""
    names = [m.strip() for m in text.split(",") if m.strip()]
    if not names:
        raise argparse.ArgumentTypeError("expected a comma-separated list of methods")
    try:
        check_once_each([check_method(name) for name in names])
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return names


def whole_number(text: str) -> int:
    """A whole number, of any sign (the command checks its range)."""
    try:
        return int(plain_number(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {shown_number(text)}") \
            from None


def seed(text: str) -> int:
    """A random seed: a whole number >= 0."""
    from apf_mj.model.generators import check_seed

    value = whole_number(text)
    try:
        check_seed(value)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def seed_range(text: str) -> range:
    """``FIRST-LAST`` (or one seed) as the seeds from first to last, each a :func:`seed`."""
    first, _, last = text.strip().partition("-")
    try:
        seeds = range(seed(first), seed(last or first) + 1)
    except argparse.ArgumentTypeError:
        seeds = range(0)
    if not seeds:
        raise argparse.ArgumentTypeError(f"expected FIRST-LAST, two whole numbers >= 0 with "
                                         f"FIRST <= LAST, or one seed, got {text!r}")
    return seeds


def count(text: str) -> int:
    """A whole number >= 1."""
    value = whole_number(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1, got {value}")
    return value


def comma_list(item: Callable[[str], T]) -> Callable[[str], list[T]]:
    """An option type: values joined by commas (``0,10,50``), each one of type ``item``."""
    def parse(text: str) -> list[T]:
        parts = [part.strip() for part in text.split(",")]
        if not all(parts):
            raise argparse.ArgumentTypeError(f"expected values joined by commas, got {text!r}")
        return [item(part) for part in parts]
    return parse


def assignment(text: str) -> tuple[str, str]:
    """An option type: ``NAME=VALUE`` as the pair of its stripped sides."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return name.strip(), value.strip()


def resolve_world(text: str) -> Path:
    """A world path, or the shipped world of that name (``clutter``, ``empty``, ...)."""
    not_empty(text, "--world", "a world file or a shipped world's name")
    if Path(text).is_dir():
        raise InputError(f"world file {text}: is a folder")
    return file_or_shipped(text, builtin_worlds(), "world file", "built-in world")


def add_robot_option(parser: argparse.ArgumentParser, default: str = "diffbot") -> None:
    """``--robot``, the same on every command that loads a robot."""
    names = ", ".join(shipped_robots())
    parser.add_argument("--robot", default=None, metavar="NAME_OR_PATH",
                        help=f"robot: a shipped one by name ({names}) or an MJCF file "
                             f"(default: {default}; 'apf-mj models' lists them)")


def add_force_option(parser: argparse.ArgumentParser | argparse._ArgumentGroup,
                     what: str) -> None:
    """``--force`` (or ``--overwrite``): replace an existing output file, never an input."""
    parser.add_argument("--force", "--overwrite", dest="force", action="store_true",
                        help=f"replace {what} if the file exists (only a regular file, never "
                             "an input of the command); without it an existing file is refused")


def robot_file(args: argparse.Namespace, default: Path | None = None) -> Path:
    """The ``--robot`` given (a file or a shipped robot's name), else ``default``, else diffbot.

    Raises:
        InputError: ``--robot`` is neither a file nor a shipped robot.
    """
    if args.robot is not None:
        return robot_path(not_empty(args.robot, "--robot", "a robot file or a shipped robot's "
                                                           "name"))
    return default if default is not None else default_robot()


def add_settings_options(parser: argparse.ArgumentParser) -> None:
    """``--set`` and ``--profile``, the same on every command that builds a controller."""
    parser.add_argument("--set", dest="overrides", type=assignment, action="append",
                        default=[], metavar="NAME=VALUE",
                        help="set a parameter, e.g. --set eta=1.5 (repeatable)")
    parser.add_argument("--profile", default=None, metavar="NAME_OR_FILE",
                        help="start from a settings profile: a shipped one by name (e.g. barn) "
                             "or a TOML file; 'none' for the paper's parameters; --set applies "
                             "on top; one --profile (a second is refused)")


NO_PROFILE = "none"
"""``--profile none``: no profile, the paper's parameters (where a command has a default one)."""


def settings(args: argparse.Namespace) -> Settings:
    """The settings of ``--profile`` with ``--set`` on top."""
    from apf_mj.profiles import load_profile

    result = Settings()
    if args.profile is not None:
        not_empty(args.profile, "--profile", f"a profile's name or file, or {NO_PROFILE}")
    if args.profile and args.profile != NO_PROFILE:
        with option("--profile"):
            result = load_profile(args.profile, result)
    given: dict[str, str] = {}
    for name, value in args.overrides:  # the last would win without a word
        if given.get(name, value) != value:
            raise InputError(f"--set {name}: given twice, as {given[name]} and {value}; give "
                             "it once")
        given[name] = value
    with option("--set"):
        return result.with_values(given)


def output_folder(out: Path | None, default_name: str) -> Path:
    """An empty output folder, made now and claimed (:func:`claim_folder`).

    ``logs/<default_name>-<UTC time>`` if ``out`` is None.
    """
    import datetime as dt

    if out is None:
        stamp = f"{dt.datetime.now(dt.UTC):%Y%m%dT%H%M%SZ}"
        out = DEFAULT_LOGS / f"{default_name}-{stamp}"
        make_folder(out.parent.absolute(), "logs folder")  # a file named logs: one line
    if not out.parent.is_dir():
        above = file_in_the_way(out.parent)
        if above is not None:
            raise InputError(f"--out {out}: {above} is a file, not a folder")
        raise InputError(f"--out {out}: folder {out.parent} does not exist")
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file")
    if out.is_dir() and any(p.name != FOLDER_CLAIM for p in out.iterdir()):
        raise InputError(f"--out {out}: folder is not empty")
    try:
        out.mkdir(exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {out}: cannot be created ({exc.strerror})") from None
    claim_folder(out, "--out")
    if any(p.name != FOLDER_CLAIM for p in out.iterdir()):  # filled between the two looks
        raise InputError(f"--out {out}: folder is not empty")
    return out


FOLDER_CLAIM = ".apf-mj-in-use"
"""The file a command keeps in the output folder it writes, while it writes it."""


def claim_folder(folder: Path, option: str) -> None:
    """Claim ``folder`` for this process's outputs until the command ends, or refuse.

    A file :data:`FOLDER_CLAIM` in it is held under an exclusive lock, so a second command
    writing the same folder is refused at once, and an unwritable folder before any work. It
    goes when the command ends (:func:`release_folders`), or else when the process exits; a
    command killed outright leaves it unlocked, and the next one takes it over.

    Raises:
        InputError: Another command holds the folder, or nothing can be written in it.
    """
    import atexit

    from apf_mj.outputs import lock_exclusively

    claim = folder / FOLDER_CLAIM
    try:
        fd = os.open(claim, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        raise InputError(f"{option} {folder}: nothing can be written in it "
                         f"({exc.strerror})") from None
    if not lock_exclusively(fd):
        os.close(fd)
        raise InputError(f"{option} {folder}: another command is writing it now") from None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    if not _claims:
        atexit.register(release_folders)
    _claims.append((claim, fd))


_claims: list[tuple[Path, int]] = []


def release_folders() -> None:
    """Give up every folder this process claimed (:func:`claim_folder`); the command is done."""
    while _claims:
        claim, fd = _claims.pop()
        claim.unlink(missing_ok=True)
        os.close(fd)


@contextmanager
def signals_end_the_run() -> Iterator[Callable[[], str | None]]:
    """While a run goes, SIGINT, SIGTERM and SIGHUP ask it to stop after the current update.

    A signal ignored from the start (a background job's Ctrl-C, ``nohup``'s SIGHUP) stays
    ignored (:func:`~apf_mj.stops.stopping`).

    Yields:
        The poll the run loop asks: the name of the signal received, or None.
    """
    received: list[str] = []

    def note(signum: int, frame: object) -> None:
        received.append(signal.Signals(signum).name)

    previous = stops.install(note, stops.stopping())
    try:
        yield lambda: received[0] if received else None
    finally:
        stops.restore(previous)


def raise_interrupt(signum: int, frame: object) -> None:
    """A signal handler that turns SIGTERM or SIGHUP into a :class:`KeyboardInterrupt` naming it."""
    raise KeyboardInterrupt(signal.Signals(signum).name)


def command_line(command: str) -> str:
    """The command line as typed, for reports: ``apf-mj COMMAND ...``."""
    import sys

    return "apf-mj " + " ".join(sys.argv[1:]) if sys.argv[1:2] == [command] \
        else f"apf-mj {command}"


def say_if_no_plots(no_plots: bool) -> None:
    """Say once, on stderr, that the pictures are left out when matplotlib is missing.

    Args:
        no_plots: Whether ``--no-plots`` was given: then nothing is said.
    """
    from apf_mj.bench import plots

    if not no_plots and not plots.available():
        print(f"apf-mj: {plots.MISSING}", file=sys.stderr)


def workers_for(jobs: int | None, runs: int, what: str) -> int:
    """Workers for ``runs`` runs of a ``what``: ``--jobs`` or the cores, capped (said) at runs."""
    workers = jobs or os.cpu_count() or 1
    if jobs is not None and 0 < runs < workers:  # none left to run (a finished sweep): no note
        print(f"apf-mj: note: --jobs {jobs} capped at the {runs} runs of this {what}",
              file=sys.stderr)
    return max(1, min(workers, runs))
