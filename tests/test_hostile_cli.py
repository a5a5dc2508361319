"""Hostile command lines: every mistake is one line with a suggestion, never argparse's usage block."""

import pytest

from fin_designer.cli import main

CASES = {
    "misspelt flag": (["simulate", "--lenght", "3"], r"unrecognized arguments: --lenght 3; did you mean --length\?"),
    "abbreviated flag": (["simulate", "--amplitud", "0.3"], r"unrecognized arguments: --amplitud 0.3; did you mean --amplitude\?"),
    "abbreviated flag with =": (["simulate", "--freq=1"], r"unrecognized arguments: --freq=1; did you mean "
                                                          r"--frequency\? \(flags are never abbreviated\)"),
    # issue 21: a short abbreviation, too far from the flag for a spelling match, is still named
    "short abbreviation": (["pipeline", "--pop", "20"], r"unrecognized arguments: --pop 20; did you mean "
                                                        r"--population\? \(flags are never abbreviated\)"),
    "ambiguous abbreviation": (["simulate", "--s", "Fin2"], r"did you mean [^;]*--solution\b"),
    "misspelt command": (["optimse", "--out", "x"], r"unknown command 'optimse'; did you mean 'optimize'\?"),
    "unknown command": (["zzzz"], r"unknown command 'zzzz'; commands: .*optimize"),
    "bad number": (["simulate", "--length", "abc"], r"argument --length: 'abc' is not a number"),
    "missing value": (["optimize", "--out"], r"argument --out: expected one argument"),
    "missing required": (["optimize"], r"the following arguments are required: --out"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_argument_errors_are_one_line(capsys, case):
    import re

    argv, pattern = CASES[case]
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "usage:" not in err and "Traceback" not in err
    assert re.search(pattern, lines[0]), lines[0]
    assert lines[0].rstrip().endswith("--help`")


def test_optimise_is_an_alias_of_optimize(capsys):
    with pytest.raises(SystemExit) as info:
        main(["optimise", "--help"])
    assert info.value.code == 0
    assert "usage: fin-designer optimize" in capsys.readouterr().out


def test_readme_table_names_the_real_command():
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    assert "| optimize | `fin-designer optimize" in text
