"""The one TOML writer: what it writes reads back as the same value, for scene files and sweep overrides alike.

Scene files and sweeps once had writers of their own, which differed: the
sweep's wrote strings as JSON (a character beyond the Basic Multilingual Plane
as a surrogate pair and DEL unescaped, both refused by TOML) and refused
tuples.  The cases below are those where they differed, and the sweep path
that used the JSON writer.
"""
import math
import tomllib

import astropy.units as u
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from diskjet.scenes.toml import document_to_toml, toml_key, toml_string, toml_value
from diskjet.sweep import parse_sweep


def read_back(text):
    return tomllib.loads(f"v = {text}")["v"]


@pytest.mark.parametrize("value", ["jet \U0001F680", "\x7f", "tab\there", "quote \" and \\", "é ü 中",
                                   "\x00\x1f", ""])
def test_strings_read_back_unchanged(value):
    # JSON wrote U+1F680 as the surrogate pair \ud83d\ude80 and DEL raw: TOML refuses both
    assert read_back(toml_value(value)) == value
    assert toml_string(value) == toml_value(value)


def test_tuples_lists_and_numpy_scalars():
    assert read_back(toml_value((1, 2.5, "a"))) == [1, 2.5, "a"]
    assert read_back(toml_value([True, [1, 2]])) == [True, [1, 2]]
    # repr() of a NumPy scalar is "np.float64(0.1)", which is no TOML
    assert toml_value(np.float64(0.1)) == "0.1" and toml_value(np.int64(3)) == "3" and toml_value(np.bool_(1)) == "true"
    assert read_back(toml_value(np.float32(0.5))) == 0.5


@pytest.mark.parametrize("value", [0.1, -0.0, 1e-300, 5e-324, 1.7976931348623157e308, math.inf, -math.inf, 2.0 / 3.0])
def test_floats_read_back_to_the_last_bit(value):
    back = read_back(toml_value(value))
    assert back == value and math.copysign(1.0, back) == math.copysign(1.0, value)
    assert math.isnan(read_back(toml_value(math.nan)))


def test_quantities_are_written_as_quantity_strings():
    text = toml_value(-2.5 * u.mG)
    assert text == '"-2.5 mG"'
    back = u.Quantity(read_back(text))
    assert back.unit == u.mG and back.value == -2.5


@pytest.mark.parametrize("value", [None, {"a": 1}, object()])
def test_values_toml_cannot_hold_are_refused_by_name(value):
    with pytest.raises(ValueError, match="cannot write"):
        toml_value(value)


def test_documents_quote_keys_that_are_not_bare():
    text = document_to_toml({"scene": "x", "run": {"t_end": "1 s", "odd key": 1}}, header="first\nsecond")
    assert text.startswith("# first\n# second\n")
    assert toml_key("odd key") == '"odd key"' and toml_key("t_end") == "t_end"
    assert tomllib.loads(text) == {"scene": "x", "run": {"t_end": "1 s", "odd key": 1}}


scalars = st.one_of(st.booleans(), st.integers(-2 ** 63, 2 ** 63 - 1), st.floats(allow_nan=False), st.text())


@settings(max_examples=200, deadline=None)
@given(st.one_of(scalars, st.lists(scalars, max_size=4)))
def test_any_value_reads_back_as_itself(value):
    assert read_back(toml_value(value)) == value


def test_a_sweep_title_beyond_the_basic_plane_reaches_its_runs():
    # [set] values travel to the runs as key=value overrides written by the same writer
    sweep = parse_sweep({"scene": "shock_tube", "set": {"title": "Sod \U0001F680\x7f", "n_x": 8},
                         "vary": {"gamma": {"values": [1.4, 5.0 / 3.0]}}})
    scenes = [sweep.scene(run) for run in sweep.runs]
    assert [s.title for s in scenes] == ["Sod \U0001F680\x7f"] * 2
    assert [s.parameters["gamma"] for s in scenes] == [1.4, 5.0 / 3.0]
