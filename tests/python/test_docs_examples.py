"""Every command example in README.md and docs/ runs as written, or is covered by a test that runs it.

- Every ``flexjoint`` example parses with the real command line, and its scenario with its ``--set``
  items and ``--set-file`` overlays loads (a setting the scenario refuses, such as a window outside
  the run, fails here), before anything runs.
- Every synopsis names only options that exist; every ``fj-drive`` option named is in its ``--help``.
- Every other program an example calls exists on this machine (tools/setup.sh installs them); the
  flashing commands need a board, so only their programs and openocd's configurations are checked.
- The cheap examples run (``params``, ``busload``, ``sim``), from an empty folder, and succeed.
- Every other command an example uses is run by the test named in ``COVERED_BY``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from docs_examples import ROOT, Example, all_examples
from flexjoint.cli import build_parser
from flexjoint.runs import hil
from flexjoint.runs.scenario import load

EXAMPLES = all_examples()
FLEXJOINT = [e for e in EXAMPLES if e.program == "flexjoint" and not e.is_mention]
RUNNABLE = [e for e in FLEXJOINT if not e.synopsis]

CHEAP = {"params", "busload", "sim"}
"""Commands whose examples this test runs as written (a few seconds each)."""

COVERED_BY = {
    "hil": ("test_hil.py", 'flexjoint("hil"'),
    "emulate": ("emulate_checks.py", '"emulate"'),
    "compare": ("test_compare.py", "compare.run"),
    "campaign": ("test_campaign.py", '"campaign"'),
    "tune": ("test_tune.py", '"tune"'),
    "bench": ("test_bench.py", "bench.measure"),
    "hil-bench": ("test_hil.py", 'flexjoint("hil-bench"'),
    "report": ("test_lcm.py", '["report"'),
    "bridge": ("test_bridge.py", '"bridge"'),
    "monitor": ("test_lcm.py", "lcm_monitor.Monitor"),
    "lcm-spy": ("test_lcm.py", "lcm_spy"),
    "vcan-run": ("test_vcan_run.py", '"vcan-run"'),
    "drive": ("test_drive_tool.py", '"drive"'),
    "decode": ("test_decode.py", '"decode"'),
    "pil": ("test_pil.py", '"pil"'),
}
"""The other commands: the test file that runs each (with arguments of its own), and what in it does."""

OPENOCD_SCRIPTS = Path("/usr/share/openocd/scripts")
"""Where Debian's openocd keeps the -f configurations the flashing instructions name."""


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert name in sub.choices, f"no such command: flexjoint {name}"
    return sub.choices[name]


def _parse(example: Example) -> argparse.Namespace:
    try:
        args, extra = build_parser().parse_known_args(list(example.words[1:]))
    except SystemExit as stop:
        raise AssertionError(f"{example.where}: does not parse (exit {stop.code})") from None
    assert not extra or getattr(args, "takes_any", False), f"{example.where}: unrecognised {extra}"
    return args


def _ids(examples: list[Example]) -> list[str]:
    return [e.where[:90] for e in examples]


def _names_options_only(example: Example) -> bool:
    """``flexjoint hil --lcm`` in prose: the command and a flag, without the arguments it requires."""
    if not example.inline or len(example.words) < 3 or not example.words[2].startswith("-"):
        return False
    sub = _subparser(example.words[1])
    return any(not a.option_strings and a.required for a in sub._actions if a.nargs != argparse.REMAINDER)


@pytest.mark.parametrize("example", RUNNABLE, ids=_ids(RUNNABLE))
def test_flexjoint_example_parses_and_its_scenario_loads(example: Example) -> None:
    if _names_options_only(example):
        known = {s for action in _subparser(example.words[1])._actions for s in action.option_strings}
        assert {w for w in example.words[2:] if w.startswith("--")} <= known, f"{example.where}: no such option"
        return
    args = _parse(example)
    if hasattr(args, "scenario") and hasattr(args, "overrides"):
        # an overlay under out/ is what an earlier example of the same page wrote (a tune's best.toml)
        overlays = [o for o in args.overlays if not (o.startswith("out/") and not (ROOT / o).exists())]
        load(args.scenario, args.overrides, overlays)


