"""Who may move the robot when several consoles drive it at once (the TCP console, the keyboard, a gamepad, the
phone page). The rule runs inside the tick, in the loop's thread, so two consoles never race:

* What stops the robot or keeps it still (``stop``, ``stand``, ``rest``, ``limp``, ``vel 0 0``) is taken from
  every console, always: any hand may stop the robot.
* Motion (``walk``, ``vel``, ``gait``, ``speed``, ``turn``) comes from one console at a time. A hold-to-move
  control (the gamepad's deadman button, a finger on the page's joystick) *holds* the robot while it is held:
  the first one held wins, and until it lets go every other console's motion is refused, with the reason.
* Letting go stops: when the holder lets go, or is lost, and its commands set the robot walking, the robot
  stands at that tick.
* A console's deadman stands only a walk it started (``driver``): the TCP console's silence does not stand a
  robot that the gamepad drives.
"""

from __future__ import annotations

from stoch_pi.errors import InputError

STILL = frozenset({"stop", "stand", "rest", "limp"})
ASKING = frozenset({"status", "help", "ping", "quit"})


def keeps_still(command: str, argument) -> bool:
    """A command any console may give at any time."""
    return command in STILL or (command == "vel" and not any(argument))


class Arbiter:
    def __init__(self):
        self.holder: str | None = None  # the hold-to-move console holding the robot, if any
        self.driver: str | None = None  # the console whose command the robot obeys now

    def admit(self, source: str, command: str, argument=None) -> None:
        """Raise InputError (a refusal; nothing changes) if ``source`` may not give this command now."""
        if command in ASKING or keeps_still(command, argument):
            return
        if self.holder is not None and self.holder != source:
            raise InputError(f"the {self.holder} holds the robot: {source} may stop, stand, rest or limp it, "
                             f"and move it once the {self.holder} lets go")  # fmt: skip

    def applied(self, source: str, command: str) -> None:
        if command not in ASKING:
            self.driver = source

    def hold(self, source: str) -> None:
        """A hold-to-move control pressed: ``source`` alone may move the robot until it lets go."""
        if self.holder is not None and self.holder != source:
            raise InputError(f"the {self.holder} holds the robot; let go there first")
        self.holder = source

    def let_go(self, source: str, runtime) -> bool:
        """The hold-to-move control released, or its console lost: the robot stands if this console set it
        walking. True if it was asked to stand."""
        from stoch_pi.control.controller import Mode

        if self.holder == source:
            self.holder = None
        c = runtime.controller
        if self.driver == source and (c.mode is Mode.WALK or c.walking_next):
            c.request_mode(Mode.STAND)
            return True
        return False
