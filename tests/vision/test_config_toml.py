"""Issue 24, item 5: the TOML a user edits is written by a TOML library and reads back as it was written."""

from __future__ import annotations

import math
import tomllib

import pytest

from vision.config import dumps_toml
from vision.errors import SettingsError


@pytest.mark.parametrize("value", ["two\nlines", 'quote " and \\ backslash', "tab\tand \x7f", "ünïcødé", ""])
def test_any_string_round_trips(value):
    assert tomllib.loads(dumps_toml({"note": value, "t": {"name": value}})) == {"note": value, "t": {"name": value}}


@pytest.mark.parametrize("key", ["with space", "dotted.key", "quote\"d", "", "ключ"])
def test_any_key_round_trips(key):
    assert tomllib.loads(dumps_toml({key: 1, "table": {key: [1.5, 2]}})) == {key: 1, "table": {key: [1.5, 2]}}


def test_numbers_and_nesting_round_trip_and_the_comment_stays_a_comment():
    d = {"f": 0.1, "big": 1e300, "neg": -0.0, "i": 3, "b": True, "l": [[1, 2], [3]], "a": {"b": {"c": "d"}}}
    text = dumps_toml(d, comment="first line\n\nthird = 4")
    back = tomllib.loads(text)
    assert back == d and "third" not in back
    nan = tomllib.loads(dumps_toml({"x": math.nan, "y": -math.inf}))
    assert math.isnan(nan["x"]) and nan["y"] == -math.inf


def test_a_value_toml_cannot_hold_is_refused():
    with pytest.raises(SettingsError, match="cannot write NoneType"):
        dumps_toml({"x": None})