SYNOPSES = [e for e in FLEXJOINT if e.synopsis and e.words[1].islower()]


@pytest.mark.parametrize("example", SYNOPSES, ids=_ids(SYNOPSES))
def test_synopsis_names_real_options(example: Example) -> None:
    known = {s for action in _subparser(example.words[1])._actions for s in action.option_strings}
    named = {w.strip("[]|").split("=")[0] for w in example.words[2:] if w.strip("[]|").startswith("--")}
    assert named <= known, f"{example.where}: no such option {sorted(named - known)}"


def test_fj_drive_options_named_in_the_docs_exist() -> None:
    named = {w.split("=")[0].strip("[]") for e in EXAMPLES if e.program == "fj-drive" for w in e.words[1:]}
    named = {w for w in named if w.startswith("--")}
    assert named, "the docs name fj-drive's options"
    shown = subprocess.run([str(hil.drive_binary()), "--help"], capture_output=True, text=True, timeout=30)
    missing = sorted(w for w in named if w not in shown.stdout + shown.stderr)
    assert not missing, f"fj-drive --help does not know {missing}"


def _found(program: str, page: Path) -> bool:
    if "/" in program:  # a path in the repository, from its root or from the page's folder
        return (ROOT / program).exists() or (page.parent / program).exists()
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    return shutil.which(program, path=path) is not None


OTHERS = [
    e
    for e in EXAMPLES
    if e.program not in ("flexjoint", "fj-drive") and not e.program.startswith("build/") and e.program != "tools/"
]


@pytest.mark.parametrize("example", OTHERS, ids=_ids(OTHERS))
def test_every_other_program_exists(example: Example) -> None:
    assert _found(example.program, example.path), f"{example.where}: {example.program} is not on this machine"
    if example.program == "openocd":  # it flashes a board (none here): its configurations at least exist
        configs = [example.words[i + 1] for i, w in enumerate(example.words[:-1]) if w == "-f"]
        assert configs and all((OPENOCD_SCRIPTS / c).is_file() for c in configs), f"{example.where}: {configs}"


CHEAP_RUNS = [
    e
    for e in RUNNABLE
    if e.words[1] in CHEAP and not any(w.startswith("out/") for w in e.words)  # no output of another example
]


@pytest.mark.slow
@pytest.mark.parametrize("example", CHEAP_RUNS, ids=_ids(CHEAP_RUNS))
def test_cheap_example_runs_as_written(example: Example, tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "flexjoint", *example.words[1:], *(["--no-progress"] if example.words[1] == "sim" else [])],
        cwd=tmp_path,  # its out/ folder goes here
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, f"{example.where}: exit {done.returncode}\n{done.stdout[-2000:]}{done.stderr[-2000:]}"


def test_every_other_command_is_run_by_a_test() -> None:
    used = {e.words[1] for e in FLEXJOINT if len(e.words) > 1 and e.words[1].islower()}
    for command in sorted(used - CHEAP):
        assert command in COVERED_BY, f"flexjoint {command} appears in the docs but no test is named for it"
        name, marker = COVERED_BY[command]
        test = Path(__file__).parent / name
        assert test.exists(), f"{name} (for flexjoint {command}) does not exist"
        assert marker in test.read_text(), f"{name} never runs flexjoint {command} ({marker!r} not in it)"


def test_the_reader_finds_the_examples() -> None:
    """The reader itself: README's first commands, a synopsis over several lines, an inline example."""
    where = {(e.path.name, e.words[:3]) for e in EXAMPLES}
    assert ("README.md", (".venv/bin/flexjoint", "hil", "lab")) in where
    assert ("README.md", ("tools/test.sh",)) in where
    tune = next(e for e in EXAMPLES if e.synopsis and e.words[:2] == ("flexjoint", "tune") and "[--w-step" in e.words)
    assert "[--storage" in tune.words  # the third line of that synopsis
    assert any(e.inline and e.words[:3] == ("flexjoint", "sim", "lab") for e in EXAMPLES)
