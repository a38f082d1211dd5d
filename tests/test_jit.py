"""The kernels' compiling: deferred, cached in a folder named for the sources, announced."""

import contextlib
import json
import os
import subprocess
import sys
import types

import pytest

from apf_mj.nav import jit


def _env(tmp_path, **more):
    return {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), **more}


def test_without_a_writable_folder_the_kernels_still_compile(monkeypatch):
    from numba import njit

    def no_cache(**options):
        if options.get("cache"):
            raise RuntimeError("cannot cache function: no locator available")
        return njit(**options)

    monkeypatch.setattr(jit, "_uncached", [])
    with pytest.warns(RuntimeWarning, match="NUMBA_CACHE_DIR"):
        twice = jit._jit(lambda x: 2.0 * x, no_cache, cached=True)
    assert twice(1.5) == 3.0
    assert jit._uncached == ["<lambda>"]


def test_numba_is_imported_with_the_first_kernel_call_only(tmp_path):
    script = ("import sys; import apf_mj.nav, apf_mj.sim; assert 'numba' not in sys.modules; "
              "import numpy as np; from apf_mj.nav import drive, jit; "
              "from apf_mj.nav.stacking import stack_one; "
              "drive.limit_wheels(np.ones((1, 2)), np.zeros((1, 2)), 0.02, "
              "stack_one(drive.DiffDrive(0.05, 0.3, 10.0, 20.0))); "
              "assert 'numba' in sys.modules and not jit._pending")
    subprocess.run([sys.executable, "-c", script], check=True, env=_env(tmp_path))


@contextlib.contextmanager
def modules(*names):
    """Empty modules of ``names``, in ``sys.modules`` while the block runs."""
    made = [types.ModuleType(name) for name in names]
    sys.modules.update({m.__name__: m for m in made})
    try:
        yield made
    finally:
        for m in made:
            del sys.modules[m.__name__]


def test_a_kernel_another_kernel_module_imported_by_name_is_compiled_there_too(monkeypatch):
    # One module's kernel, imported by name into another's: numba finds the compiled one.
    # (Modules made here have no file, so numba cannot cache their kernels: it warns.)
    monkeypatch.setattr(jit, "_uncached", [])
    with modules("apf_mj_test_one", "apf_mj_test_two") as (one, two):
        exec("from apf_mj.nav.jit import kernel\n"
             "@kernel\ndef half(x):\n    return 0.5 * x\n", one.__dict__)
        two.__dict__["half"] = one.half  # as 'from apf_mj_test_one import half' binds it
        exec("from apf_mj.nav.jit import kernel\n"
             "@kernel\ndef quarter(x):\n    return half(half(x))\n", two.__dict__)
        with pytest.warns(RuntimeWarning, match="no writable folder"):
            assert two.quarter(2.0) == 0.5
        assert two.half is one.half and hasattr(two.half, "py_func")  # numba's dispatcher


def test_a_package_module_without_kernels_gets_the_compiled_kernel_it_imported(monkeypatch):
    # A module of the package that only calls a kernel it imported by name (as
    # apf_mj.sim.policy_drivers does) holds the compiled one too, not the stand-in.
    monkeypatch.setattr(jit, "_uncached", [])
    with modules("apf_mj_test_three", "apf_mj._test_user") as (one, user):
        exec("from apf_mj.nav.jit import kernel\n"
             "@kernel\ndef third(x):\n    return x / 3.0\n", one.__dict__)
        user.__dict__["third"] = one.third
        assert not hasattr(user.third, "py_func")  # the stand-in, until the first call
        with pytest.warns(RuntimeWarning, match="no writable folder"):
            assert one.third(3.0) == 1.0
        assert user.third is one.third and hasattr(user.third, "py_func")


def test_the_cache_folder_is_named_for_the_sources_and_the_old_one_goes(tmp_path, monkeypatch):
    package = tmp_path / "package"
    (package / "nav").mkdir(parents=True)
    source = package / "nav" / "fields.py"
    source.write_text("x = 1\n")
    monkeypatch.setattr(jit, "_PACKAGE", package)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    first = jit.cache_folder()
    assert first == tmp_path / "cache" / f"kernels-{jit.sources_digest()}" and first.is_dir()
    assert jit.cache_folder() == first  # the same sources, the same folder
    source.write_text("x = 2\n")  # a kernel's source changed: a new folder, the old one gone
    second = jit.cache_folder()
    assert second != first and second.is_dir() and not first.exists()


