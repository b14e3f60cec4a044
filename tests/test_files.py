"""Result files: atomic writes, corrupt files refused, saved settings checked."""

import os

import pytest

from jaxtransport.config import ConfigError
from jaxtransport.files import atomic_write, check_settings, read_json, write_json


def test_atomic_write_replaces_whole_and_leaves_no_temporary(tmp_path):
    p = str(tmp_path / "a.json")
    write_json(p, {"x": 1})
    atomic_write(p, b'{"x": 2}\n')
    assert read_json(p) == {"x": 2}
    assert os.listdir(tmp_path) == ["a.json"]


def test_missing_and_corrupt_json_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        read_json(str(tmp_path / "none.json"))
    (tmp_path / "bad.json").write_text('{"x": ')
    with pytest.raises(ConfigError, match="corrupt"):
        read_json(str(tmp_path / "bad.json"))


def test_check_settings_names_the_keys_that_differ():
    settings = {"trials": 10, "seed": 1, "groups": [3, 4]}
    check_settings({**settings, "rows": []}, settings, "the screen s", "use another --out")  # extra keys: fine
    with pytest.raises(ConfigError) as e:
        check_settings({**settings, "trials": 5, "groups": [3]}, settings, "the screen s", "use another --out")
    msg = str(e.value)
    assert msg.startswith("the screen s holds a result with other settings")
    assert "trials 5 there, 10 here" in msg and "groups [3] there, [3, 4] here" in msg and "seed" not in msg
    assert msg.endswith("; use another --out")
    with pytest.raises(ConfigError, match="missing"):  # a key the saved result lacks differs too
        check_settings({"trials": 10, "seed": 1}, {**settings, "missing": 1}, "x", "y")
    with pytest.raises(ConfigError, match="not a result of this kind"):
        check_settings([1, 2], settings, "x", "y")


def test_csv_quotes_a_field_with_a_comma(tmp_path):
    import csv

    from jaxtransport.files import write_csv

    p = str(tmp_path / "t.csv")
    write_csv(p, ["object", "rate"], [["box:0.3,0.06", 0.123456789], ["disc:0.1", 1]])
    assert open(p).read() == 'object,rate\n"box:0.3,0.06",0.123457\ndisc:0.1,1\n'
    assert list(csv.reader(open(p)))[1] == ["box:0.3,0.06", "0.123457"]
