import pytest

from apf_mj.cli.main import main
from apf_mj.errors import InputError
from apf_mj.nav.methods import Settings
from apf_mj.profiles import load_profile, shipped_profiles


def test_shipped_barn_profile_loads_and_changes_settings():
    assert "barn" in shipped_profiles()
    settings = load_profile("barn")
    assert settings.values() != Settings().values()
    assert settings.body.circle_fraction == 0.0
    assert settings.heading.cruise_speed > Settings().heading.cruise_speed
    # BARN's unknown is the shadows of posts: costed as the open there, dearer elsewhere.
    assert settings.escape.unknown_weight == 0.0 < Settings().escape.unknown_weight


def test_profile_file_then_set_on_top(tmp_path, capsys):
    profile = tmp_path / "mine.toml"
    profile.write_text("[settings]\neta = 1.5\ncruise_speed = 0.4\n")
    code = main(["run", "--world", "empty", "--no-record", "--json", "--profile", str(profile),
                 "--set", "eta=1.0"])
    assert code == 0
    import json

    record = json.loads(capsys.readouterr().out)
    assert record["settings"]["eta"] == 1.0 and record["settings"]["cruise_speed"] == 0.4


@pytest.mark.parametrize("text, message", [
    ("[settings]\nwarp = 9\n", "unknown parameter 'warp'"),
    ("[settings]\neta = -2\n", "eta must be > 0"),
    ("[settings\neta = 1\n", "not valid TOML"),
    ("[settings]\neta = true\n", "eta must be a number, got True"),  # not taken as 1
    (b"[settings]\neta = 1.0 # \xff\n", "not UTF-8 text"),
    ("x = " + "[" * 100000 + "]" * 100000 + "\n", "nested too deeply"),
])
def test_bad_profiles_are_refused(tmp_path, text, message):
    profile = tmp_path / "bad.toml"
    if isinstance(text, bytes):
        profile.write_bytes(text)
    else:
        profile.write_text(text)
    with pytest.raises(InputError, match=message):
        load_profile(str(profile))


def test_unknown_profile_name(capsys):
    assert main(["run", "--profile", "nosuch", "--no-record"]) == 2
    from apf_mj.profiles import shipped_profiles

    names = ", ".join(shipped_profiles())
    assert "barn" in names
    assert f"no shipped profile of that name (shipped: {names})" in capsys.readouterr().err
