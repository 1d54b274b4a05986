"""``--out`` never deletes what flexjoint did not write (docs/outputs.md, issue 14 part 3): a run
folder carries the ``.flexjoint-run`` marker; an existing folder is replaced only when it carries one
or is empty, else the command refuses with one line and exit 2 before anything runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flexjoint import cli
from flexjoint.runs import outputs

SHORT = [
    "--no-progress",
    "--set",
    "scenario.duration_s=0.3",
    "--set",
    "scenario.window_start_s=0",
    "--set",
    "scenario.window_end_s=0.3",
]


def _foreign(tmp_path: Path) -> Path:
    """``mkdir -p v/sub; echo x > v/sub/f``: a folder that is not a run's."""
    v = tmp_path / "v"
    (v / "sub").mkdir(parents=True)
    (v / "sub" / "f").write_text("x\n")
    return v


def _siblings(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.parent.iterdir() if p.name != folder.name and folder.name in p.name)


def test_sim_refuses_a_folder_it_did_not_write_and_keeps_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    v = _foreign(tmp_path)
    assert cli.main(["sim", "lab", "--out", str(v), *SHORT]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexjoint: error: --out ") and err.count("\n") == 1 and "not written by flexjoint" in err, err
    assert (v / "sub" / "f").read_text() == "x\n"
    assert _siblings(v) == []


def test_sim_writes_the_marker_and_replaces_its_own_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert cli.main(["sim", "lab", "--out", str(out), *SHORT]) == 0
    marker = json.loads((out / outputs.MARKER).read_text())
    assert marker["written_by"] == "flexjoint" and marker["command"][:2] == ["flexjoint", "sim"]
    (out / "stale.txt").write_text("from the first run\n")
    assert cli.main(["sim", "lab", "--out", str(out), *SHORT]) == 0  # ours: replaced as a whole
    assert not (out / "stale.txt").exists() and (out / "summary.json").exists()
    assert _siblings(out) == []


def test_an_empty_folder_is_replaced(tmp_path: Path) -> None:
    out = tmp_path / "empty"
    out.mkdir()
    with outputs.atomic_dir(out) as tmp:
        (tmp / "a").write_text("1")
    assert (out / "a").read_text() == "1" and (out / outputs.MARKER).is_file()


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p.write_text("a file\n"), "is a file, not a folder"),
        (lambda p: None, "cannot write in /proc"),
    ],
    ids=["file", "proc"],
)
def test_out_at_a_file_or_under_proc_is_refused(tmp_path: Path, make, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "f" if message.startswith("is a file") else Path("/proc/flexjoint-out")
    make(target)
    assert cli.main(["sim", "lab", "--out", str(target), *SHORT]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err, err
    if target.parent == tmp_path:
        assert target.read_text() == "a file\n"


def test_a_folder_that_appears_during_the_run_is_not_replaced(tmp_path: Path) -> None:
    out = tmp_path / "late"
    with pytest.raises(outputs.OutputError, match="not written by flexjoint"):
        with outputs.atomic_dir(out) as tmp:
            (tmp / "a").write_text("1")
            (out / "theirs").mkdir(parents=True)  # someone else took the name meanwhile
    assert (out / "theirs").is_dir() and not (out / "a").exists()
    assert _siblings(out) == []


def test_claim_dir_marks_a_folder_written_in_place_and_refuses_a_foreign_one(tmp_path: Path) -> None:
    study = outputs.claim_dir(tmp_path / "tune")
    assert (study / outputs.MARKER).is_file()
    (study / "study.db").write_text("trials")
    assert outputs.claim_dir(study) == study and (study / "study.db").read_text() == "trials"
    with pytest.raises(outputs.OutputError, match="not written by flexjoint"):
        outputs.claim_dir(_foreign(tmp_path))


@pytest.mark.parametrize("command", ["campaign", "compare", "tune"])
def test_commands_that_write_folders_refuse_a_foreign_one_before_running(
    tmp_path: Path, command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    v = _foreign(tmp_path)
    assert cli.main([command, "lab", "--out", str(v), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not written by flexjoint" in err, err
    assert (v / "sub" / "f").read_text() == "x\n"


def test_report_refuses_a_foreign_out_before_reading_the_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    v = _foreign(tmp_path)
    assert cli.main(["report", str(tmp_path / "missing.lcm"), "--out", str(v)]) == 2
    assert "not written by flexjoint" in capsys.readouterr().err
    assert (v / "sub" / "f").exists()
