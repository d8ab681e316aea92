"""``stoch-pi bench --soak-hours H``: does a long run keep its memory flat and its telemetry whole?

A child process walks the trot on the null backend in lockstep at ``rate_hz`` for H hours of loop time with
telemetry on, reporting its resident memory as it goes. When it has ticked the last tick it is killed with
SIGKILL (no orderly stop: the worst way a run can end), and the stream it left is read back and counted against
the ticks it reported. Figures: RSS at the start and the end (MB), ticks, rows on disk, stream size, seconds.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def rss_mb() -> float:
    """This process's resident memory now (Linux /proc), else its peak."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def child(path: str, hours: float, rate_hz: float) -> None:
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.control.telemetry import Telemetry
    from stoch_pi.data import default_gait_library
    from stoch_pi.gait_file import load_library
    from stoch_pi.hal.null import NullBackend

    library = load_library(default_gait_library())
    telemetry = Telemetry(path, library.names(), max_bytes=1 << 40)  # uncapped: every row must be there
    rt = Runtime(NullBackend(rate_hz=rate_hz), Controller(library, "trot"), observers=[telemetry])
    rt.controller.request_mode(Mode.WALK)
    rt.run(60.0)
    print(json.dumps({"ticks": rt.ticks, "rss_mb": round(rss_mb(), 1)}), flush=True)
    chunk = 600.0
    left = hours * 3600.0 - 60.0
    while left > 0:
        rt.run(min(chunk, left))
        left -= chunk
        print(json.dumps({"ticks": rt.ticks, "rss_mb": round(rss_mb(), 1)}), flush=True)
    telemetry.flush()
    print(json.dumps({"done": rt.ticks}), flush=True)
    time.sleep(3600)  # the parent kills us here


def run_soak(hours: float, rate_hz: float = 200.0) -> dict[str, Any]:
    from stoch_pi.control.telemetry import partial_path, read_telemetry

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "soak.npz"
        cmd = [sys.executable, "-m", "stoch_pi.soak", str(path), str(hours), str(rate_hz)]
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
        samples = []
        ticks = None
        for line in proc.stdout:
            msg = json.loads(line)
            if "done" in msg:
                ticks = msg["done"]
                break
            samples.append(msg)
            print(f"soak: {msg['ticks']} ticks, RSS {msg['rss_mb']} MB", file=sys.stderr, flush=True)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        elapsed = time.monotonic() - t0
        stream = partial_path(path)
        rows = read_telemetry(stream)["t"].size
        size_mb = sum(p.stat().st_size for p in Path(d).glob("soak.npz.partial*")) / 2**20
    return {
        "soak_hours": hours,
        "soak_rate_hz": rate_hz,
        "soak_ticks": ticks,
        "soak_rows_on_disk_after_kill_9": rows,
        "soak_rss_mb_after_1_min": samples[0]["rss_mb"],
        "soak_rss_mb_at_end": samples[-1]["rss_mb"],
        "soak_stream_mb": round(size_mb, 1),
        "soak_wall_s": round(elapsed, 1),
    }


if __name__ == "__main__":
    child(sys.argv[1], float(sys.argv[2]), float(sys.argv[3]))
