"""Loading a policy from its spec: a Stable-Baselines3 ``.zip``, or a ``module:function``.

``policy:SPEC`` names a method (:mod:`apf_mj.nav.policy`); ``SPEC`` is one of:

- ``PATH.zip``: a model saved by Stable-Baselines3 (PPO, SAC, TD3, A2C or DDPG, tried in
  that order), asked deterministically;
- ``MODULE:FUNCTION``: a function of an importable module, observation -> action;
- ``FILE.py:FUNCTION``: the same from a Python file.

Each failure is one line naming what is wrong: a missing file, a module or function that is
not there, something that is not callable, Stable-Baselines3 not installed.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from apf_mj.errors import InputError
from apf_mj.nav.policy import POLICY_PREFIX, Policy, is_policy

ALGORITHMS = ("PPO", "SAC", "TD3", "A2C", "DDPG")
"""Stable-Baselines3 algorithms a ``.zip`` is tried as, in order."""


def spec_of(method: str) -> str:
    """The ``SPEC`` of ``policy:SPEC``.

    Raises:
        InputError: ``method`` is not ``policy:`` and a spec.
    """
    if not method.startswith(POLICY_PREFIX) or not method[len(POLICY_PREFIX):].strip():
        raise InputError(f"method {method!r}: expected policy:PATH.zip or "
                         "policy:MODULE:FUNCTION")
    return method[len(POLICY_PREFIX):].strip()


def check_policies(methods: Iterable[str]) -> None:
    """Load each policy among ``methods`` once, so one that cannot be loaded fails now.

    A bench or a sweep calls it before its first run: else every run of the method would be
    an error record, and the command would end as if all were well.

    Raises:
        InputError: As :func:`load_policy`, for the first policy that does not load.
    """
    for method in methods:
        if is_policy(method):
            load_policy(method)


def load_policy(method: str) -> Policy:
    """The policy of ``policy:SPEC``, an observation -> action callable.

    Raises:
        InputError: The spec names no policy that can be loaded; the message says why.
    """
    spec = spec_of(method)
    if spec.lower().endswith(".zip"):
        return _zip(Path(spec))
    module, sep, name = spec.rpartition(":")
    if not sep or not module or not name:
        raise InputError(f"policy {spec!r}: expected PATH.zip, MODULE:FUNCTION or "
                         "FILE.py:FUNCTION")
    found = getattr(_module(module, spec), name, None)
    if found is None:
        raise InputError(f"policy {spec!r}: {module} has no {name!r}")
    if not callable(found):
        kind = type(found).__name__
        where = f"{module}:{name}" if module.endswith(".py") else f"{module}.{name}"
        raise InputError(f"policy {spec!r}: {where} is {'an' if kind[0] in 'aeiou' else 'a'} "
                         f"{kind}, not a function of the observation")
    return found


def _module(module: str, spec: str) -> object:
    """The module ``module``: a ``.py`` file, or an importable name."""
    if module.lower().endswith(".py"):
        path = Path(module)
        if not path.is_file():
            raise InputError(f"policy {spec!r}: file {path} not found")
        name = f"apf_mj_policy_{abs(hash(str(path.resolve())))}"
        found = importlib.util.spec_from_file_location(name, path)
        if found is None or found.loader is None:
            raise InputError(f"policy {spec!r}: {path} cannot be loaded as Python")
        loaded = importlib.util.module_from_spec(found)
        sys.modules[name] = loaded
        try:
            found.loader.exec_module(loaded)
        except Exception as exc:
            del sys.modules[name]
            raise InputError(f"policy {spec!r}: {path} failed to load: "
                             f"{type(exc).__name__}: {exc}") from None
        return loaded
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise InputError(f"policy {spec!r}: module {module} cannot be imported ({exc})") from None


def _zip(path: Path) -> Policy:
    """A Stable-Baselines3 model's deterministic ``predict``."""
    if not path.is_file():
        raise InputError(f"policy file {path}: not found")
    try:
        import stable_baselines3
    except ImportError:
        raise InputError(f"policy file {path}: a Stable-Baselines3 model needs the rl-train "
                         "extra (pip install 'apf-mj[rl-train]')") from None
    failures = []
    for name in ALGORITHMS:
        algorithm = getattr(stable_baselines3, name)
        try:
            model = algorithm.load(str(path), device="cpu")
        except Exception as exc:  # the wrong algorithm, or not a model at all
            failures.append(f"{name}: {type(exc).__name__}")
            continue
        return _Predictor(model)
    raise InputError(f"policy file {path}: not a Stable-Baselines3 model "
                     f"({'; '.join(failures)})")


class _Predictor:
    """A model's deterministic action for one observation."""

    def __init__(self, model: object) -> None:
        self.model = model

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        action, _ = self.model.predict(observation, deterministic=True)  # type: ignore[attr-defined]
        return np.asarray(action, dtype=float)
