"""Every Python command takes the options of its CLI command (`declash COMMAND --help`), as
keywords with '-' as '_', and the CLI's defaults; an option added to one side only fails here.
The `cli` fixture (conftest.py: DECLASH_CLI, set by ctest) fails under CI=true if the binary is absent."""
import inspect
import re
import subprocess

import pytest

import declash

# The one list of what a side has that the other has not, with the reason. Aliases of a CLI
# option (check's --json for --report) are not listed: only an option's first long name counts.
CLI_ONLY = {
    "vesicle": {
        "quiet": "progress and summary printing",
        "profile": "prints stage times (the report has them)",
        "plan_only": "prints the plan; Python returns a built vesicle",
        "backend": "the module is built without the GPU backend",
    },
    "resolve": {"quiet": "progress printing"},
    "check": {},
    "pack": {"quiet": "progress and notes printing"},
    "bilayer": {"quiet": "progress and notes printing",
                "top": "GROMACS output (-o OUT.gro) is written by the command line only",
                "gromacs_top": "GROMACS output (-o OUT.gro) is written by the command line only"},
}
PYTHON_ONLY = {
    "vesicle": {"return_report": "chooses the return value"},
    "resolve": {"structure_or_path": "the CLI's positional input (or a gemmi.Structure)"},
    "check": {"structure_or_path": "the CLI's positional file (or a gemmi.Structure)"},
    "pack": {"input": "the CLI's positional input (or the input text)"},
    "bilayer": {},
}
# CLI defaults a Python keyword spells differently (None: not written, unless given).
DIFFERENT_DEFAULT = {("vesicle", "output"), ("bilayer", "output")}


def cli_options(cli, command):
    """{long option name with '_' for '-': its default as --help prints it ('=VALUE'), or None}."""
    run = subprocess.run([cli, command, "--help"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    options = {}
    for line in run.stdout.splitlines():
        line = line.strip()
        if not line.startswith("-"):
            continue
        spec = re.split(r"\s{2,}", line)[0]  # names and type, before the description
        names = spec.split(" ")[0].split(",")
        longs = [n[2:] for n in names if n.startswith("--")]
        if not longs or longs[0] == "help":
            continue
        default = re.search(r"=([^\s]+)$", spec)
        options[longs[0].replace("-", "_")] = default.group(1) if default else None
    assert options, f"no options parsed from `{command} --help`:\n{run.stdout}"
    return options


def python_keywords(command):
    return inspect.signature(getattr(declash, command)).parameters


@pytest.mark.parametrize("command", sorted(CLI_ONLY))
def test_python_takes_every_cli_option(cli, command):
    cli_names = set(cli_options(cli, command))
    python = set(python_keywords(command))
    missing_in_python = cli_names - python - set(CLI_ONLY[command])
    missing_in_cli = python - cli_names - set(PYTHON_ONLY[command])
    assert not missing_in_python, f"declash {command} options without a Python keyword: {sorted(missing_in_python)}"
    assert not missing_in_cli, f"declash.{command} keywords without a CLI option: {sorted(missing_in_cli)}"
    # The exclusions are still true (an excluded name that now exists on both sides is stale).
    assert not (set(CLI_ONLY[command]) & python), "listed as CLI-only but Python has it"
    assert set(CLI_ONLY[command]) <= cli_names, f"listed as CLI-only but `{command} --help` lacks it"
    assert not (set(PYTHON_ONLY[command]) & cli_names) and set(PYTHON_ONLY[command]) <= python


@pytest.mark.parametrize("command", sorted(CLI_ONLY))
def test_python_defaults_are_the_cli_defaults(cli, command):
    """A keyword whose Python default is not None has the default `--help` prints."""
    defaults = cli_options(cli, command)
    compared = 0
    for name, parameter in python_keywords(command).items():
        cli_default = defaults.get(name)
        if cli_default is None or parameter.default is None or (command, name) in DIFFERENT_DEFAULT:
            continue
        py = parameter.default
        if isinstance(py, (bool, str)):
            assert str(py) == cli_default, (name, py, cli_default)
        else:
            assert float(py) == float(cli_default), (name, py, cli_default)
        compared += 1
    assert compared > 0, f"no default of declash {command} compared"


def test_exclusions_name_real_commands():
    assert set(CLI_ONLY) == set(PYTHON_ONLY) == {"vesicle", "resolve", "check", "pack", "bilayer"}
