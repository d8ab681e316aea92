"""The console protocol, the TCP server, the watchdog and the unit file (no robot needed: null backend)."""

import contextlib
import itertools
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stoch_pi.console.protocol import MAX_LINE, handle_line, parse
from stoch_pi.errors import InputError


@settings(max_examples=500)
@given(st.binary(max_size=400))
def test_parsing_is_total_any_bytes_give_a_request_or_one_input_error(data):
    try:
        parse(data)
    except InputError as exc:
        assert "\n" not in str(exc)


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("", "empty"),
        ("jump", "unknown command"),
        ("speed", "exactly one"),
        ("speed fast", "needs a number"),
        ("speed 9", "must be in"),
        ("speed nan", "must be in"),
        ("turn -400", "must be in"),
        ("turn inf", "must be in"),
        ("vel 0.3", "two arguments"),
        ("vel -0.1 0", "vel VX must be in"),
        ("vel 0.2 nan", "vel WZ must be in"),
        ("walk now", "takes no argument"),
        ("gait ../../etc", "bad gait name"),
        (b"\xff\xfe", "ASCII"),
        ("x" * (MAX_LINE + 1), "longer"),
    ],
)
def test_bad_lines_are_refused_with_a_reason(line, match):
    with pytest.raises(InputError, match=match):
        parse(line)


def test_good_lines_parse():
    assert parse("  Speed 1.2 ").argument == 1.2
    assert parse("gait bound").argument == "bound"
    assert parse("turn -12.5").argument == -12.5
    assert parse("vel 0.3 -10").argument == (0.3, -10.0)


@pytest.fixture
def loop(synthetic_library):
    """A real-time loop on the null backend, ticking in a thread as the service's would."""
    from stoch_pi.control.controller import Controller
    from stoch_pi.control.loop import Runtime
    from stoch_pi.control.safety import Safety
    from stoch_pi.hal.null import NullBackend

    # the console is under test, not the machine: a busy CI machine's late ticks must not become overrun faults
    safety = Safety(enabled_checks=("tilt", "tracking", "sensor", "wiring"))
    rt = Runtime(NullBackend(rate_hz=200.0, realtime=True), Controller(synthetic_library, "trot"), safety)
    thread = threading.Thread(target=rt.run, daemon=True)
    thread.start()
    yield rt
    rt.stop_requested.set()
    thread.join(2)


def test_commands_take_effect_at_the_next_tick_and_bad_ones_change_nothing(loop):
    before = handle_line("status", loop)
    reply = handle_line("walk", loop)
    assert reply["ok"] and reply["applied_tick"] >= before["loop"]["ticks"]
    bad = handle_line("gait moonwalk", loop)
    assert not bad["ok"] and "no gait named" in bad["error"]
    assert handle_line("status", loop)["gait"] == "trot"
    handle_line("gait walk", loop)
    assert handle_line("status", loop)["gait"] == "walk"


def _client(port):
    s = socket.create_connection(("127.0.0.1", port), timeout=3)
    return s, s.makefile("rwb")


def _ask(f, line: bytes):
    import json

    f.write(line + b"\n")
    f.flush()
    return json.loads(f.readline())


def test_the_tcp_console_survives_garbage_and_keeps_the_loop_ticking(loop):
    import random

    from stoch_pi.console.tcp import TcpConsole

    console = TcpConsole(loop, "127.0.0.1", 0, max_clients=2).start()
    port = console.address[1]
    try:
        s, f = _client(port)
        ticks0 = _ask(f, b"status")["loop"]["ticks"]
        rng = random.Random(1)
        alphabet = b"abcdefghijklmnopqrstuvwxyz0123456789 .-+\t\x00\xff\x7f"
        words = [b"gait", b"speed", b"turn", b"walk", b"status", b"rest", b"nan", b"1e9", b"-0.5"]
        errors = 0
        for i in range(10_000):
            if i % 3:
                line = bytes(rng.choice(alphabet) for _ in range(rng.randint(0, 40)))
            else:
                line = b" ".join(rng.choice(words) for _ in range(rng.randint(1, 3)))
            line = line.replace(b"\n", b"").replace(b"\r", b"")
            if line.strip() == b"quit":
                continue
            reply = _ask(f, line)
            errors += not reply["ok"]
        status = _ask(f, b"status")
        assert status["ok"] and status["loop"]["ticks"] > ticks0 and errors > 5000
        # oversize lines are refused and the connection still works
        assert not _ask(f, b"x" * 5000)["ok"]
        assert _ask(f, b"ping")["ok"]
        # a third client is refused cleanly once both slots are proven (a silent one would be evicted)
        s2, f2 = _client(port)
        assert _ask(f2, b"ping")["ok"]
        s3, f3 = _client(port)
        assert "too many clients" in f3.readline().decode()
        for sock in (s, s2, s3):
            sock.close()
    finally:
        console.close()


