"""The entry point: a light package root, and signals handled while the program starts."""

import subprocess
import sys

FAKE_SLOW_IMPORT = """
import sys, types

class Interrupted(types.ModuleType):
    def __getattr__(self, name):
        raise KeyboardInterrupt({reason!r})

sys.modules["apf_mj.cli.main"] = Interrupted("apf_mj.cli.main")
from apf_mj._launch import main
sys.exit(main(["run"]))
"""


def run_python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)


def test_importing_the_package_loads_no_mujoco_until_a_name_is_used():
    done = run_python("import sys, apf_mj\n"
                      "print('mujoco' in sys.modules, 'numpy' in sys.modules)\n"
                      "apf_mj.simulate\n"
                      "print('mujoco' in sys.modules, callable(apf_mj.simulate))")
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "False", "True", "True"]


def test_an_unknown_name_of_the_package_is_an_attribute_error():
    done = run_python("import apf_mj\napf_mj.no_such_name")
    assert done.returncode != 0 and "has no attribute 'no_such_name'" in done.stderr


def test_ctrl_c_while_starting_is_one_line_and_exit_130():
    done = run_python(FAKE_SLOW_IMPORT.format(reason=""))
    assert done.returncode == 130
    assert done.stderr.strip() == "apf-mj: interrupted while starting"


def test_sigterm_while_starting_is_one_line_and_exit_143():
    done = run_python(FAKE_SLOW_IMPORT.format(reason="SIGTERM"))
    assert done.returncode == 143
    assert done.stderr.strip() == "apf-mj: terminated while starting"
