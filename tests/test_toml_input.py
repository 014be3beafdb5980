"""Input files are read defensively and every number is checked: finite, in range, not a boolean."""

import math
import os

import pytest

from taxitest.errors import InputError
from taxitest.toml_input import (
    MAX_NESTING,
    Origin,
    Table,
    check_depth,
    decode_utf8,
    loads_toml,
    nesting_depth,
    read_input_bytes,
    read_toml,
)


def _message(call) -> str:
    with pytest.raises(InputError) as info:
        call()
    text = str(info.value)
    assert "\n" not in text
    return text


def test_a_fifo_is_refused_at_once_without_blocking(tmp_path):
    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)  # opening it for reading would block until a writer came
    assert "not a regular file" in _message(lambda: read_toml(fifo))


def test_devices_and_folders_are_refused(tmp_path):
    assert "not a regular file" in _message(lambda: read_toml("/dev/zero"))
    assert "is a folder" in _message(lambda: read_toml(tmp_path))
    assert "no such file" in _message(lambda: read_toml(tmp_path / "missing.toml"))


def test_size_limit_before_parsing(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * 2000 + "\n")
    assert "2003 bytes is too large" in _message(lambda: read_input_bytes(big, "TOML file", limit=1000))
    assert read_input_bytes(big, limit=5000).startswith(b"# x")


def test_bad_utf8_names_line_and_column(tmp_path):
    assert _message(lambda: decode_utf8(b'a = 1\nname = "\xff"\n', "s.toml")) == (
        "s.toml: line 2, column 9: byte 0xff is not UTF-8; expected UTF-8 text")


def test_nesting_is_measured_outside_strings_and_comments():
    assert nesting_depth('a = [[1], [2]]\n[[obstacles]]\nx = {y = {z = [1]}}') == 3
    assert nesting_depth('s = "[[[[[[" # [[[[[[[\nt = \'{{{{\'\nu = """[[[\n[[["""\nv = "\\"[[["') == 0
    assert nesting_depth("a = [" * 5) == 5


@pytest.mark.parametrize("text", ["v = " + "[" * 200 + "]" * 200, "v = " + "{a = " * 200 + "1" + "}" * 200,
                                  "v" + ".v" * 200 + " = 1"])
def test_deep_nesting_is_one_line_not_a_recursion_error(text):
    assert f"expected at most {MAX_NESTING}" in _message(lambda: loads_toml(text, "s.toml"))


def test_depth_check_needs_no_recursion():
    deep = value = {}
    for _ in range(100_000):
        value["a"] = {}
        value = value["a"]
    assert "nest more than" in _message(lambda: check_depth(deep, "x"))


@pytest.mark.parametrize("value, words", [
    (math.nan, "nan is not a number"), (math.inf, "inf is not finite"), (-math.inf, "-inf is not finite"),
    (True, "got a boolean"), ("3", "got a string"), (1e300, "out of range"), (-1.0, "out of range"),
])
def test_numbers_are_finite_bounded_and_never_booleans(value, words):
    table = Table({"k": value}, "s.toml", "sec")
    message = _message(lambda: table.take("k", float, low=0.0, high=10.0))
    assert message.startswith("s.toml: key sec.k: ") and words in message


def test_infinity_only_where_a_key_documents_it():
    table = Table({"k": math.inf}, "s.toml")
    assert table.take("k", float, low=0.0, infinite="no limit") == math.inf
    assert "not finite" in _message(lambda: Table({"k": -math.inf}, "s").take("k", float, infinite="no limit"))
    assert "nan" in _message(lambda: Table({"k": math.nan}, "s").take("k", float, infinite="no limit"))


def test_integers_refuse_floats_and_booleans():
    assert "integer" in _message(lambda: Table({"n": 2.0}, "s").take("n", int, low=0, high=9))
    assert "boolean" in _message(lambda: Table({"n": False}, "s").take("n", int, low=0, high=9))
    assert "out of range" in _message(lambda: Table({"n": 2**70}, "s").take("n", int, low=0, high=9))


def test_number_lists_are_checked_element_by_element():
    table = Table({"q": [1.0, True, 3.0]}, "s.toml", "controller")
    assert "key controller.q[1]: expected a number, got a boolean" in _message(lambda: table.take_numbers("q", 3))
    table = Table({"q": [1.0, 2.0]}, "s.toml")
    assert "expected 3 numbers" in _message(lambda: table.take_numbers("q", 3))


def test_strings_refuse_control_characters_and_great_lengths():
    assert "control character" in _message(lambda: Table({"s": "a\x00b"}, "s").take("s", str))
    assert "too long" in _message(lambda: Table({"s": "x" * 50}, "s").take("s", str, max_chars=10))
    assert Table({"s": "two\nlines\tok"}, "s").take("s", str) == "two\nlines\tok"


def test_errors_blame_the_set_flag_that_gave_the_key():
    origin = Origin("s.toml", (("controller.horizon", "controller.horizon=abc"), ("obstacles", "obstacles=[1]")))
    assert origin.of("controller.horizon") == "--set controller.horizon=abc"
    assert origin.of("obstacles[0].xy") == "--set obstacles=[1]"
    assert origin.of("controller.w") == "s.toml"
    table = Table({"horizon": "abc"}, origin, "controller")
    message = _message(lambda: table.take("horizon", int))
    assert message.startswith("--set controller.horizon=abc: key controller.horizon")