def test_a_non_loopback_console_needs_a_token_and_checks_it(loop, tmp_path):
    from stoch_pi.console.tcp import TcpConsole, read_token

    with pytest.raises(InputError, match="needs --token-file"):
        TcpConsole(loop, "0.0.0.0", 0)
    token_file = tmp_path / "token"
    token_file.write_text("s3cret-token-0123456789")
    token_file.chmod(0o644)
    with pytest.raises(InputError, match="owner only"):
        read_token(token_file)
    token_file.chmod(0o600)
    console = TcpConsole(loop, "127.0.0.1", 0, token=read_token(token_file)).start()
    try:
        s, f = _client(console.address[1])
        assert not _ask(f, b"status")["ok"]  # not authenticated: refused and closed
        s, f = _client(console.address[1])
        assert _ask(f, b"auth s3cret-token-0123456789")["ok"] and _ask(f, b"status")["ok"]
        s.close()
    finally:
        console.close()


def test_the_deadman_stops_a_walk_without_commands(loop):
    from stoch_pi.console.tcp import TcpConsole
    from stoch_pi.control.controller import Mode

    console = TcpConsole(loop, "127.0.0.1", 0, deadman_s=0.3).start()
    try:
        s, f = _client(console.address[1])
        _ask(f, b"walk")
        deadline = time.monotonic() + 3
        while loop.controller.mode is not Mode.WALK and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.8)
        assert loop.controller.mode is Mode.STAND and console.deadman_trips >= 1
        s.close()
    finally:
        console.close()


