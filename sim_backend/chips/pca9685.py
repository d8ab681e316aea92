"""A register-level PCA9685 and a fake ``busio.I2C`` for it, so the real adafruit driver can be tested.

What is modelled (NXP datasheet, see HARDWARE.md §1): MODE1 (RESTART, AI, SLEEP, ALLCALL; power-on 0x11),
MODE2, LEDn_ON/OFF 12-bit counts with the full-on (ON_H b4) and full-off (OFF_H b4, wins) bits, ALL_LED
(write-only, reads 0), PRE_SCALE (writable only while SLEEP=1, range 3..255), the register pointer with and
without auto-increment (0x45 wraps to 0x00; 0xFA..0xFE then 0x00), reserved addresses NACK, and OCH=0:
outputs change together at the STOP that ends a write; the /OE pin (active low: high turns every output off
whatever the registers say, the only cut that works when the bus is dead). The oscillator frequency can differ
from the nominal 25 MHz, as a real chip's does. Not modelled: the 500 us oscillator start-up, sub-addresses, EXTCLK.
"""

from __future__ import annotations

from dataclasses import dataclass, field

NACK = 121  # errno EREMOTEIO, what Linux reports for a NACK

MODE1, MODE2, PRE_SCALE, TEST_MODE = 0x00, 0x01, 0xFE, 0xFF
LED0, ALL_LED = 0x06, 0xFA
RESTART, AI, SLEEP, ALLCALL = 0x80, 0x20, 0x10, 0x01


def _nack() -> OSError:
    return OSError(NACK, "Remote I/O error (NACK)")


@dataclass
class BusCounters:
    transactions: int = 0
    bytes_written: int = 0
    bytes_read: int = 0

    @property
    def bytes(self) -> int:
        return self.bytes_written + self.bytes_read


class PCA9685Chip:
    def __init__(self, address: int = 0x40, oscillator_hz: float = 25_000_000.0):
        self.address = address
        self.oscillator_hz = oscillator_hz
        self.prescale_writes_ignored = 0
        self.oe_high = False  # /OE pin: pulled high = outputs disabled
        self.power_on_reset()

    def power_on_reset(self) -> None:
        """What the chip does when its supply dips below its reset level (servos pulling a battery down): every
        register back to its power-on value, so MODE1 reads SLEEP and every output is off."""
        self.regs = bytearray(256)
        self.regs[MODE1] = SLEEP | ALLCALL
        self.regs[MODE2] = 0x04
        for ch in range(16):
            self.regs[LED0 + 4 * ch + 3] = 0x10  # OFF_H full off
        self.regs[PRE_SCALE] = 0x1E
        self.pointer = 0
        self._pwm_was_active = False
        self.outputs = self._snapshot()

    def set_output_enable(self, enabled: bool) -> None:
        """The /OE pin, as a GPIO drives it: enabled = pulled low."""
        self.oe_high = not enabled

    # -------------------------------------------------------------------------------------- the bus side

    def write(self, data: bytes) -> None:
        """One I2C write transaction (START, address, data..., STOP)."""
        if not data:
            return  # an address-only probe: ACK
        reg = data[0]
        self._check_address(reg)
        self.pointer = reg
        for byte in data[1:]:
            self._write_register(self.pointer, byte)
            self._advance()
        self.outputs = self._snapshot()  # OCH = 0: outputs change at STOP

    def read(self, n: int) -> bytes:
        out = bytearray()
        for _ in range(n):
            out.append(0 if ALL_LED <= self.pointer <= 0xFD else self.regs[self.pointer])
            self._advance()
        return bytes(out)

    def _check_address(self, reg: int) -> None:
        if 0x46 <= reg <= 0xF9 or reg == TEST_MODE:
            raise _nack()

    def _advance(self) -> None:
        if not self.regs[MODE1] & AI:
            return
        p = self.pointer
        self.pointer = 0x00 if p in (0x45, 0xFE, 0xFF) else p + 1

    def _write_register(self, reg: int, value: int) -> None:
        if reg == MODE1:
            self._write_mode1(value)
        elif reg == PRE_SCALE:
            if self.regs[MODE1] & SLEEP:
                self.regs[PRE_SCALE] = max(3, value)
            else:
                self.prescale_writes_ignored += 1  # the datasheet: writes blocked while awake
        elif ALL_LED <= reg <= 0xFD:
            for ch in range(16):
                self.regs[LED0 + 4 * ch + (reg - ALL_LED)] = value
        elif reg == TEST_MODE or 0x46 <= reg <= 0xF9:
            raise _nack()
        else:
            self.regs[reg] = value

    def _write_mode1(self, value: int) -> None:
        old = self.regs[MODE1]
        new = value & ~RESTART & 0xFF
        if not old & SLEEP and new & SLEEP and self._any_pwm_active():
            new |= RESTART  # hardware sets RESTART when it goes to sleep with PWM running
        elif old & RESTART and value & RESTART and not new & SLEEP:
            new &= ~RESTART  # writing 1 clears RESTART and restarts the PWM
        elif old & RESTART:
            new |= RESTART  # writing 0 does nothing
        self.regs[MODE1] = new

    def _any_pwm_active(self) -> bool:
        return any(not self.regs[LED0 + 4 * ch + 3] & 0x10 for ch in range(16))

    # ------------------------------------------------------------------------------------ the pin side

    def _snapshot(self) -> list[tuple[int, int]]:
        out = []
        for ch in range(16):
            b = self.regs[LED0 + 4 * ch : LED0 + 4 * ch + 4]
            out.append((b[0] | (b[1] << 8), b[2] | (b[3] << 8)))
        return out

    @property
    def running(self) -> bool:
        return not self.regs[MODE1] & SLEEP and not self.regs[MODE1] & RESTART

    @property
    def frequency_hz(self) -> float:
        return self.oscillator_hz / (4096.0 * (self.regs[PRE_SCALE] + 1))

    def pulse_us(self, channel: int) -> float | None:
        """High time of an output (us); None when the output is off, 'full on' is the whole period."""
        if not self.running or self.oe_high:
            return None
        on, off = self.outputs[channel]
        if off & 0x1000:
            return None
        period_us = 1e6 / self.frequency_hz
        if on & 0x1000:
            return period_us
        return ((off & 0xFFF) - (on & 0xFFF)) % 4096 * period_us / 4096.0


