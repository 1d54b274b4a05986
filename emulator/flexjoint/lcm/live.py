"""Live LCM: the Publisher and the real ``lcm-logger`` beside it.

* ``Publisher`` sends a run's messages live to an LCM URL (default udpm on loopback, ttl 0) for
  ``flexjoint monitor`` and lcm-spy; a subscriber counts what it lost from gaps in ``step``. Ticks
  and frames go out bundled (``tick_bundle_t``, one message per ``bundle_ticks`` periods) unless
  asked otherwise: a 1 kHz loop with one message per tick and frame sends 4,000 to 5,000 a second,
  and LCM queues only 30 unhandled messages per subscriber, which a stall of the UML guest
  overflows (docs/lcm.md has the measurements).
* ``LiveLog`` runs the real ``lcm-logger`` binary of the ``lcm`` package on a URL (``flexjoint hil
  --lcm`` records ``live.lcm`` with it) and ``live_loss`` compares what a Publisher sent with what
  the logger recorded: lost messages are counted, never silent.
"""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexjoint.can import protocol
from flexjoint.lcm.log import Bundler, census, gaps
from flexjoint.lcm.types import (
    CH_FAULT,
    CH_HEARTBEAT,
    CH_PROBE,
    CH_SCENARIO,
    DEFAULT_BUNDLE_TICKS,
    DEFAULT_URL,
    NAN,
    DriveFaultWatch,
    can_frame_message,
    heartbeat_message,
    heartbeats,
    open_lcm,
    types,
    utime_of,
)


class Publisher:
    """Live LCM messages of a running loop (``--lcm URL``); monitors count losses from step gaps.

    With ``bundle_ticks`` N > 1 (default 10) the ticks and CAN frames of N control periods go out as
    one ``tick_bundle_t`` on FJ_TICK_BUNDLE (and what is left at :meth:`close`); with N = 1 each tick
    is a ``tick_t`` on FJ_TICK and each frame a ``can_frame_t`` on FJ_CAN (``log.Bundler``, as in
    run.lcm). The drive's Heartbeats go
    out at once, decoded, on FJ_HEARTBEAT, with a ``fault_t`` on FJ_FAULT when its latched fault bits
    change; ``tick_t.drive_errors`` carries the latest bits. ``sent`` counts the messages published,
    ``sent_by_channel`` per channel, ``ticks_sent`` the ticks in them. ``lc``: an ``lcm.LCM`` to
    publish on instead of one of ``url`` (``memq://`` delivers only within one instance).
    """

    def __init__(self, url: str = DEFAULT_URL, bundle_ticks: int = DEFAULT_BUNDLE_TICKS, lc: Any = None) -> None:
        self._bundler = Bundler(bundle_ticks, self._publish)
        self.url = url
        self.lc = lc if lc is not None else open_lcm(url)
        self.T = types()
        self.bundle_ticks = bundle_ticks
        self.sent_by_channel: dict[str, int] = {}
        self.ticks_sent = 0
        self.drive_errors = 0
        self._last_utime = 0
        self._faults = DriveFaultWatch()

    @property
    def sent(self) -> int:
        return sum(self.sent_by_channel.values())

    def _publish(self, channel: str, message: Any) -> None:
        self.lc.publish(channel, message.encode())
        self.sent_by_channel[channel] = self.sent_by_channel.get(channel, 0) + 1

    def scenario(self, name: str, toml_text: str) -> None:
        """The run's resolved scenario on FJ_SCENARIO, so that a live log alone can be scored."""
        s = self.T.scenario_t()
        s.utime, s.name, s.toml = self._last_utime, name, toml_text
        self._publish(CH_SCENARIO, s)

    def tick(
        self,
        k: int,
        t: float,
        y_r: float,
        x_true: tuple[float, ...],
        u_cmd: float,
        u_applied: float,
        theta: tuple[float, float, float],
        state: int,
        status: int,
    ) -> None:
        m = self.T.tick_t()
        m.utime, m.step, m.t, m.y_r, m.y_r_dot = utime_of(t), k, t, y_r, NAN
        m.x_meas, m.x_true = [NAN] * 5, [float(v) for v in x_true]
        m.v = m.lambda_aux = NAN
        m.u_cmd, m.u_applied = float(u_cmd), float(u_applied)
        m.alpha, m.r, m.theta_norm = [NAN] * 4, [NAN] * 5, [float(v) for v in theta]
        m.drive_state, m.drive_errors, m.status, m.latency_us = state, self.drive_errors, status, NAN
        self._last_utime = m.utime
        self.ticks_sent += 1
        self._bundler.tick(m)

    def frame(self, t: float, can_id: int, data: bytes, tx: bool) -> None:
        f = can_frame_message(utime_of(t), can_id, data, tx)
        self._bundler.frame(f)
        if tx or (can_id & protocol.CMD_MASK) != protocol.Cmd.HEARTBEAT:  # the common case, before anything is decoded
            return
        for _, node, signals in heartbeats([(t, can_id, data, tx)]):
            h = heartbeat_message(f.utime, signals)
            self.drive_errors = h.errors
            self._publish(CH_HEARTBEAT, h)
            change = self._faults.update(f.utime, node, h.errors)
            if change is not None:
                self._publish(CH_FAULT, change)

    def close(self) -> None:
        """Sends the ticks and frames still waiting for their bundle."""
        self._bundler.flush()


