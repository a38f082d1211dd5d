"""Reading world and robot MJCF files, with errors that name the file and the line.

Before MuJoCo parses a file it is checked to be UTF-8 text (MuJoCo keeps any bytes, and a
name that does not decode breaks later) with no NaN in a numeric attribute (MuJoCo would
warn on its own, in lines of its own); MuJoCo's parse and compile errors come out as one line.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import mujoco

from apf_mj.errors import ModelError
from apf_mj.model import mujoco_log
from apf_mj.model.resources import not_a_file

MAX_XML_DEPTH = 500
"""Deepest nesting of elements MuJoCo's XML parser (tinyxml2) reads."""


def _one_line(message: str) -> str:
    text = " ".join(message.split())
    line = re.search(r"[Ll]ine(?: number)?[= ]+(\d+)", text)
    if "XML_ELEMENT_DEPTH_EXCEEDED" in text:
        where = f" (at line {line.group(1)})" if line else ""
        return (f"elements are nested deeper than the {MAX_XML_DEPTH} levels MuJoCo's XML "
                f"parser reads{where}")
    if "XML parse error" in text and line:
        return f"malformed XML at line {line.group(1)}"
    return text


NUMERIC_ATTRIBUTES = frozenset((
    "pos", "size", "euler", "quat", "axisangle", "xyaxes", "zaxis", "fromto", "axis",
    "timestep", "gravity", "range", "ctrlrange", "forcerange", "mass", "density", "friction",
    "margin", "gap", "solref", "solimp", "damping", "stiffness", "armature", "frictionloss",
    "cutoff", "data", "rgba", "kv", "kp", "gear", "diaginertia", "fullinertia", "ipos",
    "iquat"))
"""The MJCF attributes of numbers checked for NaN before MuJoCo parses a file."""

_ATTRIBUTE = re.compile(r'([A-Za-z_][\w:.-]*)\s*=\s*(?:"([^"]*)"|\'([^\']*)\')')
_TAG = re.compile(r"<\s*([A-Za-z_][\w:.-]*)((?:[^<>\"']|\"[^\"]*\"|'[^']*')*)>")
"""A start tag, its name and its attributes, over as many lines as it takes."""


_INCLUDE = re.compile(r"<\s*include\b[^>]*?\bfile\s*=\s*[\"']([^\"']*)[\"']")
"""An ``<include file="...">`` and its file."""


def _not_a_number(source: str) -> str | None:
    """Where the first numeric attribute holds a NaN, in words; else None.

    Element by element, so the element named is the one that holds it, however the file's
    lines are laid out (a whole world on one line).
    """
    if "nan" not in source.lower():
        return None
    for tag in _TAG.finditer(source):
        if "nan" not in tag.group(2).lower():
            continue
        found = list(_ATTRIBUTE.finditer(tag.group(2)))
        attributes = {m.group(1): m.group(2) or m.group(3) or "" for m in found}
        for match in found:
            name, value = match.group(1), match.group(2) or match.group(3) or ""
            if name in NUMERIC_ATTRIBUTES and any(
                    token.lower().lstrip("+-") == "nan" for token in value.split()):
                element = tag.group(1) + (f" {attributes['name']!r}" if "name" in attributes
                                          else "")
                line = source.count("\n", 0, tag.start(2) + match.start()) + 1
                return f"{element} has {name}={value!r} (line {line})"
    return None


MAX_INCLUDES = 1000
"""Most included files looked into before MuJoCo reads them (MuJoCo refuses a file twice)."""


def _includes(path: Path, source: str) -> tuple[list[tuple[str, Path]], dict[Path, str]]:
    """Each ``<include file>`` of ``source`` (the text of ``path``), and of the files it names.

    Each name comes with the path MuJoCo reads, relative to the folder of the main file
    ``path``, for an include inside an included file too. Each file is read once: the texts
    come by resolved path, the main file's among them.
    """
    found: list[tuple[str, Path]] = []
    texts = {path.resolve(): source}
    pending = [source]
    while pending and len(found) < MAX_INCLUDES:
        text = pending.pop()
        for name in _INCLUDE.findall(text):
            included = path.parent / name
            found.append((name, included))
            if included.is_file() and included.resolve() not in texts:
                texts[included.resolve()] = _text_of(included)
                pending.append(texts[included.resolve()])
    return found, texts


