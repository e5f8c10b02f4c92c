"""The settings mechanism: fields declared once, checked on every construction, read from TOML, written
back, turned into command-line options that convert units and check ranges."""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import pytest

from steadystep.core.errors import ConfigError, InvalidParameter
from steadystep.core.settings import Settings, add_options, markdown_table, options_given, setting
from steadystep.core.validate import check_choice, check_int, check_number, is_finite_number, is_int


@dataclass(frozen=True)
class Box(Settings):
    TABLE = "box"
    height: float = setting(
        0.004, "thickness", unit="m", minimum=0.0, maximum=0.05, cli="--height-mm", cli_scale=1e-3,
        cli_unit="mm", group="g",
    )  # fmt: skip
    count: int = setting(3, "how many", minimum=1, cli="--count", group="g")
    colour: str = setting("red", "colour", choices=("red", "blue"), cli="--colour", group="g")
    widths: tuple[int, ...] = setting((1, 2), "widths", check=lambda v: all(w > 0 for w in v), demand="> 0")
    limit: int | None = setting(None, "optional limit", minimum=1)
    shift: tuple[float, float] = setting((0.0, 0.0), "a pair", minimum=-1.0, maximum=1.0)
    hidden: bool = setting(False, "a flag with no option")

    def check(self) -> None:
        if self.colour == "blue" and self.count > 5:
            raise ConfigError(type(self).__name__, "count", self.count, "at most 5 blue boxes")


def test_values_are_normalised_and_checked():
    box = Box(height=0, widths=[3, 4], shift=[0, 1])
    assert isinstance(box.height, float) and box.widths == (3, 4) and box.shift == (0.0, 1.0)
    for changes, needle in (
        ({"height": "4"}, "height='4': must be a finite number, not str"),
        ({"height": float("nan")}, "must be a finite number"),
        ({"height": 0.1}, r"must be in \[0, 0.05\]"),
        ({"count": 1.0}, "count=1.0: must be an integer, not float"),
        ({"count": True}, "must be an integer, not bool"),
        ({"count": 0}, "must be >= 1"),
        ({"colour": "green"}, "must be one of red, blue"),
        ({"widths": [0]}, "widths=\\[0\\]: > 0"),
        ({"limit": 0}, "must be >= 1"),
        ({"shift": [0.0, 2.0]}, r"must be in \[-1, 1\]"),
        ({"shift": [0.0]}, "must be a list of two finite numbers"),
        ({"hidden": 1}, "must be true or false"),
    ):
        with pytest.raises(ConfigError, match=f"^Box: {needle}" if needle.startswith("height=") else needle):
            Box(**changes)
    assert Box(limit=None).limit is None and Box(limit=4).limit == 4


def test_sources_and_rules_across_fields(tmp_path):
    with pytest.raises(ConfigError, match=r"^f.toml \[box\]: count=9: at most 5 blue boxes$"):
        Box.from_dict({"colour": "blue", "count": 9}, "f.toml [box]")
    with pytest.raises(
        ConfigError, match=r"^Box.replace: hieght=1: unknown field \(did you mean 'height'\?\)$"
    ):
        Box().replace(hieght=1)
    with pytest.raises(ConfigError, match="unknown field; known fields: height, count"):
        Box.from_dict({"zzz": 1})
    with pytest.raises(ConfigError) as info:
        Box.from_dict({"count": 0}, "src")
    err = info.value
    assert isinstance(err, InvalidParameter) and (err.source, err.field, err.value) == ("src", "count", 0)


def test_toml_round_trip(tmp_path):
    box = Box(height=0.002, widths=(5,), limit=7, shift=(0.5, -0.25), hidden=True)
    path = tmp_path / "b.toml"
    path.write_text(box.to_toml("a comment") + "[other]\nx = 1\n")
    assert Box.load(path) == box
    path.write_text("box = 3\n")
    with pytest.raises(ConfigError, match="box=3: must be a table"):
        Box.load(path)
    path.write_text("[other]\n")
    assert Box.load(path) == Box()
    assert Box(count=4).changed() == {"count": 4}


