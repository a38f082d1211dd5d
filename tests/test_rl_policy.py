"""A learned policy as a method: loading it, running, recording and benching it like any other."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import apf_mj
from apf_mj.cli.main import main
from apf_mj.errors import InputError, ParameterError
from apf_mj.nav.methods import check_method
from apf_mj.nav.policy import TwistLimits, file_label, observations
from apf_mj.nav.policy_spec import load_policy

POLICY = '''
import numpy as np

def ahead(observation):
    """Turn to the goal, drive when facing it."""
    return np.array([max(observation[-4], 0.0), 2.0 * observation[-3]])

def wrong(observation):
    return "fast"

NOT_A_FUNCTION = 3
'''


@pytest.fixture
def policy_file(tmp_path):
    path = tmp_path / "pilot.py"
    path.write_text(POLICY)
    return path


def test_a_file_function_is_a_policy(policy_file):
    act = load_policy(f"policy:{policy_file}:ahead")
    obs = np.zeros(41, dtype=np.float32)
    obs[-4], obs[-3] = 1.0, 0.25  # the goal straight-ish ahead
    assert act(obs) == pytest.approx([1.0, 0.5])


@pytest.mark.parametrize("spec, message", [
    ("{dir}/missing.py:ahead", "policy '{dir}/missing.py:ahead': file {dir}/missing.py not found"),
    ("{file}:nope", "policy '{file}:nope': {file} has no 'nope'"),
    ("{file}:NOT_A_FUNCTION", "policy '{file}:NOT_A_FUNCTION': {file}:NOT_A_FUNCTION is an "
                              "int, not a function of the observation"),
    ("no_such_module_xyz:act", "module no_such_module_xyz cannot be imported"),
    ("{dir}/model.zip", "policy file {dir}/model.zip: not found"),
    ("justaword", "expected PATH.zip, MODULE:FUNCTION or FILE.py:FUNCTION"),
])
def test_a_policy_that_cannot_load_is_one_clear_line(spec, message, policy_file):
    where = {"dir": policy_file.parent, "file": policy_file}
    with pytest.raises(InputError) as caught:
        load_policy("policy:" + spec.format(**where))
    text = str(caught.value)
    assert message.format(**where) in text and "\n" not in text


def test_method_names_take_policies_without_loading_them():
    assert check_method("policy:nowhere.zip") == "policy:nowhere.zip"
    with pytest.raises(ParameterError, match="unknown method 'policy:'"):
        check_method("policy:")
    assert file_label("policy:logs/ppo/model.zip") == "policy-model"
    assert file_label("policy:examples/clone_expert.py:act") == "policy-act"
    assert file_label("escape") == "escape"


def test_observations_are_scaled_as_documented():
    ranges = np.array([[2.5, np.inf, 7.0]])
    obs = observations(ranges, np.array([5.0, 5.0, 5.0]), np.array([[1.0, 1.0]]),
                       np.array([math.pi / 2]), np.array([[1.0, 3.0]]),
                       np.array([[10.0, -40.0]]), 20.0, 2.0)
    assert obs.dtype == np.float32
    # Ranges over the cutoff, none and beyond it as 1; the goal 2 m dead ahead; the wheels.
    assert obs[0] == pytest.approx([0.5, 1.0, 1.0, 0.5, 1.0, 0.0, 0.5, -1.0], abs=1e-6)


def test_twist_limits_are_the_robots():
    drive = apf_mj.DiffDrive(0.05, 0.3, 20.0, 40.0)
    limits = TwistLimits.of(drive, 2.5)
    assert limits == (pytest.approx(1.0), 2.5)
    assert TwistLimits.of(drive, 100.0).yaw_rate == pytest.approx(2.0 / 0.3)  # a spin's
    assert limits.action(apf_mj.Twist(2.0, -1.25)).tolist() == [1.0, -0.5]


def test_run_a_policy_records_and_reports_it(policy_file, tmp_path, capsys):
    out = tmp_path / "run.mcap"
    method = f"policy:{policy_file}:ahead"
    code = main(["run", "--world", "empty", "--method", method, "--out", str(out), "--json"])
    record = json.loads(capsys.readouterr().out)
    assert code == 0 and record["status"] == "reached" and record["method"] == method
    assert out.stat().st_size > 1000
    code = main(["info", str(out)])
    assert code == 0 and "/robot/pose" in capsys.readouterr().out


def test_run_a_policy_that_answers_nonsense_fails_in_one_line(policy_file, capsys):
    code = main(["run", "--world", "empty", "--method", f"policy:{policy_file}:wrong",
                 "--no-record"])
    err = capsys.readouterr().err
    assert code == 2 and "the policy answered 'fast', not two numbers" in err


def test_bench_scores_a_policy_beside_the_fields(policy_file, tmp_path):
    out = tmp_path / "bench"
    method = f"policy:{policy_file}:ahead"
    code = main(["bench", "--suite", "empty", "--methods", f"modified,{method}", "--jobs", "1",
                 "--out", str(out), "--no-plots"])
    assert code == 0
    with (out / "runs.csv").open() as f:
        rows = {row["method"]: row for row in csv.DictReader(f)}
    assert set(rows) == {"modified", method}
    assert rows[method]["status"] == "reached" and float(rows[method]["path_ratio"]) < 1.2
    assert method in (out / "report.md").read_text()


def test_run_bench_runs_a_policy(policy_file):
    method = f"policy:{policy_file}:ahead"
    records = apf_mj.run_bench(["empty"], [method, "modified"], time_limit=60.0)
    assert [r.method for r in records] == [method, "modified"]
    assert records[0].reached
    with pytest.raises(ParameterError, match="methods: unknown 'policy:'"):
        apf_mj.run_bench(["empty"], ["policy:"])


SB3_CHECK = """
import sys
import gymnasium
import numpy as np
from stable_baselines3 import PPO

import apf_mj
import apf_mj.rl
from apf_mj.nav.policy_spec import load_policy

path = sys.argv[1]
env = gymnasium.make("apf_mj/Navigate-v0", world="empty", expert=None)
model = PPO("MlpPolicy", env, n_steps=64, batch_size=32, device="cpu", seed=0)
model.save(path)
act = load_policy("policy:" + path)
obs, _ = env.reset(seed=0)
want, _ = model.predict(obs, deterministic=True)
assert np.allclose(act(obs), want)
outcome = apf_mj.simulate(world="empty", method="policy:" + path,
                          config=apf_mj.RunConfig(time_limit=2.0))
assert outcome.iterations == 101, outcome  # 2 s at 50 Hz, and the update that ends it
print("ok")
"""


def test_a_stable_baselines3_zip_is_a_policy(tmp_path):
    pytest.importorskip("stable_baselines3", reason="the rl-train extra is not installed")
    pytest.importorskip("gymnasium", reason="the rl extra is not installed")
    import subprocess
    import sys

    # In a process of its own: PyTorch's first optimiser imports Triton, which can crash a
    # process that has already loaded the other tests' libraries (OpenGL among them).
    done = subprocess.run([sys.executable, "-c", SB3_CHECK, str(tmp_path / "model.zip")],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and done.stdout.strip().endswith("ok"), done.stderr[-2000:]
