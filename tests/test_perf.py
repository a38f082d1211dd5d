"""``apf-mj perf`` reports every case and ratio (its timings are not checked: it is a benchmark)."""

import json

from apf_mj.cli import main


def test_perf_json_has_every_case_and_consistent_ratios(capsys):
    assert main(["perf", "--world", "gnron", "--duration", "2", "--repeats", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for case in ("floor", "naive", "full", "full_recording"):
        figures = result[case]
        assert figures["steps"] > 0 and figures["wall_time"] > 0
        assert figures["steps_per_second"] == figures["steps"] / figures["wall_time"]
    # The floor and the naive case step the same simulated time from the same state.
    assert result["floor"]["steps"] == result["naive"]["steps"] == 1000
    expected = result["full"]["steps_per_second"] / result["floor"]["steps_per_second"]
    assert result["ratio_full_vs_floor"] == expected
    assert result["rays"] == 36 and result["obstacles"] == 3


def test_perf_bad_method(capsys):
    assert main(["perf", "--method", "teleport"]) == 2
    assert "--method: unknown method 'teleport'" in capsys.readouterr().err