@dataclass
class FakeI2C:
    """The subset of Blinka's ``busio.I2C`` that adafruit_bus_device uses, over emulated chips.

    ``fail_writes`` makes the next N writes raise OSError (a NACK, a loose wire) for fault tests.
    """

    devices: dict[int, object] = field(default_factory=dict)
    counters: BusCounters = field(default_factory=BusCounters)
    fail_writes: int = 0
    locked: bool = False

    def try_lock(self) -> bool:
        if self.locked:
            return False
        self.locked = True
        return True

    def unlock(self) -> None:
        self.locked = False

    def _device(self, address: int):
        dev = self.devices.get(address)
        if dev is None:
            raise _nack()
        return dev

    def writeto(self, address: int, buffer, *, start: int = 0, end: int | None = None) -> None:
        data = bytes(buffer[start : len(buffer) if end is None else end])
        self.counters.transactions += 1
        self.counters.bytes_written += len(data) + 1  # + the address byte
        if self.fail_writes > 0:
            self.fail_writes -= 1
            raise _nack()
        self._device(address).write(data)

    def readfrom_into(self, address: int, buffer, *, start: int = 0, end: int | None = None) -> None:
        end = len(buffer) if end is None else end
        self.counters.transactions += 1
        self.counters.bytes_read += end - start + 1
        buffer[start:end] = self._device(address).read(end - start)

    def writeto_then_readfrom(
        self, address, buffer_out, buffer_in, *, out_start=0, out_end=None, in_start=0, in_end=None, stop=False
    ) -> None:
        out = bytes(buffer_out[out_start : len(buffer_out) if out_end is None else out_end])  # copy first: the
        in_end = len(buffer_in) if in_end is None else in_end  # driver passes one buffer as both out and in
        self.counters.transactions += 1
        self.counters.bytes_written += len(out) + 1
        self.counters.bytes_read += in_end - in_start + 1
        dev = self._device(address)
        dev.write(out)
        buffer_in[in_start:in_end] = dev.read(in_end - in_start)

    def scan(self) -> list[int]:
        return sorted(self.devices)
