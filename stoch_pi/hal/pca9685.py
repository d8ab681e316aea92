"""The 8 servos on a PCA9685, through the adafruit driver, written in ONE auto-increment block per tick.

The adafruit ``PCA9685`` does the probe, the reset and the frequency sequence (which is also where it sets the
auto-increment bit: the frequency must be set before any block write). Per tick we then bypass its
per-channel API (8 transactions) and send every servo channel in one write through its ``i2c_device``:
``[LED0_ON_L + 4·first, ON_L, ON_H, OFF_L, OFF_H, ...]`` for the span of channels the servos use. Channels in
the span that no servo uses keep the value we last wrote (full off at start).

Faults: a failed write is retried once within the tick; a second failure raises BusError. The loop's stop path
then calls ``cut()``: /OE high through the output-enable callback where the pin is wired (the only cut that works
when the bus itself is dead), then an all-off write.

A brownout (servos pulling the supply below the chip's reset level) resets the chip silently: every later write
is ACKed and does nothing, the outputs are off and the oscillator asleep. ``was_reset`` reads MODE1 back (one
byte; the backend asks every ``RESET_CHECK_S``): SLEEP set or auto-increment clear means the setup is gone. The
bank then counts as not set up, and the next enabled write sets the chip up again before it sends a pulse.
"""

from __future__ import annotations

import contextlib
import struct
from collections.abc import Callable

import numpy as np

from stoch_pi.hal.bus import retry_once

LED0_ON_L = 0x06
FULL_OFF = 0x1000
MODE1_SLEEP, MODE1_AI = 0x10, 0x20


class ServoBank:
    def __init__(
        self,
        i2c,
        channels: np.ndarray,
        frequency_hz: float,
        reference_clock_hz: float = 25_000_000.0,
        address: int = 0x40,
        output_enable: Callable[[bool], None] | None = None,
    ):
        from adafruit_pca9685 import PCA9685

        self.channels = np.asarray(channels, dtype=np.int64)
        if len(set(self.channels.tolist())) != self.channels.size or not all(0 <= c <= 15 for c in self.channels):
            raise ValueError(f"servo channels must be distinct outputs 0..15, got {self.channels.tolist()}")
        self.pca = PCA9685(i2c, address=address, reference_clock_speed=int(reference_clock_hz))
        self.frequency_hz = frequency_hz
        self.pca.frequency = frequency_hz  # sets PRE_SCALE, then RESTART + auto-increment
        self.prescale = int(self.pca.prescale_reg)  # read back: the pulse widths follow what the chip has
        self.needs_setup = False
        self.resets = 0
        self._first = int(self.channels.min())
        span = int(self.channels.max()) - self._first + 1
        self._shadow = np.zeros((span, 2), dtype=np.int64)  # (ON, OFF) per channel in the span
        self._shadow[:, 1] = FULL_OFF
        self._rows = self.channels - self._first
        self._header = bytes([LED0_ON_L + 4 * self._first])
        self._format = f"<{2 * span}H"
        self._output_enable = output_enable
        self.write_failures = 0
        self.limp()
        if output_enable is not None:
            output_enable(True)

    def _send(self) -> None:
        payload = self._header + struct.pack(self._format, *self._shadow.ravel().tolist())

        def write() -> None:
            with self.pca.i2c_device as dev:
                dev.write(payload)

        retry_once(write, "PCA9685 write", self._count_failure)

    def _count_failure(self) -> None:
        self.write_failures += 1

    def was_reset(self) -> bool:
        """True once per reset: MODE1 says the chip lost its setup (a brownout). From then on the outputs are off
        (they are, on the chip) until the next enabled write sets it up again."""
        if self.needs_setup:
            return False
        mode1 = retry_once(lambda: self.pca.mode1_reg, "PCA9685 MODE1 read", self._count_failure)
        if mode1 & MODE1_SLEEP or not mode1 & MODE1_AI:
            self.needs_setup = True
            self.resets += 1
            return True
        return False

    def _set_up_again(self) -> None:
        """After a reset: the driver's reset (MODE1 awake) and frequency sequence, then every output off."""
        self.pca.reset()
        self.pca.frequency = self.frequency_hz
        self.needs_setup = False
        self.limp()

    def write_counts(self, counts: np.ndarray, enabled: np.ndarray | None = None) -> None:
        """OFF counts (1..4095) per servo, in servo order; ON at 0. Servos not ``enabled`` get full off."""
        if self.needs_setup and (enabled is None or np.any(enabled)):
            self._set_up_again()
        off = np.clip(counts, 1, 4095)
        if enabled is not None:
            off = np.where(enabled, off, FULL_OFF)
        self._shadow[self._rows, 0] = 0
        self._shadow[self._rows, 1] = off
        self._send()

    def limp(self) -> None:
        """Every servo output fully off (no pulses: the servo stops holding)."""
        self._shadow[self._rows, 0] = 0
        self._shadow[self._rows, 1] = FULL_OFF
        self._send()

    def cut(self) -> None:
        """Emergency: outputs off, and /OE high where an output-enable pin is wired. Never raises."""
        try:
            if self._output_enable is not None:
                self._output_enable(False)
        finally:
            with contextlib.suppress(Exception):  # the bus is what failed; /OE (if wired) already cut the outputs
                self.limp()