def _text_of(path: Path) -> str:
    """The text of ``path`` as far as it decodes; empty if it is no file or cannot be read."""
    try:
        return path.read_bytes().decode("utf-8", errors="replace") if path.is_file() else ""
    except OSError:
        return ""


def rangefinders(source: str) -> int | None:
    """How many rangefinders an MJCF text asks for once MuJoCo expands its ``<replicate>`` s.

    A rangefinder on a site stands for one per site of that name, and a site inside
    ``<replicate count="N">`` for N of them. Counted on the text, before MuJoCo parses it:
    MuJoCo's expansion of 3,600 replicated rays takes minutes. None if the text is not XML.
    """
    from xml.etree import ElementTree

    try:
        root = ElementTree.fromstring(source)
    except ElementTree.ParseError:
        return None  # MuJoCo says what is wrong with it
    sites: dict[str, int] = {}
    finders: list[tuple[str | None, int]] = []
    stack = [(root, 1)]
    while stack:
        element, times = stack.pop()
        if element.tag == "replicate":
            try:
                times *= max(0, int(element.get("count", "1")))
            except ValueError:
                pass
        name = element.get("name")
        if element.tag == "site" and name:
            sites[name] = sites.get(name, 0) + times
        elif element.tag == "rangefinder":
            finders.append((element.get("site"), times))
        stack.extend((child, times) for child in element)
    return sum(times * sites.get(site or "", 1) for site, times in finders)


_URDF = re.compile(r"\s*(<\?xml[^>]*\?>\s*)?(<!--.*?-->\s*|<!DOCTYPE[^>]*>\s*)*<robot[\s>/]",
                   re.DOTALL)
"""A file whose root element is ``<robot>``: URDF."""


