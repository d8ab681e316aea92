"""A daisy chain of Bourns EMS22A encoders (AS5040 inside) behind a fake ``spidev.SpiDev``.

The bit stream (HARDWARE.md §2): CSn low drives DO high, so the first sampled bit(s) are a junk '1' (one lead
bit in SPI modes 1/2/3, two in mode 0); then, device after device, its 16-bit frame (D9..D0, OCF, COF, LIN,
MagINC, MagDEC, even parity over b15..1) and a logic-low dummy bit; zeros after the last device. Faults can be
injected per device (a parity error, a lost magnet, "not ready") or for the bus (stuck high or low).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from sim_backend.chips.pca9685 import BusCounters

OCF, COF, LIN, MAG_INC, MAG_DEC = 1 << 5, 1 << 4, 1 << 3, 1 << 2, 1 << 1


def make_frame(count: int, flags: int = OCF) -> int:
    """A valid frame for a 10-bit position and status flags, with its even parity bit."""
    word = ((count & 0x3FF) << 6) | (flags & 0x3E)
    return word | (bin(word).count("1") & 1)


@dataclass
class EMS22AChip:
    count: int = 0
    flags: int = OCF
    corrupt_parity: bool = False
    stuck_count: int | None = None  # a valid frame that never changes (a magnet glued to the shaft housing)

    def frame(self) -> int:
        f = make_frame(self.count if self.stuck_count is None else self.stuck_count, self.flags)
        return f ^ 1 if self.corrupt_parity else f

    def lose_magnet(self) -> None:
        self.flags = OCF | MAG_INC | MAG_DEC | COF


@dataclass
class FakeSpiDev:
    """The subset of ``spidev.SpiDev`` the encoder driver uses, over a chain of emulated encoders."""

    chain: list[EMS22AChip] = field(default_factory=list)
    mode: int = 0
    max_speed_hz: int = 500_000
    bits_per_word: int = 8
    counters: BusCounters = field(default_factory=BusCounters)
    stuck: int | None = None  # 0x00 or 0xFF: every byte reads this
    fail: bool = False  # every transfer raises OSError (the SPI device gone)
    opened: tuple[int, int] | None = None

    def open(self, bus: int, device: int) -> None:
        self.opened = (bus, device)

    def close(self) -> None:
        self.opened = None

    def _stream(self, nbytes: int) -> bytes:
        lead = 2 if self.mode == 0 else 1
        bits = [1] * lead
        for chip in self.chain:
            f = chip.frame()
            bits += [(f >> (15 - i)) & 1 for i in range(16)] + [0]
        total = 8 * nbytes
        bits = (bits + [0] * total)[:total]
        return bytes(int("".join(map(str, bits[i : i + 8])), 2) for i in range(0, total, 8))

    def xfer2(self, values, speed_hz: int = 0, delay_usecs: int = 0, bits_per_word: int = 0) -> list[int]:
        self.counters.transactions += 1
        if self.fail:
            raise OSError(5, "Input/output error")
        self.counters.bytes_written += len(values)
        self.counters.bytes_read += len(values)
        if self.stuck is not None:
            return [self.stuck] * len(values)
        return list(self._stream(len(values)))

    def readbytes(self, n: int) -> list[int]:
        return self.xfer2([0] * n)
