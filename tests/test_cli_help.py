"""``nlhinf --help`` and every command's help read as plain text: no reST markup from docstrings."""

from __future__ import annotations

import re

import pytest

from nlhinf.cli import main

MARKUP = re.compile(r"``|:(class|func|mod|meth|attr|data):`")


COMMANDS = [[], ["reproduce"], ["synthesize"], ["simulate"], ["tune"], ["compare"], ["campaign"]]


@pytest.mark.parametrize("command", COMMANDS)
def test_help_has_no_markup(command, capsys):
    with pytest.raises(SystemExit) as stop:
        main([*command, "--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: nlhinf")
    assert not MARKUP.search(text), MARKUP.search(text)