def test_no_writable_folder_means_none(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocked))  # a file: no folder can go there
    assert jit.cache_folder() is None


RUN = """
import sys
from apf_mj import load_scenario, run
from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.nav import jit
from apf_mj.nav.methods import controller_for
from apf_mj.sim.config import RunConfig

scenario = load_scenario(builtin_worlds()["gnron"], default_robot())
controller = controller_for(scenario.robot, sys.argv[1])
jit.warm(sys.argv[1])
from apf_mj.nav.controller import field_update
loaded = len(field_update.signatures)
outcome = run(scenario, controller, RunConfig(time_limit=0.2))
print(loaded, outcome.iterations)
"""


def test_a_method_s_first_compile_is_announced_once_and_later_runs_load_before_the_run(
        tmp_path):
    def once(method):
        return subprocess.run([sys.executable, "-c", RUN, method], env=_env(tmp_path),
                              check=True, capture_output=True, text=True)

    first, second = once("modified"), once("modified")
    assert first.stderr.count("compiling the modified method's kernels") == 1
    assert first.stdout.split() == ["0", "11"]  # nothing to load: compiled at its calls
    assert second.stderr == ""
    assert second.stdout.split() == ["1", "11"]  # loaded from the cache before the run
    record = json.loads(next((tmp_path / "cache").glob("kernels-*/uses-modified.json"))
                        .read_text())
    assert ["apf_mj.nav.controller", "field_update"] in record
    assert ["apf_mj.sim.sensing", "read_scan"] in record
    # escape's map and plans are not a field run's.
    assert not [module for module, _ in record if module.split(".")[-1] in (
        "escape", "mapping", "marching", "compiled")]
    # Another method's first run is announced for itself.
    assert "compiling the classic method's kernels" in once("classic").stderr


def test_a_bound_kernel_is_the_kernel_for_arguments_of_those_types():
    import numpy as np

    from apf_mj.nav.drive import DiffDrive, limit_wheels
    from apf_mj.nav.stacking import stack_one

    arguments = (np.ones((1, 2)), np.zeros((1, 2)), 0.02,
                 stack_one(DiffDrive(0.05, 0.3, 10.0, 20.0)))
    fast = jit.bound(limit_wheels, *arguments)
    assert fast is not limit_wheels
    assert fast(*arguments).tolist() == limit_wheels(*arguments).tolist()
    assert fast(np.full((1, 2), 50.0), *arguments[1:]).tolist() == \
        limit_wheels(np.full((1, 2), 50.0), *arguments[1:]).tolist()


def test_a_kernel_bound_again_for_the_same_types_is_the_one_bound_before():
    import numpy as np

    from apf_mj.nav.drive import DiffDrive, limit_wheels
    from apf_mj.nav.stacking import stack, stack_one

    drive = stack_one(DiffDrive(0.05, 0.3, 10.0, 20.0))
    fast = jit.bound(limit_wheels, np.ones((1, 2)), np.zeros((1, 2)), 0.02, drive)
    again = jit.bound(limit_wheels, np.full((3, 2), 9.0), np.ones((3, 2)), 0.5, drive)
    if jit._disabled():
        assert fast is again is limit_wheels
        return
    assert again is fast  # other values of the same types: looked up, not worked out again
    # Another layout is another type: its own callable, which gives the kernel's answer.
    strided = np.full((2, 4), 50.0)[:, ::2]
    two = stack([DiffDrive(0.05, 0.3, 10.0, 20.0)] * 2)
    other = jit.bound(limit_wheels, strided, np.zeros((2, 2)), 0.02, two)
    assert other is not fast
    assert other(strided, np.zeros((2, 2)), 0.02, two).tolist() == \
        limit_wheels(strided, np.zeros((2, 2)), 0.02, two).tolist()
