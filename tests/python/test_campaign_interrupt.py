"""An interrupted ``flexjoint campaign`` (issue 14, item 5): Ctrl-C or SIGTERM leaves its folder with the
plants done so far (``completed: false``, the reason, their records in campaign.json and campaign.csv,
no figures), exit status 1, and stops the Dask cluster and every worker process it started."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import psutil
import pytest

from flexjoint import cli
from flexjoint.runs import campaign, scenario, signals

SHORT = ["--set", "scenario.duration_s=1", "--set", "scenario.window_start_s=0.2", "--set", "scenario.window_end_s=1"]
PLANTS = 400
CHUNK = 2
"""Arms of 20 s in tasks of two: still running when the test signals it after the third arm (the arms of a
chunk are stepped together and recorded together, as the task returns)."""

REPORTING = """
import sys
from flexjoint import cli
from flexjoint.runs import campaign
record = campaign._record
def reported(draw, metrics):  # one line per finished plant, so that the test knows when to stop it
    print("plant done", draw.index, flush=True)
    return record(draw, metrics)
campaign._record = reported
sys.exit(cli.main(sys.argv[1:]))
"""
"""``flexjoint`` itself, saying on stdout when each plant's record is made."""


def _records(out: Path) -> tuple[dict[str, Any], list[dict[str, str]]]:
    data = json.loads((out / "campaign.json").read_text())
    with open(out / "campaign.csv", newline="") as f:
        return data, list(csv.DictReader(f))


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signalled_campaign_keeps_its_plants_and_stops_its_cluster(tmp_path: Path, signum: signal.Signals) -> None:
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-c", REPORTING, "campaign", "lab", "--plants", str(PLANTS), "--workers", "2", "--no-progress"]
        + ["--chunk", str(CHUNK), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "TMPDIR": str(tmp)},  # the cluster's scratch space, to see what it leaves
    )
    try:
        assert proc.stdout is not None
        done = 0
        while done < 3:
            line = proc.stdout.readline()
            assert line, f"flexjoint ended before 3 plants: {proc.wait()} {proc.stderr.read() if proc.stderr else ''}"
            done += line.startswith("plant done")
        children = psutil.Process(proc.pid).children(recursive=True)  # the cluster's worker processes
        assert len(children) >= 2
        proc.send_signal(signum)
        screen, err = proc.communicate(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            proc.kill()
    assert proc.returncode == 1, err[-2000:]
    assert "Traceback" not in err
    data, rows = _records(out)
    summary, plants = data["summary"], data["plants"]
    reason = f"interrupted by {signum.name}"
    assert summary["completed"] is False and summary["stop_reason"] == reason
    # every plant recorded before the signal is kept; the one whose record was being made may not be
    assert done - 1 <= summary["plants"] == len(plants) == len(rows) < PLANTS and summary["plants_asked"] == PLANTS
    assert [p["index"] for p in plants] == sorted({p["index"] for p in plants})  # each done plant once, in order
    assert [int(r["index"]) for r in rows] == [p["index"] for p in plants]
    assert all(p["rms_error_rad"] is not None and not p["diverged"] for p in plants)
    assert sorted(f.name for f in out.iterdir()) == [".flexjoint-run", "campaign.csv", "campaign.json"]  # no figures
    assert f"completed no: {reason} after {len(plants)} of {PLANTS} plants" in " ".join(screen.split())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "tmp"]  # no temporary sibling of out left
    assert [p.name for p in tmp.rglob("*") if p.is_dir() and p.name != "dask-scratch-space"] == []  # no worker folder
    _gone, alive = psutil.wait_procs(children, timeout=10)  # exiting ones may take a moment after their parent
    assert alive == [], [c.cmdline() for c in alive]


class _Client:
    """Enough of a Dask client for run_campaign: its workers, and no cluster of its own."""

    cluster = None

    def scheduler_info(self) -> dict[str, Any]:
        return {"workers": {"a": {}, "b": {}}}


def _interrupted_after(monkeypatch: pytest.MonkeyPatch, n: int, err: KeyboardInterrupt) -> None:
    def gather(
        client: Any, spec: campaign.CampaignSpec, draws: Any, progress: Any, records: dict[int, Any], chunk: int, cost: Any
    ) -> None:
        for d in list(draws)[:n]:
            records[d.index] = campaign._record(d, {**dict.fromkeys(campaign.RUN_METRICS, 0.01), "bounded": True})
        raise err

    @contextlib.contextmanager
    def client(workers: Any = None, scheduler: Any = None) -> Iterator[_Client]:
        yield _Client()

    monkeypatch.setattr(campaign, "_gather", gather)
    monkeypatch.setattr(campaign, "open_client", client)


@pytest.mark.parametrize("done", [0, 2])
def test_an_interrupted_campaign_writes_what_ran(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], done: int
) -> None:
    _interrupted_after(monkeypatch, done, signals.Terminated(signal.SIGTERM))
    out = tmp_path / "out"
    assert cli.main(["campaign", "lab", "--plants", "5", "--no-progress", *SHORT, "--out", str(out)]) == 1
    screen = capsys.readouterr().out
    assert f"completed no: interrupted by SIGTERM after {done} of 5 plants" in " ".join(screen.split())
    assert ("RMS error" in screen) == (done > 0) and "nan" not in screen
    data, rows = _records(out)
    assert data["summary"]["completed"] is False and data["summary"]["stop_reason"] == "interrupted by SIGTERM"
    assert data["summary"]["plants"] == len(data["plants"]) == len(rows) == done
    assert data["summary"]["plants_asked"] == 5 and data["summary"]["workers"] == 2
    assert (data["summary"]["rms_error_rad"]["median"] is None) == (done == 0)  # NaN: null in JSON
    with open(out / "campaign.csv", newline="") as f:
        assert next(csv.reader(f)) == campaign.csv_fields(campaign.CampaignSpec("lab"))


def test_a_library_caller_gets_the_partial_result(monkeypatch: pytest.MonkeyPatch) -> None:
    _interrupted_after(monkeypatch, 1, KeyboardInterrupt())
    with pytest.raises(campaign.CampaignInterrupted) as stopped:
        campaign.run_campaign(campaign.CampaignSpec("lab", overrides=tuple(SHORT[1::2]), plants=3))
    result = stopped.value.result
    assert isinstance(stopped.value, KeyboardInterrupt)  # tune and compare unwind as on Ctrl-C
    assert [p["index"] for p in result.plants] == [0] and result.summary["stop_reason"] == "interrupted by SIGINT"
    assert result.scenario.name == scenario.load("lab").name


def test_a_complete_campaign_says_so() -> None:
    spec = campaign.CampaignSpec("lab", plants=2)
    base, draws = campaign.prepare(spec)
    plants = [campaign._record(d, {**dict.fromkeys(campaign.RUN_METRICS, 0.01), "bounded": True}) for d in draws]
    summary = campaign.summarize(spec, base, plants, 2, 1.0)
    assert summary["completed"] is True and summary["stop_reason"] is None and summary["plants_asked"] == 2
    assert list(plants[0]) == campaign.csv_fields(spec)
