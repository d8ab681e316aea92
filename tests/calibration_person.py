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
    """Jogs a joint to an angle by watching it (the emulated robot's 'eyes' line), as a person would: try a
    step, see which way and how far the joint went, then press what the rest of the way needs. ``press``
    takes a string of keys, pressed in order."""

    def __init__(self, press, screen, wait):
        self.press, self.screen, self.wait = press, screen, wait  # ``wait`` is in the robot's time

    def eyes(self):
        """Look until the joint has stopped moving (the pulse has reached its target and three looks at least
        50 ms of the robot's time apart agree), as a person would; at most 40 looks (a long jog takes the slew a
        while)."""
        looks: list[float] = []
        for _ in range(40):
            self.wait(0.05)
            lines = self.screen()
            slewing = read(lines, r"pulse\s+(\d+\.\d) us") != read(lines, r"target\s+(\d+\.\d) us")
            seen = read(lines, r"eyes .*?:\s*([+-]?\d+\.\d+) deg")
            if seen is None:  # a screen caught half drawn
                continue
            looks.append(float(seen))
            if not slewing and len(looks) >= 3 and len(set(looks[-3:])) == 1:
                break
        return looks[-1]

    def jog_to(self, target):
        """Power the joint, see how far and which way one coarse key moves it, then press as many keys as the
        distance needs before looking again (a few looks per joint, not one per key), until it is there or as
        close as one fine key can get it (a fine key's step, learnt as it goes, is a pulse count or two)."""
        self.press("d")  # power the joint (it jumps to its pulse)
        before = self.eyes()
        self.press("D")
        after = self.eyes()
        per_coarse = after - before  # degrees per coarse key, signed
        per_fine = abs(per_coarse) / 10.0  # a first guess
        err = target - after
        for _ in range(20):
            if abs(err) < 0.25 or abs(err) <= 0.5 * per_fine + 0.01:
                return
            up = (err * per_coarse > 0) or abs(per_coarse) < 0.5  # hardly moved (at a stop?): feel the way
            coarse = int(abs(err) / abs(per_coarse)) if abs(per_coarse) >= 0.5 else 0
            fine = max(1, round((abs(err) - coarse * abs(per_coarse)) / max(per_fine, 1e-3)))
            self.press(("D" if up else "A") * coarse + ("d" if up else "a") * fine)
            before, err = err, target - self.eyes()
            if coarse == 0 and fine == 1 and before != err:  # at most twice a tenth of a coarse key: a look
                per_fine = min(abs(before - err), abs(per_coarse) / 5.0)  # at a joint still settling must not widen it
        raise AssertionError(f"could not jog the joint to {target} deg (at {target - err:.2f})")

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
            eyes = read(lines, r"eyes .*?:\s*([+-]?\d+\.\d+) deg")
            if pulse is not None and eyes is not None:  # a screen caught half drawn has one without the other
                eyes = float(eyes)
                lo = (float(pulse), eyes) if lo is None or float(pulse) < lo[0] else lo
                hi = (float(pulse), eyes) if hi is None or float(pulse) > hi[0] else hi
            if any("y/n" in line for line in lines):
                break
        self.press("y" if hi[1] > lo[1] else "n")
