"""EMS22A absolute encoders on SPI (spidev): one transfer for a daisy chain of 8, or one per chip select.

Frame (16 bits, MSB first): D9..D0, OCF, COF, LIN, MagINC, MagDEC, even parity over b15..1. The first
sampled bit(s) of a transfer are junk ('1': the line goes high at CSn low): ``lead_bits`` of them, 1 in SPI
modes 1-3 and 2 in mode 0 (HARDWARE.md §2, derived from the timing diagram). In a chain each frame is followed
by a dummy bit that must read 0. Use SPI0, mode 2 (CPOL=1, CPHA=0: sample on falling edges), about 500 kHz.

A frame is rejected for: odd parity, OCF=0 (offset compensation not finished), COF=1 (CORDIC overflow),
MagINC=MagDEC=1 (magnet out of range), LIN=1 (linearity alarm: "may contain invalid data"), or a dummy bit of
1 (a broken chain). Rejections are counted by kind; a rejected joint keeps its last good count and is marked
invalid for the tick, and the safety layer decides when too many invalid ticks are a fault. A transfer that
raises is retried once at once; a second failure raises BusError.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from stoch_pi.hal.bus import retry_once

REJECTIONS = ("parity", "not_ready", "cordic_overflow", "magnet_range", "linearity", "chain")


def frame_problem(frame: int) -> str | None:
    """Why a frame is invalid, or None."""
    if bin(frame).count("1") & 1:
        return "parity"
    if not frame & 0x20:
        return "not_ready"
    if frame & 0x10:
        return "cordic_overflow"
    if frame & 0x04 and frame & 0x02:
        return "magnet_range"
    if frame & 0x08:
        return "linearity"
    return None


class EncoderChain:
    def __init__(self, spi, devices: int = 8, lead_bits: int | None = None, per_chip: list | None = None):
        """``spi``: an opened spidev.SpiDev (chain), or ``per_chip``: one opened SpiDev per chip select."""
        self.spi = spi
        self.per_chip = per_chip
        self.devices = devices
        self.lead_bits = (
            lead_bits if lead_bits is not None else (2 if getattr(spi or per_chip[0], "mode", 2) == 0 else 1)
        )
        bits = self.lead_bits + (17 * devices if per_chip is None else 16)
        self.nbytes = (bits + 7) // 8
        self._zeros = [0] * self.nbytes
        self.counts = np.zeros(devices, dtype=np.int64)
        self.valid = np.zeros(devices, dtype=bool)
        self.rejected: Counter[str] = Counter()
        self.reads = 0
        self.failures = 0  # transfers that raised

    def _frames_from_chain(self) -> list[tuple[int, int]]:
        raw = int.from_bytes(bytes(self.spi.xfer2(self._zeros)), "big")
        total = 8 * self.nbytes
        out = []
        for k in range(self.devices):
            shift = total - self.lead_bits - 17 * k - 16
            out.append(((raw >> shift) & 0xFFFF, (raw >> (shift - 1)) & 1))
        return out

    def _frames_per_chip(self) -> list[tuple[int, int]]:
        total = 8 * self.nbytes
        out = []
        for spi in self.per_chip:
            raw = int.from_bytes(bytes(spi.xfer2(self._zeros)), "big")
            out.append(((raw >> (total - self.lead_bits - 16)) & 0xFFFF, 0))
        return out

    def _count_failure(self) -> None:
        self.failures += 1

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """Counts (0..1023) and per-device validity for this read."""
        self.reads += 1
        transfer = self._frames_from_chain if self.per_chip is None else self._frames_per_chip
        frames = retry_once(transfer, "SPI transfer to the encoders", self._count_failure)
        for k, (frame, dummy) in enumerate(frames):
            problem = "chain" if dummy else frame_problem(frame)
            if problem is None:
                self.counts[k] = frame >> 6
                self.valid[k] = True
            else:
                self.rejected[problem] += 1
                self.valid[k] = False
        return self.counts.copy(), self.valid.copy()