def load_spec(path: Path, what: str, max_rangefinders: int | None = None) -> mujoco.MjSpec:
    """Parse an MJCF file, with errors that name the file and, where MuJoCo gives one, the line.

    Args:
        path: The file.
        what: ``world`` or ``robot``, for messages.
        max_rangefinders: Most rangefinders the file may ask for, if bounded.

    Raises:
        ModelError: The file is missing, unreadable or not valid MJCF, or asks for more
            rangefinders than ``max_rangefinders``.
    """
    mujoco_log.install()  # before any model is made: its warnings one line each, no log file
    if not path.exists():
        raise ModelError(f"{what} file {path}: no such file")
    if not path.is_file():
        raise ModelError(f"{what} file {path}: not a file")
    try:
        source = path.read_bytes().decode("utf-8")  # MuJoCo keeps any bytes; names must decode
    except OSError as exc:
        raise ModelError(f"{what} file {path}: cannot be read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ModelError(f"{what} file {path}: not UTF-8 text (byte {exc.start})") from None
    if not source.strip():  # MuJoCo's own word names a temporary file for a name not *.xml
        raise ModelError(f"{what} file {path}: empty; an MJCF file starts with <mujoco>")
    if _URDF.match(source):  # MuJoCo reads a URDF too: a robot with no actuators, no world
        advice = ("MuJoCo loads it and mujoco.mj_saveLastXML writes it as MJCF, to which add "
                  "the wheels' actuators and the rangefinders, as the shipped diffbot has them"
                  if what == "robot" else "a world is an MJCF file of obstacles and start "
                  "and goal sites (docs/worlds.md)")
        raise ModelError(f"{what} file {path}: a URDF file, not MJCF; {advice}")
    found = _not_a_number(source)
    if found is not None:  # said here in one line, before MuJoCo's own warning would be
        raise ModelError(f"{what} file {path}: {found}: a NaN; every number must be finite")
    includes, texts = _includes(path, source)
    for name, included in includes:
        if included.is_dir():  # MuJoCo read it as a file "over 2GB", in lines of its own
            raise ModelError(f"{what} file {path}: <include file=\"{name}\">: {included} is a "
                             "folder, not an MJCF file")
        if included.exists() and not included.is_file():  # a pipe MuJoCo would wait on
            raise ModelError(f"{what} file {path}: <include file=\"{name}\">: {included}: "
                             f"{not_a_file(included)}")
        # MuJoCo would only warn, and load it.
        found = _not_a_number(texts.get(included.resolve(), ""))
        if found is not None:
            raise ModelError(f"{what} file {path}: <include file=\"{name}\">: {included}: "
                             f"{found}: a NaN; every number must be finite")
    if max_rangefinders is not None:
        # An included file's too: one of replicated rays reads as slowly.
        count = sum(rangefinders(text) or 0 for text in
                    [source, *(texts.get(p.resolve(), "")
                               for p in dict.fromkeys(i for _, i in includes))])
        if count > max_rangefinders:
            raise ModelError(f"{what} file {path}: {too_many_rays(count, max_rangefinders)}")
    try:
        if path.suffix == ".xml":
            return mujoco.MjSpec.from_file(str(path))
        # MuJoCo picks a parser by the name's ending: read any other name (w.XML, w) as text.
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            reason = getattr(exc, "strerror", None) or "not text"
            raise ModelError(f"{what} file {path}: cannot be read ({reason})") from None
        spec = mujoco.MjSpec.from_string(text)
        spec.modelfiledir = str(path.parent)
        return spec
    except ValueError as exc:
        if "model type: 'sdf'" in str(exc):
            advice = (f"; convert it first with 'apf-mj world import-sdf {shlex.quote(str(path))} "
                      "-o OUT.xml --start=X,Y,YAW --goal=X,Y' (BARN's worlds: 'apf-mj bench "
                      "barn DIR')" if what == "world" else "")
            raise ModelError(f"{what} file {path}: a Gazebo SDF file, not MJCF{advice}") from None
        said = _include_fault(str(exc), includes) or _one_line(str(exc))
        raise ModelError(f"{what} file {path}: {said}") from None


_INCLUDE_FAULT = re.compile(r"Include error: 'XML parse error.*?Line number=(\d+)", re.DOTALL)
"""MuJoCo's word of a malformed included file, with the line in that file."""


def _include_fault(message: str, includes: list[tuple[str, Path]]) -> str | None:
    """MuJoCo's ``message`` of a malformed file of ``includes``, said of that file; else None.

    MuJoCo gives the line in the included file: said of the main file, it named a line of
    the wrong file. The include is named where it is the one of ``includes`` (a nested one
    too) that is not XML to Python either.
    """
    from xml.etree import ElementTree

    found = _INCLUDE_FAULT.search(message)
    if found is None:
        return None
    broken = []
    for name, included in dict.fromkeys(includes):
        try:
            ElementTree.fromstring(_text_of(included))
        except ElementTree.ParseError:
            broken.append((name, included))
    if len(broken) == 1:
        name, included = broken[0]
        return f"<include file=\"{name}\">: {included}: malformed XML at line {found.group(1)}"
    return f"a file it includes: malformed XML at that file's line {found.group(1)}"


def too_many_rays(count: int, most: int) -> str:
    """What is said of a robot with ``count`` rangefinders, more than the ``most`` allowed."""
    return (f"{count:,} rangefinders, more than the {most:,} allowed (each is cast at every "
            "update; 3,600 ran 70 times slower than real time)")


def compile_spec(spec: mujoco.MjSpec, what: str, path: Path) -> mujoco.MjModel:
    """``spec`` compiled, with an error that names the file."""
    try:
        return spec.compile()
    except ValueError as exc:
        raise ModelError(f"{what} file {path}: {_one_line(str(exc))}") from None
