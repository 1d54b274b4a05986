"""``flexjoint tune``: the gains of a law tuned by Optuna for robustness over a fixed set of arms.

Every trial proposes gains from ``SEARCH_SPACE`` (one table per law, below) and scores them with
a campaign (``campaign.run_campaign``) over the same plant set every time: ``--plants`` random
arms, ``--corners`` corners of the +-``--spread`` box and the nominal arm, drawn with ``--seed``
(default 1000: not the evaluation campaign's seed 1, so the tuned gains are judged on arms they
were not tuned on). The cost is::

    p95 RMS error (capped at campaign.DIVERGED_RMS_RAD)
      + w_step x p95 voltage step RMS (capped at twice the supply)
      + DIVERGED_PENALTY x diverged plants
      + SATURATION_WEIGHT x the median plant's saturated fraction in the window

The study lives in an Optuna RDB storage (default sqlite in the output folder) and is resumable:
a rerun with the same storage and study name adds trials. The first trial of a new study is the
scenario's own gains (``study.enqueue_trial``), so the tuner never returns gains worse than those
that ship, on its plant set. Writes ``best.toml`` (an overlay for ``--set-file``), ``trials.csv``
and ``history.png``.

Ctrl-C, SIGTERM or SIGHUP end a study cleanly (``_Gate``): a signal interrupts only a trial's
campaign, which then fails (the trial in flight is recorded as FAIL); one that lands while Optuna
writes to its storage or samples waits until that is done, and the study stops after the trial in
hand. The storage keeps every completed trial, and ``best.toml`` is the best so far, marked
``# completed: false``.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import logging
import math
import signal
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from flexjoint.runs import campaign, signals
from flexjoint.runs import scenario as scenario_mod
from flexjoint.runs.progress import progress_bar

if TYPE_CHECKING:
    import optuna
    from distributed import Client


@dataclass(frozen=True)
class Gain:
    """One searched setting: its name, range and whether it is searched in log space."""

    name: str
    low: float
    high: float
    log: bool = True


SEARCH_SPACE: dict[str, tuple[Gain, ...]] = {
    # lab.toml's [pid] gains (tools/tune_pid.py lab --evals 150), /10 .. x10
    "pid": (
        Gain("pid.kp_link", 0.01079, 1.079),
        Gain("pid.ki_link", 0.8024, 80.24),
        Gain("pid.kd_link", 0.002395, 0.2395),
        Gain("pid.kp_motor", 2.802, 280.2),
        Gain("pid.kd_motor", 0.02615, 2.615),
        Gain("pid.kp_current", 0.04534, 4.534),
        Gain("pid.ki_current", 70.1, 7010.0),
    ),
    # the robust variant with the observer (docs/controller.md): gains, observer weights, adaptation,
    # around the region a first search over seven arms found (the closing note of issue 12)
    "backstepping": (
        Gain("controller.c1", 4.0, 25.0),
        Gain("controller.c2", 8.0, 50.0),
        Gain("controller.c3", 10.0, 80.0),
        Gain("controller.c4", 150.0, 1500.0),
        Gain("controller.c5", 250.0, 1800.0),
        Gain("controller.omega", 150.0, 450.0),
        Gain("controller.zeta", 0.85, 1.0, log=False),
        Gain("controller.ff5", 0.0, 0.4, log=False),
        Gain("controller.lambda_rate", 0.8, 6.0),
        Gain("controller.eta2", 0.03, 2.0),
        Gain("controller.eta4", 1.0e-8, 1.0e-6),
        Gain("controller.eta5", 1.0e-16, 1.0e-14),
        Gain("controller.sigma2", 0.01, 1.0),
        Gain("controller.sigma4", 0.01, 1.0),
        Gain("controller.sigma5", 0.01, 1.0),
        Gain("controller.theta_max", 0.15, 0.8),
        Gain("estimator.obs_q_d1", 0.5, 40.0),
        Gain("estimator.obs_q_d2", 1.0, 500.0),
        Gain("estimator.obs_q_w2", 0.05, 2.0),
        Gain("estimator.obs_delay_s", 0.0, 5.0e-4, log=False),
        Gain("estimator.obs_r_link", 0.29, 5.0),
    ),
}
SAMPLERS = ("tpe", "cmaes")
DIVERGED_PENALTY = 1.0
"""Cost per diverged plant (a good law's whole cost is a few hundredths)."""
SATURATION_WEIGHT = 1.0
"""Cost per unit of the median plant's saturated fraction in the window."""
INVALID_COST = 100.0
"""Cost of gains the drive rejects (above any cost a run can reach)."""
EVALUATION_SEED = 1


class TuneError(campaign.CampaignError):
    """A study that cannot run, with a one-line reason."""


@dataclass(frozen=True)
class TuneSpec:
    """A tuning study: the plant set (``plants``, a campaign spec with corners and the nominal arm),
    the law, the cost's voltage-step weight, the trials of this call, the sampler, the storage."""

    plants: campaign.CampaignSpec
    law: str
    trials: int = 40
    w_step: float = 0.02
    sampler: str = "tpe"
    storage: str = ""
    study_name: str = ""

    def check(self) -> None:
        if self.law not in SEARCH_SPACE:
            raise TuneError(f"--law {self.law}: must be one of {', '.join(SEARCH_SPACE)}")
        if self.trials < 1:
            raise TuneError(f"--trials {self.trials}: must be at least 1")
        if self.sampler not in SAMPLERS:
            raise TuneError(f"--sampler {self.sampler}: must be one of {', '.join(SAMPLERS)}")
        if not self.w_step >= 0.0:
            raise TuneError(f"--w-step {self.w_step:g}: must be a number >= 0")

    def attrs(self) -> dict[str, object]:
        """The study's user_attrs: what its costs mean (a resumed study must have the same)."""
        p = self.plants
        return {
            "scenario": Path(p.scenario).stem,
            "law": self.law,
            "plant_seed": p.seed,
            "spread": p.spread,
            "plants": p.plants,
            "corners": p.corners,
            "with_nominal": p.with_nominal,
            "vary": list(p.varied),
            "overrides": list(p.overrides),
            "w_step": self.w_step,
            "diverged_penalty": DIVERGED_PENALTY,
            "saturation_weight": SATURATION_WEIGHT,
            "evaluation_seed": EVALUATION_SEED,
            "note": f"tuned on plant seed {p.seed}; evaluate with a campaign on seed {EVALUATION_SEED} "
            f"(flexjoint campaign {Path(p.scenario).stem} --law {self.law} --set-file best.toml --plants 200 "
            f"--seed {EVALUATION_SEED})",
        }


@dataclass
class TuneResult:
    """A call of :func:`run`: the study, the trials it asked for and those it completed, and why it
    stopped early (``stop_reason``, None when every trial asked for ran)."""

    study: optuna.Study
    trials_asked: int
    trials_done: int
    stop_reason: str | None

    @property
    def completed(self) -> bool:
        return self.stop_reason is None


class _Gate:
    """SIGINT, SIGTERM and SIGHUP during a study. Inside :meth:`armed` (a trial's campaign, which its
    cluster may drop at any point) a signal raises at once, as Ctrl-C does; anywhere else (Optuna
    writing a trial to its storage, sampling, the callbacks, writing the outputs) it only records
    why the study stops (``reason``) and the next :meth:`armed` or :meth:`check` raises. So a
    signal never lands inside Optuna's own bookkeeping (where it raised UnboundLocalError)."""

    def __init__(self) -> None:
        self.reason: str | None = None
        self._armed = False

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        if self.reason is None:
            self.reason = f"interrupted by {signal.Signals(signum).name}"
        if self._armed:
            self._armed = False
            raise KeyboardInterrupt() if signum == signal.SIGINT else signals.Terminated(signum)

    @contextlib.contextmanager
    def installed(self) -> Iterator[None]:
        """The gate's handlers while the block runs (the ones before, after it)."""
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
        try:
            yield
        finally:
            for s, handler in old.items():
                signal.signal(s, handler)

    def check(self) -> None:
        """Raises KeyboardInterrupt if a signal came meanwhile."""
        if self.reason is not None:
            raise KeyboardInterrupt(self.reason)

    @contextlib.contextmanager
    def armed(self) -> Iterator[None]:
        """A block that a signal interrupts (after one that came before it: at once)."""
        self.check()
        self._armed = True
        try:
            yield
        except KeyboardInterrupt as err:  # the campaign's own handler may have raised it
            if self.reason is None:
                reason = err.result.summary["stop_reason"] if isinstance(err, campaign.CampaignInterrupted) else None
                self.reason = reason or signals.reason(err)
            raise
        finally:
            self._armed = False


class _QuietWhenStopping(logging.Filter):
    """Drops Optuna's log lines once a signal has come (its report of the trial in flight, failed
    by the interrupt, with a traceback): the command says in one line why the study stopped."""

    def __init__(self, gate: _Gate) -> None:
        super().__init__()
        self.gate = gate

    def filter(self, record: logging.LogRecord) -> bool:
        return self.gate.reason is None


@contextlib.contextmanager
def _quiet_when_stopping(gate: _Gate) -> Iterator[None]:
    handlers = logging.getLogger("optuna").handlers
    quiet = _QuietWhenStopping(gate)
    for handler in handlers:
        handler.addFilter(quiet)
    try:
        yield
    finally:
        for handler in handlers:
            handler.removeFilter(quiet)


def cost(summary: campaign.CampaignSummary, w_step: float, supply_v: float) -> float:
    """The cost of one campaign (module docstring); finite even when plants diverge."""
    rms = min(summary["rms_error_rad"]["p95"], campaign.DIVERGED_RMS_RAD)
    step = min(summary["voltage_step_rms_v"]["p95"], 2.0 * supply_v)
    return float(
        rms + w_step * step + DIVERGED_PENALTY * summary["diverged"] + SATURATION_WEIGHT * summary["saturated_fraction_in_window"]
    )


def _open_storage(url: str) -> optuna.storages.RDBStorage:
    import optuna
    import sqlalchemy.exc

    try:
        return optuna.storages.RDBStorage(url)
    except (sqlalchemy.exc.SQLAlchemyError, ValueError, ImportError, OSError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise TuneError(f"--storage {url}: cannot open it ({reason})") from None


def _study(spec: TuneSpec, base: scenario_mod.Scenario) -> optuna.Study:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    start = {g.name: base.number(g.name) for g in SEARCH_SPACE[spec.law]}
    # CMA-ES starts at the scenario's gains with a step of a tenth of each (normalised) range: a local
    # refinement of what ships; TPE searches the whole box, its first trial being those gains.
    with warnings.catch_warnings():  # Optuna 4.9 deprecates x0 and sigma0 (removal planned for 6.0)
        warnings.simplefilter("ignore", FutureWarning)
        sampler = (
            optuna.samplers.CmaEsSampler(x0=start, sigma0=0.1, warn_independent_sampling=False)
            if spec.sampler == "cmaes"
            else optuna.samplers.TPESampler()
        )
    study = optuna.create_study(
        storage=_open_storage(spec.storage),
        study_name=spec.study_name,
        sampler=sampler,
        direction="minimize",
        load_if_exists=True,
    )
    attrs = spec.attrs()
    if study.user_attrs:
        changed = [k for k, v in attrs.items() if study.user_attrs.get(k) != v]
        if changed:
            raise TuneError(
                f"study {spec.study_name!r} was run with another {changed[0]} "
                f"({study.user_attrs.get(changed[0])!r}, now {attrs[changed[0]]!r}); give another --study-name"
            )
    else:
        for key, value in attrs.items():
            study.set_user_attr(key, value)
    if not study.trials:
        study.enqueue_trial(start)
    return study


def _objective(spec: TuneSpec, supply_v: float, client: Client, gate: _Gate) -> Callable[[optuna.Trial], float]:
    def objective(trial: optuna.Trial) -> float:
        gains = {g.name: trial.suggest_float(g.name, g.low, g.high, log=g.log) for g in SEARCH_SPACE[spec.law]}
        plants = dataclasses.replace(spec.plants, overrides=(*spec.plants.overrides, *(f"{k}={v!r}" for k, v in gains.items())))
        try:
            with gate.armed():
                result = campaign.run_campaign(plants, client=client, progress=False)
        except scenario_mod.ScenarioError as err:
            trial.set_user_attr("invalid", str(err))
            return INVALID_COST
        s = result.summary
        for key in ("rms_error_rad", "voltage_step_rms_v"):
            trial.set_user_attr(f"{key}_p95", s[key]["p95"])
        trial.set_user_attr("rms_error_rad_median", s["rms_error_rad"]["median"])
        trial.set_user_attr("diverged", s["diverged"])
        trial.set_user_attr("saturated_fraction_in_window", s["saturated_fraction_in_window"])
        return cost(s, spec.w_step, supply_v)

    return objective


def run(
    spec: TuneSpec, out_dir: Path, workers: int | None = None, scheduler: str | None = None, progress: bool | None = None
) -> TuneResult:
    """Runs ``spec.trials`` more trials of the study and writes ``out_dir``; everything is checked
    (the law, the plant set, the storage) before the cluster starts. Ctrl-C, SIGTERM or SIGHUP stop
    it cleanly (``_Gate``): the outputs are written with the trials done, and the result says why
    it stopped."""

    spec.check()
    base, _ = campaign.prepare(spec.plants)
    import optuna

    from flexjoint.runs import outputs

    if spec.storage == default_storage(out_dir):  # a rerun adds trials to the study in it: in place, marked
        outputs.claim_dir(out_dir)
    study = _study(spec, base)
    complete = optuna.trial.TrialState.COMPLETE
    before = sum(t.state == complete for t in study.trials)
    supply_v = base.actuator.supply_v
    gate = _Gate()
    with gate.installed():
        try:
            with (
                campaign.open_client(workers, scheduler) as client,
                gate.installed(),  # over open_client's, which raise anywhere
                progress_bar(spec.trials, f"tune {spec.study_name}", "trial", progress) as bar,
                _quiet_when_stopping(gate),
            ):

                def tick(study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
                    bar.update(1)
                    bar.set_postfix(best=f"{study.best_value:.4g}")
                    if gate.reason is not None:  # it came while Optuna recorded this trial: stop here
                        study.stop()

                gate.check()  # a signal while the cluster started
                study.optimize(_objective(spec, supply_v, client, gate), n_trials=spec.trials, callbacks=[tick])
                gate.check()  # one while the last trial was recorded
        except KeyboardInterrupt as err:
            gate.reason = gate.reason or signals.reason(err)
        done = sum(t.state == complete for t in study.trials) - before
        result = TuneResult(study, spec.trials, done, gate.reason)
        write(out_dir, spec, result)
    return result


def default_storage(out_dir: Path) -> str:
    return f"sqlite:///{out_dir / 'study.db'}"


def shown_url(url: str) -> str:
    import sqlalchemy.engine

    return sqlalchemy.engine.make_url(url).render_as_string(hide_password=True)


def best_toml(spec: TuneSpec, result: TuneResult) -> str:
    """The best trial's gains as a ``--set-file`` overlay, with a header saying where they come from
    and whether the call that wrote it ran all its trials (``# completed: true``) or was stopped
    (``# completed: false``: the best so far)."""
    from flexjoint.runs.outputs import toml_tables

    study = result.study
    best = study.best_trial
    a = best.user_attrs
    p = spec.plants
    calls = f"{result.trials_done} of {result.trials_asked} trials of this call completed"
    head = [
        f"# completed: true ({calls})"
        if result.completed
        else f"# completed: false ({result.stop_reason}; {calls}): the best so far",
        f"# flexjoint tune: trial {best.number}, the best of {len(study.trials)} of study {spec.study_name!r} "
        f"({shown_url(spec.storage)}), law {spec.law}",
        f"# cost {best.value:.6g} = p95 RMS {a.get('rms_error_rad_p95', math.nan):.5g} rad + {spec.w_step:g}/V x p95 "
        f"voltage step {a.get('voltage_step_rms_v_p95', math.nan):.4g} V + {DIVERGED_PENALTY:g} x {a.get('diverged', '?')} "
        f"diverged + {SATURATION_WEIGHT:g} x median saturation {a.get('saturated_fraction_in_window', math.nan):.4g}",
        f"# tuner's plant set: {p.plants} random + {p.corners} corners + the nominal arm, spread {p.spread:g}, "
        f"seed {p.seed}, every plant with: {' '.join(p.overrides) or '(no --set)'}",
        f"# evaluate on other arms: flexjoint campaign {Path(p.scenario).stem} --law {spec.law} --set-file best.toml "
        f"--plants 200 --spread {p.spread:g} --seed {EVALUATION_SEED}",
    ]
    return "\n".join(head) + "\n\n" + toml_tables(dict(best.params))


def write(out_dir: Path, spec: TuneSpec, result: TuneResult) -> None:
    """``best.toml`` (when a trial of the study completed), ``trials.csv`` and ``history.png`` into
    ``out_dir`` (beside a default study.db)."""
    from flexjoint.runs import outputs
    from flexjoint.runs.outputs import pyplot, save_figure

    plt = pyplot()

    outputs.claim_dir(out_dir)
    study = result.study
    trials = study.trials
    done = [t for t in trials if t.value is not None]
    if done:
        (out_dir / "best.toml").write_text(best_toml(spec, result))
    attr_keys = sorted({k for t in trials for k in t.user_attrs})
    with open(out_dir / "trials.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["number", "state", "cost", *(g.name for g in SEARCH_SPACE[spec.law]), *attr_keys])
        for t in trials:
            writer.writerow(
                [
                    t.number,
                    t.state.name,
                    t.value,
                    *(t.params.get(g.name) for g in SEARCH_SPACE[spec.law]),
                    *(t.user_attrs.get(k) for k in attr_keys),
                ]
            )
    if not done:
        return
    values = [float(t.value) for t in done if t.value is not None]
    best = [min(values[: i + 1]) for i in range(len(values))]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot([t.number for t in done], values, ".", label="trial")
    ax.step([t.number for t in done], best, where="post", color="C3", label="best so far")
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel("cost")
    ax.set_title(f"{spec.study_name}: {len(done)} trials, best {min(values):.4g}", fontsize=9)
    ax.legend(fontsize=8)
    save_figure(fig, out_dir / "history.png")
