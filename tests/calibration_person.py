"""A simulated person at the calibration session: reads the screen, presses keys (used by the tests)."""

import re

REFERENCE = {"hip": 30.0, "knee": 40.0}


def read(lines, pattern):
    for line in lines:
        m = re.search(pattern, line)
        if m:
            return m.group(1)
    return None


class Person:
    """Jogs a joint to an angle by watching it (the emulated robot's 'eyes' line), as a person would:
    try a step, see which way the joint went, then home in, coarse first, then fine."""

    def __init__(self, press, screen, wait):
        self.press, self.screen, self.wait = press, screen, wait

    def eyes(self):
        """Look until the joint has stopped moving (three looks over 0.1 s agree), as a person would; at most
        0.5 s."""
        looks: list[float] = []
        for _ in range(10):
            self.wait(0.05)
            looks.append(float(read(self.screen(), r"eyes .*?:\s*([+-]?\d+\.\d+) deg")))
            if len(looks) >= 3 and looks[-1] == looks[-2] == looks[-3]:
                break
        return looks[-1]

    def jog_to(self, target):
        self.press("d")  # power the joint (it jumps to its pulse), then see which way a key moves it
        before = self.eyes()
        self.press("D")
        after = self.eyes()
        sign = 1.0 if after > before else -1.0  # degrees per key, signed
        for _ in range(60):
            err = target - self.eyes()
            if abs(err) < 0.25:
                return
            coarse = abs(err) > 6.0
            key = ("D" if err * sign > 0 else "A") if coarse else ("d" if err * sign > 0 else "a")
            self.press(key)

    def calibrate_joint(self, kind, auto):
        self.jog_to(0.0)
        self.press("\n")
        if not auto:
            self.jog_to(REFERENCE[kind])
            self.press("\n")
            return
        lo = hi = None
        for _ in range(200):  # watch the sweep: where is the joint at the lowest and the highest pulse
            self.wait(0.1)
            lines = self.screen()
            pulse = read(lines, r"pulse\s+(\d+\.\d)")
            if pulse is not None:
                eyes = float(read(lines, r"eyes .*?:\s*([+-]?\d+\.\d+) deg"))
                lo = (float(pulse), eyes) if lo is None or float(pulse) < lo[0] else lo
                hi = (float(pulse), eyes) if hi is None or float(pulse) > hi[0] else hi
            if any("y/n" in line for line in lines):
                break
        self.press("y" if hi[1] > lo[1] else "n")
