"""Every command's --help, and the scenario list, at 80 columns: names wrap, none is cut."""

from __future__ import annotations

import pytest
import typer
from typer.core import TyperOption
from typer.testing import CliRunner

from fixdrive_core.cli import app as fixdrive_app
from mudrive.cli import app as mudrive_app
from stlrobust.cli import app as stlrobust_app

APPS = {"stlrobust": stlrobust_app, "mudrive": mudrive_app, "fixdrive": fixdrive_app}


def _commands() -> list[tuple[str, str]]:
    return [(tool, name) for tool, app in APPS.items() for name in typer.main.get_command(app).commands]


@pytest.mark.parametrize(("tool", "command"), _commands())
def test_help_at_80_columns_shows_every_option_name_in_full(tool: str, command: str) -> None:
    app = APPS[tool]
    result = CliRunner().invoke(app, [command, "--help"], terminal_width=80, env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.output
    text = result.output
    assert "…" not in text  # nothing the user must type is cut
    assert "<bool>" not in text  # a flag takes no value
    assert max(len(line) for line in text.splitlines()) <= 80
    cmd = typer.main.get_command(app).commands[command]
    for param in cmd.params:
        if isinstance(param, TyperOption):
            for opt in param.opts + param.secondary_opts:
                assert opt in text, (tool, command, opt)


def test_the_scenario_list_at_80_columns_cuts_no_name() -> None:
    from fixdrive_core.scenarios import names

    result = CliRunner().invoke(fixdrive_app, ["scenarios"], env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.output
    assert "…" not in result.output
    # every name stands whole at the start of its row (never folded, never cut)
    starts = [line.split()[0] for line in result.output.splitlines() if line.strip()]
    for name in names():
        assert name in starts, f"{name} is not shown whole: {result.output}"
