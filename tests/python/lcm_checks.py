"""LCM checks over udpm multicast on loopback, run inside the vcan guest (tools/vcan-run sets up lo
multicast there) by test_lcm.py: `python lcm_checks.py NAME`; each prints one JSON line."""

from __future__ import annotations

import json
import subprocess
import sys
import time

from flexjoint import lcmlog

URL = lcmlog.DEFAULT_URL


def subscriber(last_step: str, delay: str) -> None:
    """Receives until the closing tick (step == last_step) arrives, or 60 s."""
    mon = lcmlog.Monitor(URL, handler_delay_s=float(delay))
    print("ready", flush=True)
    end = time.monotonic() + 60.0
    while time.monotonic() < end and mon.last_step != int(last_step):
        mon.spin(0.05)
    print(json.dumps({"received": mon.received, "lost": mon.lost, "first": mon.first_step, "last": mon.last_step}))


def publish(n: int, delay_s: float, pace_s: float) -> dict[str, object]:
    """n ticks (paced, or as fast as possible), then a pause and the closing tick n."""
    sub = subprocess.Popen([sys.executable, __file__, "subscriber", str(n), str(delay_s)], stdout=subprocess.PIPE, text=True)
    assert sub.stdout is not None and sub.stdout.readline().strip() == "ready"
    pub = lcmlog.Publisher(URL)
    for k in range(n):
        pub.tick(k, k * 1e-3, 0.0, (0.0,) * 5, 0.0, 0.0, (0.0, 0.0, 0.0), 2, 0)
        if pace_s:
            time.sleep(pace_s)
    time.sleep(1.0)  # let a slow subscriber drain, then one last tick closes the sequence
    pub.tick(n, n * 1e-3, 0.0, (0.0,) * 5, 0.0, 0.0, (0.0, 0.0, 0.0), 2, 0)
    out, _ = sub.communicate(timeout=90)
    return {"published": n + 1, **json.loads(out.strip().splitlines()[-1])}


if __name__ == "__main__":
    if sys.argv[1] == "subscriber":
        subscriber(sys.argv[2], sys.argv[3])
    elif sys.argv[1] == "overload":
        print(json.dumps(publish(20000, 0.001, 0.0)))  # a subscriber that needs 1 ms per message
    elif sys.argv[1] == "steady":
        print(json.dumps(publish(500, 0.0, 0.002)))  # 500 Hz, a subscriber that keeps up