def logger_binary() -> Path:
    """The real ``lcm-logger`` of the ``lcm`` package (its ``bin/``), not the pip wrapper script:
    a signal to the wrapper would leave the logger itself running."""
    import lcm

    exe = Path(getattr(lcm, "LCM_BIN_DIR", Path(lcm.__file__).parent / ".." / "bin")).resolve() / "lcm-logger"
    if not exe.is_file():
        raise FileNotFoundError(f"lcm-logger not found at {exe} (pip install lcm ships it)")
    return exe


class LoggerError(RuntimeError):
    """lcm-logger did not start, did not record, or did not stop."""


@dataclass
class LiveLog:
    """``lcm-logger`` recording ``url`` into ``path``: :meth:`start`, :meth:`wait_recording`, :meth:`stop`.

    The logger runs in its own session, so a Ctrl-C at the terminal does not cut its log short: the
    run stops it itself (SIGINT, which makes lcm-logger close its file cleanly) once the file has
    stopped growing, i.e. everything still queued has been written. Should the run's process die
    without stopping it (SIGKILL), ``runs.hil`` has the kernel send the logger that SIGINT.
    """

    url: str
    path: Path
    flush_ms: int = 50
    process: subprocess.Popen[bytes] | None = field(default=None, init=False)
    problem: str = field(default="", init=False)  # how the logger ended, when not cleanly

    @property
    def output(self) -> Path:
        return self.path.with_suffix(".logger.txt")

    def start(self, preexec_fn: Callable[[], None] | None = None) -> None:
        """Starts the logger; ``preexec_fn`` runs in it before it starts (``runs.hil``: it gets SIGINT
        when the run's process dies)."""
        with self.output.open("wb") as out:
            self.process = subprocess.Popen(
                [
                    str(logger_binary()),
                    "--quiet",
                    "--force",
                    f"--flush-interval={self.flush_ms}",
                    "--lcm-url",
                    self.url,
                    str(self.path),
                ],
                stdout=out,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
                preexec_fn=preexec_fn,
            )

    def _channels(self) -> dict[str, int]:
        try:
            return census(self.path)[0]
        except (OSError, ValueError):  # not created or not flushed yet
            return {}

    def wait_recording(self, lc: Any, timeout_s: float = 10.0) -> None:
        """Publishes probes (FJ_LOGGER_PROBE) on ``lc`` until the log holds one: from then on the logger
        records what is published (the probes are not part of the run and not counted as its messages)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if self.process is not None and self.process.poll() is not None:
                raise LoggerError(f"lcm-logger exited ({self.process.returncode}): {self.output.read_text().strip()}")
            lc.publish(CH_PROBE, b"probe")
            time.sleep(2 * self.flush_ms / 1000)
            if self._channels().get(CH_PROBE):
                return
        raise LoggerError(
            f"lcm-logger recorded nothing from {self.url} within {timeout_s:g} s "
            "(udpm needs multicast on loopback: flexjoint vcan-run sets it up)"
        )

    def stop(self, quiet_s: float = 0.3, timeout_s: float = 10.0) -> None:
        """Waits until the log has not grown for ``quiet_s`` (at most ``timeout_s``), then SIGINT.
        A logger that exited by itself or had to be killed is noted in :attr:`problem`."""
        if self.process is None:
            return
        end = time.monotonic() + timeout_s
        size, still_since = -1, time.monotonic()
        while time.monotonic() < end and self.process.poll() is None:
            now_size = self.path.stat().st_size if self.path.exists() else 0
            if now_size != size:
                size, still_since = now_size, time.monotonic()
            elif time.monotonic() - still_since >= quiet_s:
                break
            time.sleep(self.flush_ms / 1000)
        if self.process.poll() is not None:
            self.problem = f"lcm-logger exited by itself ({self.process.returncode}): {self.output.read_text().strip()}"
        else:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
                self.problem = "lcm-logger did not stop on SIGINT within 5 s (killed; its log may be cut short)"
        self.process = None


def live_loss(publisher: Publisher, live: LiveLog) -> dict[str, object]:
    """What a Publisher sent against what the logger recorded (``summary.json`` ``lcm_live``).

    ``lost`` is over the Publisher's own channels, never netted across them; messages of other
    publishers on the same URL are counted apart (``foreign``); the logger's probes are neither.
    """
    logged, steps = census(live.path)
    by_channel = {ch: {"published": n, "logged": logged.get(ch, 0)} for ch, n in publisher.sent_by_channel.items()}
    own_logged = sum(v["logged"] for v in by_channel.values())
    return {
        "url": publisher.url,
        "log": live.path.name,
        "logger_problem": live.problem or None,
        "ticks_per_message": publisher.bundle_ticks,
        "published": publisher.sent,
        "logged": own_logged,
        "lost": sum(max(v["published"] - v["logged"], 0) for v in by_channel.values()),
        "foreign": sum(n for ch, n in logged.items() if ch not in by_channel and ch != CH_PROBE),
        "ticks_published": publisher.ticks_sent,
        "ticks_logged": len(steps),
        "tick_gaps": gaps(steps),
        "by_channel": by_channel,
    }