def test_command_line_options_convert_units_and_check_ranges(capsys):
    parser = argparse.ArgumentParser(prog="p")
    add_options(parser, Box, ("g",), base="the file's")
    args = parser.parse_args(["--height-mm", "3", "--colour", "blue"])
    assert options_given(args, Box, ("g",)) == {"height": 3 / 1000.0, "colour": "blue"}
    assert options_given(parser.parse_args([]), Box, ("g",)) == {}
    for argv, needle in (
        (["--height-mm", "60"], "--height-mm: 60: must be in [0, 50]"),
        (["--height-mm", "inf"], "'inf' is not a finite number"),
        (["--count", "0"], "--count: 0: must be >= 1"),
        (["--count", "x"], "'x' is not an integer"),
        (["--colour", "green"], "invalid choice: 'green'"),
    ):
        with pytest.raises(SystemExit):
            parser.parse_args(argv)
        assert needle in capsys.readouterr().err
    text = parser.format_help()
    assert "thickness, mm (default: the file's, else 4)" in text and "--hidden" not in text


def test_markdown_table_lists_every_field():
    table = markdown_table(Box)
    assert table.count("\n") == 1 + 7 and "| `height` | 0.004 | m | --height-mm | thickness |" in table


def test_validators():
    assert is_int(3) and not is_int(True) and not is_int(3.0)
    assert is_finite_number(2.5) and not is_finite_number(float("inf")) and not is_finite_number(False)
    assert check_int("n", 4, minimum=1) == 4 and check_number("x", 1, maximum=2) == 1.0
    assert check_choice("c", "a", ("a", "b")) == "a"
    for call, needle in (
        (lambda: check_int("n", 0, minimum=1), "n=0: must be >= 1"),
        (lambda: check_int("n", 2.0), "n=2.0: must be an integer"),
        (lambda: check_number("x", 3, 0, 2), r"x=3: must be within \[0, 2\]"),
        (lambda: check_number("x", 0, positive=True), "x=0: must be > 0"),
        (lambda: check_number("x", "1"), "must be a finite number"),
        (lambda: check_choice("c", "z", ("a", "b")), "c='z': choose from a, b"),
    ):
        with pytest.raises(InvalidParameter, match=needle):
            call()


@dataclass(frozen=True)
class Plain:
    """A frozen dataclass that is not a settings table (like the physics settings of the world)."""

    rate: float = 500.0


@dataclass(frozen=True)
class Crate(Settings):
    TABLE = "crate"
    box: Box = setting(Box(), "the box inside")
    spare: Box | None = setting(None, "a second box, or none")
    plain: Plain = setting(Plain(), "a record that is not a settings table")
    label: str = setting("c", "label")


def test_nested_tables_take_an_instance_or_a_table_and_name_the_nested_field(tmp_path):
    crate = Crate(box={"count": 4}, spare=Box(colour="blue"), plain={"rate": 100.0})
    assert crate.box == Box(count=4) and crate.spare.colour == "blue" and crate.plain == Plain(100.0)
    assert Crate().box is Crate().box  # a frozen default: shared, as safe as a number
    for changes, needle in (
        ({"box": {"count": 0}}, r"^Crate: box.count=0: must be >= 1$"),
        ({"spare": {"colour": "green"}}, r"^Crate: spare.colour='green': must be one of red, blue$"),
        ({"box": {"size": 1}}, r"^Crate: box.size=1: unknown field"),
        ({"box": 3}, r"^Crate: box=3: must be a Box or a table of its fields$"),
        ({"plain": {"speed": 1}}, r"^Crate: plain=\{'speed': 1\}: not the fields of Plain"),
        ({"plain": Box()}, r"must be a Plain or a table of its fields"),
    ):
        with pytest.raises(ConfigError, match=needle):
            Crate(**changes)
    with pytest.raises(ConfigError, match=r"^c.toml \[crate\]: box.height=0.5: must be in"):
        Crate.from_dict({"box": {"height": 0.5}}, "c.toml [crate]")
    assert crate.replace(label="d").box is crate.box  # a copy keeps its nested tables as they are


def test_nested_tables_go_to_toml_and_back(tmp_path):
    crate = Crate(box=Box(count=4, shift=(0.5, 0.0)), spare=Box(), plain=Plain(250.0))
    text = crate.to_toml("a crate")
    assert "[crate.box]\n" in text and "[crate.spare]\n" in text and "[crate.plain]\nrate = 250.0\n" in text
    path = tmp_path / "c.toml"
    path.write_text(text)
    assert Crate.load(path) == crate
    assert Crate().to_dict()["box"] == Box().to_dict() and Crate().to_dict()["spare"] is None
    assert Crate(box={"count": 2}).changed() == {"box": Box(count=2).to_dict()}
