"""``stoch-pi install-service``: the systemd unit and a starting configuration, or (``--dry-run``) what it would do.

Writes ``<root>/etc/systemd/system/stoch-pi.service`` (ExecStart pointing at this installation's stoch-pi)
and ``<root>/etc/stoch-pi/config.yaml`` (kept if it exists). It does not create the ``stoch`` user, enable
the unit or touch /boot/config.txt; it prints those commands instead, because they change the machine.
"""

from __future__ import annotations

import sys
from pathlib import Path

from stoch_pi.data import shipped_dir
from stoch_pi.errors import InputError
from stoch_pi.fileio import write_atomic

CONFIG = """\
# stoch-pi run configuration (see stoch_pi/config.py for every key)
backend: hardware
gait: trot
mode: stand            # stand after the soft start; walk on a console command
rate_hz: 100
calibration: /etc/stoch-pi/calibration.yaml
telemetry: /var/lib/stoch-pi/telemetry.npz
listen: 127.0.0.1:7600
deadman_s: 2.0
# gamepad: auto          # a paired controller (pip install 'stoch-pi[gamepad]'); hold L1/LB to move
# web: 0.0.0.0:8080      # the phone page (pip install 'stoch-pi[web]'); off loopback it needs token_file
# token_file: /etc/stoch-pi/token
telemetry_max_mb: 64
safety: {tilt_limit_deg: 40, tracking_limit_deg: 30, tracking_window_s: 0.5, stale_ticks: 5, overrun_limit: 10}
controller: {blend_cycles: 1, soft_start_speed_deg_s: 60}
"""

NEXT_STEPS = """\
Then, as root:
  useradd --system --no-create-home --groups i2c,spi,gpio,input stoch
  stoch-pi calibrate --backend hardware --out /etc/stoch-pi/calibration.yaml   # if not done yet
  echo 'dtparam=i2c_arm_baudrate=400000' >> /boot/firmware/config.txt   # 400 kHz I2C (Bookworm's path)
  systemctl daemon-reload && systemctl enable --now stoch-pi
  journalctl -u stoch-pi -f
"""
UNREACHABLE = ("/home/", "/root/")  # the unit has ProtectHome=yes: an ExecStart there cannot start


def unit_text(executable: str) -> str:
    text = (shipped_dir("systemd") / "stoch-pi.service").read_text(encoding="utf-8")
    return text.replace("/opt/stoch-pi/bin/stoch-pi", executable)


def _paths(root: Path) -> tuple[Path, Path]:
    return root / "etc/systemd/system/stoch-pi.service", root / "etc/stoch-pi/config.yaml"


def planned_files(root: Path = Path("/"), executable: str | None = None) -> list[tuple[Path, str]]:
    """The files ``install_service`` would write, with their text (an existing config is kept, so not listed)."""
    exe = executable or str(Path(sys.executable).with_name("stoch-pi"))
    unit, config = _paths(root)
    return [(unit, unit_text(exe))] + ([] if config.exists() else [(config, CONFIG)])


def install_service(root: Path = Path("/"), dry_run: bool = False, executable: str | None = None) -> list[str]:
    exe = executable or str(Path(sys.executable).with_name("stoch-pi"))
    unit, config = _paths(root)
    if exe.startswith(UNREACHABLE):
        raise InputError(f"install-service: {exe} is in a home directory, which the service cannot reach "
                         "(ProtectHome=yes, and Bookworm's homes are private); install stoch-pi into a venv such as "
                         "/opt/stoch-pi (see the README's 'On the robot') and run its install-service")  # fmt: skip
    actions = [f"write {unit} (ExecStart={exe} run --config /etc/stoch-pi/config.yaml)"]
    actions.append(f"keep {config} (exists)" if config.exists() else f"write {config}")
    if not dry_run:
        write_atomic(unit, unit_text(exe))
        if not config.exists():
            write_atomic(config, CONFIG)
    return actions