def test_the_watchdog_pings_while_ticking_and_stops_when_the_loop_stalls(synthetic_library):
    from stoch_pi.control.controller import Controller
    from stoch_pi.control.loop import Runtime
    from stoch_pi.hal.null import NullBackend
    from stoch_pi.service import Notifier

    path = os.path.join(tempfile.mkdtemp(), "notify")
    server = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    server.bind(path)
    server.settimeout(0.05)
    notifier = Notifier({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "200000"})  # ping every 0.1 s
    stall = threading.Event()

    def staller(record):
        while stall.is_set() and not rt.stop_requested.is_set():
            time.sleep(0.01)

    rt = Runtime(NullBackend(rate_hz=200.0, realtime=True), Controller(synthetic_library, "trot"))
    rt.observers += [notifier, staller]
    notifier.ready()
    thread = threading.Thread(target=rt.run, daemon=True)
    thread.start()

    def collect(seconds):
        got, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            with contextlib.suppress(TimeoutError):
                got.append((time.monotonic(), server.recv(64).decode()))
        return got

    try:
        first = collect(1.0)
        assert first[0][1].startswith("READY=1")
        pings = [t for t, m in first if m == "WATCHDOG=1"]
        assert 7 <= len(pings) <= 12
        gaps = [b - a for a, b in itertools.pairwise(pings)]
        assert all(0.05 < g < 0.2 for g in gaps)
        stall.set()
        collect(0.2)
        assert [m for _, m in collect(0.6) if m == "WATCHDOG=1"] == []
    finally:
        rt.stop_requested.set()
        stall.clear()
        thread.join(2)
        server.close()


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze not installed")
def test_the_unit_file_passes_systemd_analyze_verify(tmp_path):
    from stoch_pi.install import unit_text

    unit = tmp_path / "stoch-pi.service"
    unit.write_text(unit_text(sys.executable))  # an executable that exists here
    proc = subprocess.run(["systemd-analyze", "verify", str(unit)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    text = unit.read_text()
    for needed in ("Type=notify", "WatchdogSec=", "Restart=on-failure", "NoNewPrivileges=yes", "ProtectSystem="):
        assert needed in text


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze not installed")
def test_the_units_exposure_is_at_most_3_5(tmp_path):
    """``systemd-analyze security`` had rated the unit 7.7 EXPOSED; the service keeps the devices it needs."""
    import re

    from stoch_pi.install import unit_text

    unit = tmp_path / "stoch-pi.service"
    unit.write_text(unit_text(sys.executable))
    proc = subprocess.run(["systemd-analyze", "security", "--offline=yes", str(unit)], capture_output=True, text=True)
    if "--offline" in proc.stderr:
        pytest.skip(f"this systemd-analyze cannot rate a unit file offline: {proc.stderr.strip()}")
    found = re.search(r"Overall exposure level for stoch-pi.service: ([0-9.]+)", proc.stdout)
    assert found is not None, proc.stdout + proc.stderr
    assert float(found.group(1)) <= 3.5, proc.stdout
    text = unit.read_text()
    for device in ("/dev/i2c-1", "/dev/spidev0.0", "/dev/gpiomem"):
        assert f"DeviceAllow={device} rw" in text
    assert "ReadWritePaths=/run/lock" in text  # the robot's lock (robot_lock.py)


def test_install_service_writes_the_unit_and_config_under_a_root(tmp_path):
    from stoch_pi.install import install_service

    actions = install_service(root=tmp_path, dry_run=True)
    assert not (tmp_path / "etc").exists() and len(actions) == 2
    install_service(root=tmp_path, executable="/usr/bin/true")
    assert "ExecStart=/usr/bin/true run" in (tmp_path / "etc/systemd/system/stoch-pi.service").read_text()
    assert "backend: hardware" in (tmp_path / "etc/stoch-pi/config.yaml").read_text()


def _hostile_clients(port, stop_event):
    """Every way one client could hurt another, at once: a pipelining hog, a non-reader, silent sockets and a
    slow sender that never ends its line. Returns the sockets to close."""
    socks, threads = [], []

    def hog():
        s = socket.create_connection(("127.0.0.1", port))
        socks.append(s)
        with contextlib.suppress(OSError):
            s.sendall(b"ping\n" * 20_000)
            while not stop_event.is_set() and s.recv(65536):
                pass

    def non_reader():
        s = socket.create_connection(("127.0.0.1", port))
        socks.append(s)
        with contextlib.suppress(OSError):
            s.sendall(b"status\n" * 30_000)  # 210 KB; it never reads a reply

    def slow_sender():
        s = socket.create_connection(("127.0.0.1", port))
        socks.append(s)
        with contextlib.suppress(OSError):
            while not stop_event.wait(0.1):
                s.send(b"x" * 10)  # 100 bytes/s, no newline

    for target in (hog, non_reader, slow_sender):
        threads.append(threading.Thread(target=target, daemon=True))
    for _ in range(4):
        socks.append(socket.create_connection(("127.0.0.1", port)))  # silent
    for t in threads:
        t.start()
    return socks


@pytest.mark.parametrize("token", [None, "a-token-of-at-least-16"])
def test_stop_from_the_operator_is_applied_within_5_ticks_whatever_the_others_do(loop, token):
    from stoch_pi.console.tcp import TcpConsole

    console = TcpConsole(loop, "127.0.0.1", 0, token=token, auth_timeout_s=0.5).start()
    port = console.address[1]
    done = threading.Event()
    socks = _hostile_clients(port, done)
    try:
        time.sleep(0.3)  # let them all connect and start
        s, f = _client(port)
        if token:
            assert _ask(f, f"auth {token}".encode())["ok"]
        worst = 0
        for _ in range(10):
            assert _ask(f, b"walk")["ok"]
            time.sleep(0.05)
            sent_at = loop.ticks
            reply = _ask(f, b"stop")
            assert reply["ok"] and reply["mode"] == "stand"
            worst = max(worst, reply["applied_tick"] - sent_at)
        assert worst <= 5, worst
        print(f"stop applied within {worst} ticks of sending (token={bool(token)})")
        if token:  # none of the others ever authenticated: all dropped, by their first line or the timeout
            assert console.connected == 1
        s.close()
    finally:
        done.set()
        for sock in socks:
            with contextlib.suppress(OSError):
                sock.close()
        console.close()


def test_silent_sockets_cannot_take_the_operators_slot(loop):
    from stoch_pi.console.tcp import TcpConsole

    console = TcpConsole(loop, "127.0.0.1", 0, token="a-token-of-at-least-16", auth_timeout_s=60.0).start()
    port = console.address[1]
    silent = [socket.create_connection(("127.0.0.1", port)) for _ in range(4)]
    try:
        time.sleep(0.2)
        s, f = _client(port)  # the slots are full of unauthenticated sockets: the oldest gives way
        assert _ask(f, b"auth a-token-of-at-least-16")["ok"] and _ask(f, b"ping")["ok"]
        assert console.evicted == 1
        s.close()
    finally:
        for sock in silent:
            sock.close()
        console.close()


def test_only_valid_commands_feed_the_deadman(loop):
    from stoch_pi.console.tcp import TcpConsole

    console = TcpConsole(loop, "127.0.0.1", 0, deadman_s=0.3).start()
    try:
        s, f = _client(port := console.address[1])
        assert port and _ask(f, b"walk")["ok"]
        time.sleep(0.5)  # the soft start is done; the deadman may have fired: walk again, then only garbage
        assert _ask(f, b"walk")["ok"]
        t_end = time.monotonic() + 0.8
        while time.monotonic() < t_end:
            assert not _ask(f, b"")["ok"] and not _ask(f, b"moonwalk")["ok"]
            time.sleep(0.02)
        assert console.deadman_trips >= 1 and _ask(f, b"status")["mode"] == "stand"
        s.close()
    finally:
        console.close()


def test_status_statistics_are_computed_outside_the_tick(loop):
    """The tick only copies the timing rings; percentiles over 2 x 4096 samples are the asker's work."""
    from stoch_pi.control.clock import StatsSnapshot

    in_tick = loop.submit(lambda rt: {"ok": True, **rt.status()})
    assert isinstance(in_tick["loop"], StatsSnapshot)
    reply = handle_line("status", loop)
    assert reply["loop"]["ticks"] > 0 and "period_us_p99" in reply["loop"]


def test_a_stopped_loop_is_an_error_reply_not_a_hang(synthetic_library):
    from stoch_pi.console.tcp import TcpConsole
    from stoch_pi.control.controller import Controller
    from stoch_pi.control.loop import Runtime
    from stoch_pi.hal.null import NullBackend

    idle = Runtime(NullBackend(rate_hz=100.0, realtime=True), Controller(synthetic_library, "trot"))  # never ticks
    console = TcpConsole(idle, "127.0.0.1", 0).start()
    try:
        s, f = _client(console.address[1])
        t0 = time.monotonic()
        reply = _ask(f, b"status")
        assert not reply["ok"] and "did not answer" in reply["error"] and time.monotonic() - t0 < 2.5
        s.close()
    finally:
        console.close()


def _replies_until_closed(sock) -> list[dict]:
    import json

    data = b""
    while chunk := sock.recv(65536):
        data += chunk
    return [json.loads(line) for line in data.splitlines()]


@pytest.mark.parametrize(
    ("sent", "commands"),
    [(b"walk\nstop\n", ["walk", "stop"]), (b"gait walk\nspeed 1.2\nturn 0\n", ["gait", "speed", "turn"]),
     (b"walk\nstop", ["walk", "stop"])],  # the last line without its newline is a line too
)  # fmt: skip
def test_lines_piped_before_end_of_input_are_all_applied_and_answered(loop, sent, commands):
    """``printf 'walk\\nstop\\n' | nc -q1 HOST PORT``: the server had dropped the client at end of input with lines
    still buffered, leaving the robot walking; now each is applied in order and answered, then it closes."""
    from stoch_pi.console.tcp import TcpConsole

    console = TcpConsole(loop, "127.0.0.1", 0).start()
    try:
        s = socket.create_connection(("127.0.0.1", console.address[1]), timeout=3)
        s.sendall(sent)
        s.shutdown(socket.SHUT_WR)
        replies = _replies_until_closed(s)
        s.close()
        assert [r.get("command") for r in replies] == commands and all(r["ok"] for r in replies), replies
        assert handle_line("status", loop)["mode"] == ("stand" if commands[-1] == "stop" else "limp")
        if commands[0] == "gait":
            assert handle_line("status", loop)["speed_target"] == 1.2
    finally:
        console.close()


def test_a_request_the_loop_did_not_take_in_time_is_never_applied(synthetic_library):
    """The loop stalls (a paused process); the asker gives up: the command must not be applied when the loop
    comes back (it was: "did not answer in time", and a second later the robot walked)."""
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.hal.null import NullBackend

    rt = Runtime(NullBackend(rate_hz=100.0), Controller(synthetic_library, "trot"))
    rt.run(0.1)
    reply = rt.submit(lambda r: r.request_mode(Mode.WALK) or {"ok": True}, 0.05)
    assert not reply["ok"] and "not applied" in reply["error"]
    rt.run(1.0)
    assert rt.controller.mode is Mode.LIMP


def test_a_console_request_withdrawn_on_timeout_is_not_applied_later(synthetic_library, monkeypatch):
    from stoch_pi.console import tcp
    from stoch_pi.control.controller import Controller
    from stoch_pi.control.loop import Runtime
    from stoch_pi.hal.null import NullBackend

    monkeypatch.setattr(tcp, "LOOP_TIMEOUT_S", 0.1)
    rt = Runtime(NullBackend(rate_hz=100.0), Controller(synthetic_library, "trot"))  # not ticking: stalled
    console = tcp.TcpConsole(rt, "127.0.0.1", 0).start()
    try:
        s, f = _client(console.address[1])
        reply = _ask(f, b"walk")
        assert not reply["ok"] and "not applied" in reply["error"]
        rt.run(1.0)  # the loop comes back
        assert str(rt.controller.mode) == "limp"
        s.close()
    finally:
        console.close()


def test_status_polls_do_not_feed_the_deadman(loop):
    """The keyboard console polls ``status`` five times a second: that must not keep a walk alive."""
    from stoch_pi.console.tcp import TcpConsole

    console = TcpConsole(loop, "127.0.0.1", 0, deadman_s=0.3).start()
    try:
        s, f = _client(console.address[1])
        assert _ask(f, b"walk")["ok"]
        t_end = time.monotonic() + 2.5
        while time.monotonic() < t_end and console.deadman_trips == 0:
            assert _ask(f, b"status")["ok"]
            time.sleep(0.05)
        assert console.deadman_trips >= 1
        s.close()
    finally:
        console.close()


def test_a_newcomer_takes_the_slot_of_the_client_silent_longest(loop):
    """Four phones whose Wi-Fi dropped (proven, then silent, no FIN): the operator had been locked out for up to
    the idle timeout. A newcomer takes the slot of the one silent longest; the live ones keep theirs."""
    from stoch_pi.console.tcp import SILENT_EVICT_S, TcpConsole

    console = TcpConsole(loop, "127.0.0.1", 0, max_clients=4).start()
    port = console.address[1]
    gone = [_client(port) for _ in range(4)]
    try:
        for _, f in gone:
            assert _ask(f, b"ping")["ok"]
        time.sleep(SILENT_EVICT_S + 0.2)
        s, f = _client(port)
        assert _ask(f, b"ping")["ok"] and console.evicted == 1
        evicted = json.loads(gone[0][1].readline())
        assert not evicted["ok"] and "silent" in evicted["error"]
        keepalive = s.getsockopt(socket.SOL_SOCKET, socket.SO_KEEPALIVE)
        server_side = next(c.sock for c in console._clients.values() if c.sock.getpeername() == s.getsockname())
        assert keepalive == 0 and server_side.getsockopt(socket.SOL_SOCKET, socket.SO_KEEPALIVE) == 1
        s.close()
    finally:
        for sock, _ in gone:
            sock.close()
        console.close()


def test_install_service_refuses_an_executable_the_service_cannot_reach(tmp_path):
    """A venv in ~ (the README's old path) made a unit that could not start: ProtectHome=yes."""
    from stoch_pi.install import install_service

    with pytest.raises(InputError, match="home directory, which the service cannot reach"):
        install_service(root=tmp_path, executable="/home/pi/stoch/bin/stoch-pi")
    assert not (tmp_path / "etc").exists()


def test_vel_from_stand_walks_and_turn_says_when_it_applies(synthetic_library):
    """`vel VX WZ` with motion asked for, from stand, starts walking (a cmd_vel user expects it); `turn` and
    `speed` while standing say they apply from the next walk (they had replied ok and nothing moved)."""
    from stoch_pi.console.protocol import in_tick
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.hal.null import NullBackend
    from tests.conftest import with_test_steering

    rt = Runtime(NullBackend(rate_hz=100.0), Controller(with_test_steering(synthetic_library), "trot"))
    rt.request_mode(Mode.STAND)
    rt.run(2.0)

    def console(line):  # what the loop runs for a console line
        return in_tick(parse(line))(rt)

    turn = console("turn 5")
    assert turn["ok"] and "next walk" in turn["note"] and turn["mode"] == "stand"
    vel = console("vel 0.3 0")
    assert vel["ok"] and vel["mode"] == "walk", vel
    rt.run(1.0)
    assert rt.controller.mode is Mode.WALK and console("vel 0 0")["mode"] == "stand"


def test_console_commands_and_deadman_stops_are_logged(loop, caplog):
    from stoch_pi.console.tcp import TcpConsole

    console = TcpConsole(loop, "127.0.0.1", 0, deadman_s=0.3).start()
    try:
        with caplog.at_level("INFO", logger="stoch_pi.console"):
            s, f = _client(console.address[1])
            assert _ask(f, b"walk")["ok"] and _ask(f, b"status")["ok"]
            deadline = time.monotonic() + 3
            while console.deadman_trips == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            s.close()
    finally:
        console.close()
    messages = [r.getMessage() for r in caplog.records]
    assert any("'walk' -> ok" in m and "127.0.0.1:" in m for m in messages), messages
    assert not any("'status'" in m for m in messages) and any("deadman" in m for m in messages)


def test_the_keyboards_arrows_step_from_what_the_robot_is_doing(steerable_library):
    """Walking on `w` at the gait's own cadence, Up had sent `vel 0.05 0` (from zero) and slowed the robot."""
    import curses

    from stoch_pi.console.keyboard import current_velocity, key_to_line
    from stoch_pi.control.controller import Controller, Mode
    from stoch_pi.control.loop import Runtime
    from stoch_pi.hal.null import NullBackend

    rt = Runtime(NullBackend(rate_hz=100.0), Controller(steerable_library, "trot"))
    rt.request_mode(Mode.WALK)
    rt.run(3.0)
    status = rt.status()
    assert status["vel"] is None and status["vx_mps"] > 0.3
    line = key_to_line(curses.KEY_UP, [], current_velocity(status))
    assert line == f"vel {status['vx_mps'] + 0.05:.2f} 0.0"


def test_the_keyboard_consoles_link_reconnects_and_never_replays_a_line(loop):
    """The runtime went away under an open console (a service restart): ConnectionError, no reconnect. Now the
    link says it is disconnected, drops that line, and connects again once the console is back."""
    from stoch_pi.console.keyboard import TcpLink
    from stoch_pi.console.tcp import TcpConsole

    console = TcpConsole(loop, "127.0.0.1", 0).start()
    port = console.address[1]
    link = TcpLink("127.0.0.1", port)
    assert link.send("status")["ok"]
    console.close()
    gone = link.send("walk")
    assert not gone["ok"] and gone["disconnected"] and "was not sent" in gone["error"]
    assert not link.send("status")["ok"]  # still nobody there
    again = TcpConsole(loop, "127.0.0.1", port).start()
    try:
        back = link.send("status")
        assert back["ok"] and back["mode"] != "walk"  # the walk sent while away was never applied
    finally:
        link.close()
        again.close()
