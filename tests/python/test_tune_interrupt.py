"""An interrupted ``flexjoint tune`` (issue 17): SIGINT or SIGTERM at any point of a study ends it
cleanly: the trial in flight fails, the storage keeps every completed trial and no trial stays
RUNNING, ``best.toml`` is the best so far marked ``completed: false``, the screen says so, exit
status 1 and no traceback. The signal is sent by flexjoint to itself from inside the call it is
meant to interrupt: a trial's campaign, Optuna recording a trial's result (where it raised
UnboundLocalError before), creating the next trial, sampling a gain."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from test_tune import CHEAP

SIGNALLING = """
import os, sys
import optuna
from flexjoint import cli
from flexjoint.runs import campaign

point, signum, trial = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
sent = []

def signal_in(owner, name, at, when):
    # signals flexjoint once, from inside owner.name, on the first call for which when(...) holds
    original = getattr(owner, name)
    def patched(*args, **kwargs):
        if at == point and not sent and when(*args, **kwargs):
            sent.append(at)
            os.kill(os.getpid(), signum)  # its handler runs here, inside the call, before the original
        return original(*args, **kwargs)
    setattr(owner, name, patched)

runs = [0]  # campaigns started: trial `trial`'s is number trial + 1
run_campaign = campaign.run_campaign
def counting(*args, **kwargs):
    runs[0] += 1
    return run_campaign(*args, **kwargs)
campaign.run_campaign = counting
rdb, complete = optuna.storages.RDBStorage, optuna.trial.TrialState.COMPLETE
signal_in(campaign, "_record", "campaign", lambda draw, metrics: runs[0] == trial + 1)  # its first plant
signal_in(rdb, "set_trial_state_values", "tell",
          lambda self, trial_id, state, values=None: state == complete and self.get_trial(trial_id).number == trial)
signal_in(rdb, "_create_new_trial", "ask",
          lambda self, study_id, template_trial=None: len(self.get_all_trials(study_id, deepcopy=False)) == trial)
signal_in(rdb, "_set_trial_param", "suggest", lambda *args: runs[0] == trial)  # a gain, before its campaign
sys.exit(cli.main(sys.argv[4:]))
"""
"""``flexjoint`` itself, which signals itself once at the point named by its first argument."""

TRIALS, TRIAL = 4, 1
"""Trials asked for; the one (0-based) during which the signal comes."""


@pytest.mark.slow
@pytest.mark.parametrize(
    "point, signum, completed",
    [
        ("campaign", signal.SIGINT, TRIAL),  # trial 1 fails, trial 0 is kept
        ("campaign", signal.SIGTERM, TRIAL),
        ("tell", signal.SIGTERM, TRIAL + 1),  # trial 1 is being recorded: it is kept, and the study stops there
        ("tell", signal.SIGINT, TRIAL + 1),
        ("ask", signal.SIGTERM, TRIAL),  # trial 1 is being created: it fails before its campaign
        ("suggest", signal.SIGINT, TRIAL),
    ],
)
def test_a_signalled_study_keeps_its_trials_and_writes_the_best_so_far(
    tmp_path: Path, point: str, signum: signal.Signals, completed: int
) -> None:
    import optuna

    out, storage = tmp_path / "out", f"sqlite:///{tmp_path / 'study.db'}"
    args = ["tune", "lab", *CHEAP, "--trials", str(TRIALS), "--storage", storage, "--out", str(out)]
    proc = subprocess.run(
        [sys.executable, "-c", SIGNALLING, point, str(int(signum)), str(TRIAL), *args],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).parent)},
    )
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr and "Error" not in proc.stderr, proc.stderr[-3000:]
    reason = f"interrupted by {signum.name}"
    screen = " ".join(proc.stdout.split())
    assert f"completed no: {reason} after {completed} of {TRIALS} trials of this call" in screen
    assert "marked completed: false" in screen

    trials = optuna.load_study(study_name="lab-pid", storage=storage).trials
    states = [t.state.name for t in trials]
    assert states[:completed] == ["COMPLETE"] * completed
    assert states[completed:] in ([], ["FAIL"])  # the trial in flight failed, or none was in flight
    assert (states[completed:] == ["FAIL"]) == (point != "tell")
    best = (out / "best.toml").read_text()
    assert best.startswith(f"# completed: false ({reason}; {completed} of {TRIALS} trials of this call completed)")
    assert len((out / "trials.csv").read_text().splitlines()) == 1 + len(trials)


def test_the_gate_defers_a_signal_outside_a_trials_campaign_and_raises_inside() -> None:
    from flexjoint.runs import signals, tune

    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    gate = tune._Gate()
    with gate.installed():
        os.kill(os.getpid(), signal.SIGTERM)  # Optuna's bookkeeping, say: recorded, not raised
        assert gate.reason == "interrupted by SIGTERM"
        with pytest.raises(KeyboardInterrupt), gate.armed():  # the next campaign does not start
            raise AssertionError("not reached")
    gate = tune._Gate()
    with gate.installed(), pytest.raises(signals.Terminated), gate.armed():
        os.kill(os.getpid(), signal.SIGHUP)  # inside a campaign: at once
        raise AssertionError("not reached")
    assert gate.reason == "interrupted by SIGHUP"
    assert {s: signal.getsignal(s) for s in before} == before  # the handlers before, back
