"""The CAN wire: config, virtual and can_remote buses, the server's lifecycle, frame logging."""

from __future__ import annotations

import os
import signal
import socket
import statistics
import subprocess
import sys
import textwrap
import time
import uuid
import warnings
from pathlib import Path

import can
import dronecan
import pytest

from drivers.can_bus import (
    DEFAULT_REMOTE_PORT,
    CanConfig,
    CanConfigError,
    CanOpenError,
    CanRemoteServer,
    LoopbackMulticastBus,
    CanRemoteServerError,
    find_free_port,
    open_bus,
    open_logger,
)
from drivers.dronecan_codec import Decoder, encode_esc_status, encode_node_status, encode_raw_command

uavcan = dronecan.uavcan


def virtual_config(**kw) -> CanConfig:
    # a name that does not end in digits: python-can's BLF writer reads trailing digits as
    # the channel number (a 16-bit field), so a random hex tail like ...524374 broke it
    return CanConfig("virtual", f"test-{uuid.uuid4().hex}-bus", **kw)


def recv_decoded(bus: can.BusABC, decoder: Decoder, n: int, timeout_s: float = 2.0) -> list:
    """Receive frames until ``n`` messages are decoded (or the time is up)."""
    out = []
    deadline = time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < deadline:
        frame = bus.recv(timeout=0.05)
        if frame is not None and (msg := decoder.feed(frame)) is not None:
            out.append(msg)
    return out


def gone(pid: int) -> bool:
    """True when ``pid`` no longer runs (absent, or a zombie nobody reaped)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return True
    return state in ("Z", "X")


def wait_for(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


# --- CanConfig -------------------------------------------------------------------------------


def test_config_defaults_and_from_dict():
    cfg = CanConfig.from_dict({"interface": "socketcan", "channel": "can0"})
    assert cfg == CanConfig("socketcan", "can0", 1_000_000, False)
    cfg = CanConfig.from_dict({"interface": "virtual", "channel": 0, "bitrate": 500_000,
                               "receive_own_messages": True})
    assert cfg == CanConfig("virtual", "0", 500_000, True)


def test_config_errors_name_every_bad_field():
    with pytest.raises(CanConfigError) as info:
        CanConfig.from_dict({"interface": "nosuchcan", "bitrate": "fast", "receive_own_messages": 1,
                             "bustype": "virtual"}, where="thrusters.can")
    text = str(info.value)
    for expected in ("[thrusters.can].bustype: unknown key", "[thrusters.can].channel: missing",
                     "[thrusters.can].interface: unknown python-can interface 'nosuchcan'",
                     "[thrusters.can].bitrate: must be an integer", "[thrusters.can].receive_own_messages"):
        assert expected in text
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("kwargs, field", [
    (dict(interface="", channel="x"), "interface"),
    (dict(interface="virtual", channel=""), "channel"),
    (dict(interface="virtual", channel="x", bitrate=0), "bitrate"),
    (dict(interface="virtual", channel="x", bitrate=2_000_000), "bitrate"),
    (dict(interface="virtual", channel="x", bitrate=True), "bitrate"),
])
def test_config_checked_on_construction(kwargs, field):
    with pytest.raises(CanConfigError, match=field):
        CanConfig(**kwargs)


def test_config_rejects_non_table():
    with pytest.raises(CanConfigError, match=r"\[can\] must be a table"):
        CanConfig.from_dict(["virtual"])


# --- virtual bus, one process ----------------------------------------------------------------


def test_virtual_bus_carries_raw_commands_between_two_buses():
    cfg = virtual_config()
    with open_bus(cfg) as tx, open_bus(cfg) as rx:
        sent = [[-8191, 0, 8191, 5], [1, 2, 3, 4, 5, 6, 7, 8]]
        for tid, cmds in enumerate(sent):
            for frame in encode_raw_command(cmds, source_node_id=10, transfer_id=tid):
                tx.send(frame)
        decoder = Decoder()
        got = recv_decoded(rx, decoder, 2)
        assert [m.cmd for m in got] == [tuple(c) for c in sent]
        assert tx.recv(timeout=0.01) is None  # receive_own_messages is off by default
        assert got[0].timestamp_s > 0


def test_receive_own_messages():
    cfg = virtual_config(receive_own_messages=True)
    with open_bus(cfg) as bus:
        (frame,) = encode_raw_command([1], 1, 0)
        bus.send(frame)
        echo = bus.recv(timeout=1.0)
        assert echo is not None and bytes(echo.data) == bytes(frame.data)


def test_open_bus_error_names_the_config():
    cfg = CanConfig("remote", f"ws://127.0.0.1:{find_free_port()}/")
    with pytest.raises(can.CanInitializationError, match="remote"):
        open_bus(cfg)


def test_open_bus_errors_are_one_line_naming_the_bus_and_what_to_do():
    port = find_free_port()
    with pytest.raises(CanOpenError) as info:
        open_bus(CanConfig("remote", f"ws://127.0.0.1:{port}/"))
    text = str(info.value)
    assert isinstance(info.value, OSError) and "\n" not in text
    assert f"no CAN relay answers at ws://127.0.0.1:{port}/" in text and f"-p {port}" in text
    with pytest.raises(CanOpenError, match="SocketCAN"):
        open_bus(CanConfig("socketcan", "can0"))       # no AF_CAN on this host, or no can0


# --- udp_multicast on the loopback interface: no relay -----------------------------------------


def multicast_config(**kw) -> CanConfig:
    from drivers.mavlink_link import free_udp_port

    return CanConfig("udp_multicast", f"239.255.76.1:{free_udp_port()}", **kw)


def test_multicast_bus_carries_frames_between_buses_and_drops_its_own():
    """Without the fix the autopilot heard its own RawCommand and disarmed on a node-id conflict."""
    cfg = multicast_config()
    with open_bus(cfg) as a, open_bus(cfg) as b, open_bus(cfg) as c:
        assert isinstance(a, LoopbackMulticastBus)
        frames = encode_raw_command([-8191, 0, 8191, 5], source_node_id=10, transfer_id=3)
        for f in frames:
            a.send(f)
        for rx in (b, c):
            (got,) = recv_decoded(rx, Decoder(), 1)
            assert got.cmd == (-8191, 0, 8191, 5) and got.source_node_id == 10
        assert a.recv(timeout=0.2) is None and a._multicast.dropped_own == len(frames)


def test_multicast_receive_own_messages_when_asked():
    with open_bus(multicast_config(receive_own_messages=True)) as bus:
        (frame,) = encode_raw_command([1], 1, 0)
        bus.send(frame)
        echo = bus.recv(timeout=1.0)
        assert echo is not None and bytes(echo.data) == bytes(frame.data)


def test_multicast_runs_on_their_own_ports_never_hear_each_other():
    from core.instance import Instance

    one, two = (CanConfig("udp_multicast", Instance(n).can_multicast_channel) for n in (7, 8))
    assert one.channel != two.channel
    with open_bus(one) as a, open_bus(one) as a2, open_bus(two) as b:
        (frame,) = encode_raw_command([7], 1, 0)
        a.send(frame)
        assert a2.recv(timeout=1.0) is not None
        assert b.recv(timeout=0.3) is None


def test_multicast_sockets_stay_on_the_loopback_interface():
    """The socket options that keep frames on ``lo``: the receiving socket bound to the group
    (only its datagrams), joined on 127.0.0.1 only, no other group's traffic; the sending
    socket bound to 127.0.0.1, multicast out of 127.0.0.1 with a TTL of 0."""
    cfg = multicast_config()
    group, port = cfg.channel.split(":")
    with open_bus(cfg) as bus:
        rx, tx = bus.sockets
        assert rx.getsockname() == (group, int(port))
        assert rx.getsockopt(socket.IPPROTO_IP, getattr(socket, "IP_MULTICAST_ALL", 49)) == 0
        assert tx.getsockname()[0] == "127.0.0.1" and bus.own_address == tx.getsockname()
        assert socket.inet_ntoa(tx.getsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, 4)) == "127.0.0.1"
        assert tx.getsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL) == 0
        # the kernel's table of joined groups: this group on lo, on no other interface
        hex_group = socket.inet_aton(group)[::-1].hex().upper()
        joined, device = [], None
        for line in Path("/proc/net/igmp").read_text().splitlines()[1:]:
            if not line.startswith("\t"):
                device = line.split()[1]
            elif line.split()[0] == hex_group:
                joined.append(device)
        assert joined == ["lo"], joined


def test_no_multicast_frame_leaves_the_loopback_interface():
    """Every interface but lo watched with a packet socket (root only) while 300 frames go
    out: none of them carries a datagram to the group."""
    interfaces = [i for i in socket.if_nameindex() if i[1] != "lo"
                  and Path(f"/sys/class/net/{i[1]}/operstate").read_text().strip() in ("up", "unknown")]
    try:
        sniffers = []
        for _, name in interfaces:
            s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(3))   # ETH_P_ALL
            s.bind((name, 0))
            s.setblocking(False)
            sniffers.append(s)
    except (PermissionError, AttributeError, OSError) as exc:
        pytest.skip(f"no packet socket here ({exc}): needs root on Linux")
    cfg = multicast_config()
    group = socket.inet_aton(cfg.channel.split(":")[0])
    try:
        with open_bus(cfg) as a, open_bus(cfg) as b:
            for i in range(300):
                a.send(can.Message(arbitration_id=i, data=bytes(8), is_extended_id=True))
            assert len([m for m in iter(lambda: b.recv(timeout=1.0), None)]) == 300   # all arrived on lo
        time.sleep(0.2)
        leaked = 0
        for s in sniffers:
            while True:
                try:
                    pkt = s.recv(65535)
                except BlockingIOError:
                    break
                leaked += len(pkt) >= 34 and pkt[12:14] == b"\x08\x00" and pkt[30:34] == group   # IPv4 to the group
        assert leaked == 0
    finally:
        for s in sniffers:
            s.close()


def test_multicast_skips_a_datagram_that_is_not_a_frame():
    cfg = multicast_config()
    group, port = cfg.channel.split(":")
    with open_bus(cfg) as bus, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as junk:
        junk.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
        junk.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        junk.sendto(b"\xc1 not msgpack", (group, int(port)))
        (frame,) = encode_raw_command([2], 1, 0)
        with open_bus(cfg) as tx:
            tx.send(frame)
            got = bus.recv(timeout=1.0)
        assert got is not None and bytes(got.data) == bytes(frame.data) and bus.undecodable == 1


@pytest.mark.parametrize("channel", ["10.0.0.1:5000", "239.255.76.1:0", "239.255.76.1:70000", "ff15::1",
                                     "canal"])
def test_multicast_channel_must_be_an_ipv4_group_and_port(channel):
    with pytest.raises(CanConfigError, match="udp_multicast channel"):
        CanConfig("udp_multicast", channel)


# --- frame logging: python-can's Logger / LogReader ---------------------------------------------


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_logger_file_round_trip(tmp_path, suffix):
    path = tmp_path / f"bus{suffix}"
    frames = (encode_raw_command([-8191, 0, 8191, 1, 2, 3, 4, 5], 10, 3)
              + encode_esc_status(1, 900, 24.0, 3.0, 305.0, 20, 0, 21, 7)
              + encode_node_status(12, 0, 0, 0, 21, 2))
    cfg = virtual_config()
    with open_bus(cfg) as tx, open_bus(cfg) as rx:
        buffer = can.BufferedReader()
        # Notifier.stop() also stops (closes) its listeners, the logger included; a second
        # stop() of a BLF writer raises, so the logger is not also used as a context manager.
        notifier = can.Notifier(rx, [can.Logger(path), buffer], timeout=0.05)
        try:
            for frame in frames:
                tx.send(frame)
            received = [buffer.get_message(timeout=10.0) for _ in frames]  # generous: a loaded CI machine
        finally:
            notifier.stop()
    assert None not in received
    read_back = list(can.LogReader(path))
    key = lambda m: (m.arbitration_id, m.is_extended_id, bytes(m.data))  # noqa: E731
    assert [key(m) for m in read_back] == [key(m) for m in frames]
    decoder = Decoder()
    kinds = [m.kind for f in read_back if (m := decoder.feed(f)) is not None]
    assert kinds == ["raw_command", "esc_status", "node_status"]


def _asc_round_trip(path, writer, stamps):
    for i, t in enumerate(stamps):
        writer.on_message_received(can.Message(timestamp=t, arbitration_id=0x100 + i, data=bytes([i]),
                                               is_extended_id=True))
    writer.stop()
    return [m.timestamp for m in can.LogReader(str(path), relative_timestamp=False)]


def test_asc_log_gives_the_absolute_frame_times_back(tmp_path):
    """python-can 4.6.1 writes 19.059 s as "19.59" in the ASC header (unpadded milliseconds):
    the frames read back 0.531 s late. ``open_logger`` writes "19.059" and counts the frame
    times from that millisecond: every frame comes back at its time to the microsecond."""
    base = 1_700_000_019.059321              # a .059 s start: the case the stock header gets wrong
    stamps = [base, base + 0.000250, base + 0.941, base + 3.5 + 1e-6, base + 61.000999]
    ours = _asc_round_trip(tmp_path / "ours.asc", open_logger(tmp_path / "ours.asc"), stamps)
    assert max(abs(a - b) for a, b in zip(ours, stamps)) < 2e-6
    header = (tmp_path / "ours.asc").read_text().splitlines()
    trigger = next(line for line in header if line.startswith("Begin Triggerblock"))
    assert trigger.endswith(f".059 {trigger.split()[-1]}") and header[0].startswith("date ")
    stock = _asc_round_trip(tmp_path / "stock.asc", can.ASCWriter(str(tmp_path / "stock.asc")), stamps)
    assert abs(stock[0] - stamps[0]) > 0.5      # the writer this replaces: "19.59"


@pytest.mark.parametrize("start_ms", [0, 7, 99, 100, 999])
def test_asc_header_milliseconds_have_three_digits(tmp_path, start_ms):
    base = 1_600_000_042.0 + start_ms / 1000.0 + 0.0004
    got = _asc_round_trip(tmp_path / "a.asc", open_logger(tmp_path / "a.asc"), [base, base + 1.25])
    assert got == pytest.approx([base, base + 1.25], abs=2e-6)
    assert f".{start_ms:03d} " in (tmp_path / "a.asc").read_text().splitlines()[3]


def test_other_log_formats_are_python_cans(tmp_path):
    logger = open_logger(tmp_path / "bus.blf")
    assert isinstance(logger, can.BLFWriter) and not isinstance(open_logger(tmp_path / "x.asc"), can.BLFWriter)
    logger.stop()


# --- python-can-remote server ------------------------------------------------------------------


@pytest.fixture
def remote_server(request) -> CanRemoteServer:
    """A can_remote server on a free loopback port; stopped by a finalizer, whatever happens."""
    server = CanRemoteServer(port=find_free_port())
    request.addfinalizer(server.close)
    server.start()
    return server


def test_remote_server_relays_raw_commands_between_two_clients(remote_server, capsys):
    assert remote_server.url.startswith("ws://127.0.0.1:")
    cfg = remote_server.client_config()
    with open_bus(cfg) as tx, open_bus(cfg) as rx:
        decoder_rx, decoder_tx = Decoder(), Decoder()
        relay_s, round_trip_s = [], []
        for k in range(200):
            cmds = [k * 40, -k * 40, 8191, -8191]
            (frame,) = encode_raw_command(cmds, source_node_id=10, transfer_id=k % 32)
            t0 = time.perf_counter()
            tx.send(frame)
            got = rx.recv(timeout=2.0)
            t1 = time.perf_counter()
            assert got is not None, f"frame {k} not relayed"
            msg = decoder_rx.feed(got)
            assert msg is not None and msg.cmd == tuple(cmds) and msg.transfer_id == k % 32
            rx.send(got)  # echo back: client -> server -> client -> server -> client
            back = tx.recv(timeout=2.0)
            t2 = time.perf_counter()
            assert back is not None and decoder_tx.feed(back).cmd == tuple(cmds)
            relay_s.append(t1 - t0)
            round_trip_s.append(t2 - t0)
        # Pipelined: many frames back to back (what a 1 kHz command stream looks like).
        burst = [encode_raw_command([k, -k], 10, k % 32)[0] for k in range(1000)]
        t0 = time.perf_counter()
        for frame in burst:
            tx.send(frame)
        received = [rx.recv(timeout=2.0) for _ in burst]
        burst_s = (time.perf_counter() - t0) / len(burst)
        assert [bytes(m.data) for m in received if m is not None] == [bytes(f.data) for f in burst]
        # A multi-frame command (8 ESCs, 3 frames) arrives whole and in order.
        for frame in encode_raw_command(list(range(-4, 4)), 10, 5):
            tx.send(frame)
        (msg,) = recv_decoded(rx, decoder_rx, 1)
        assert msg.cmd == tuple(range(-4, 4))
    assert decoder_rx.stats["crc_error"] == 0 and decoder_rx.stats["bad_toggle"] == 0
    with capsys.disabled():
        print(f"\n[can_remote 127.0.0.1] per frame: relay A->server->B median "
              f"{statistics.median(relay_s) * 1e6:.0f} us, echo round trip A->B->A median "
              f"{statistics.median(round_trip_s) * 1e6:.0f} us (n={len(relay_s)}); "
              f"pipelined {burst_s * 1e6:.0f} us/frame over {len(burst)} frames")


def test_dronecan_node_on_the_remote_server(remote_server):
    """A real dronecan node joins the same can_remote bus, as a second process would."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # dronecan's driver passes bustype=
        node = dronecan.make_node(remote_server.url, bustype="remote", bitrate=1_000_000, node_id=50)
    try:
        got = []
        node.add_handler(uavcan.equipment.esc.RawCommand, lambda e: got.append(list(e.message.cmd)))
        with open_bus(remote_server.client_config()) as bus:
            for frame in encode_raw_command([100, -100, 0, 8191, 1, 2], 10, 0):
                bus.send(frame)
            deadline = time.monotonic() + 2.0
            while not got and time.monotonic() < deadline:
                node.spin(0)  # not spin(t > 0): dronecan's python-can driver passes ms as s
                time.sleep(0.001)
            assert got == [[100, -100, 0, 8191, 1, 2]]
            node.broadcast(uavcan.equipment.esc.Status(esc_index=1, rpm=321, voltage=16.0, current=2.0,
                                                       temperature=300.0, power_rating_pct=9, error_count=0))
            (status,) = recv_decoded(bus, Decoder(), 1)
            assert (status.source_node_id, status.esc_index, status.rpm, status.voltage) == (50, 1, 321, 16.0)
    finally:
        node.close()


def test_remote_server_close_is_idempotent_and_frees_the_port():
    server = CanRemoteServer(port=find_free_port()).start()
    pid = server.pid
    assert server.running and "Server listening" in server.stderr_text()
    server.close()
    server.close()
    assert not server.running and server.pid is None and gone(pid)
    with socket.socket() as sock:  # the port is free again
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("127.0.0.1", server.port))


def test_remote_server_stopped_when_the_body_raises():
    server = CanRemoteServer(port=find_free_port())
    with pytest.raises(RuntimeError, match="boom"):
        with server:
            pid = server.pid
            raise RuntimeError("boom")
    assert gone(pid) and not server.running


def test_remote_server_that_cannot_start_reports_its_stderr():
    server = CanRemoteServer(port=find_free_port(), interface="no-such-interface")
    with pytest.raises(CanRemoteServerError, match="exited with code 2") as info:
        server.start()
    assert "invalid choice" in str(info.value)
    assert not server.running
    server.close()


def test_remote_server_port_in_use_is_a_clear_error():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        port = sock.getsockname()[1]
        with pytest.raises(CanRemoteServerError, match=f"{port} is already in use"):
            CanRemoteServer(port=port).start()


def test_remote_server_startup_timeout_is_bounded(tmp_path):
    fake_python = tmp_path / "python"
    fake_python.write_text("#!/bin/sh\necho 'not serving' >&2\nexec sleep 30\n")
    fake_python.chmod(0o755)
    server = CanRemoteServer(port=find_free_port(), startup_timeout_s=0.5, python_executable=str(fake_python))
    t0 = time.monotonic()
    with pytest.raises(CanRemoteServerError, match="did not accept connections") as info:
        server.start()
    assert time.monotonic() - t0 < 5.0
    assert "not serving" in str(info.value)
    assert not server.running


def test_remote_server_arguments():
    server = CanRemoteServer()
    assert server.port == DEFAULT_REMOTE_PORT
    assert server.command() == ["--interface=virtual", "--channel=0", "-H", "127.0.0.1", "-p", "54701"]
    with pytest.raises(ValueError, match="loopback"):
        CanRemoteServer(host="0.0.0.0")
    with pytest.raises(ValueError, match="port"):
        CanRemoteServer(port=0)


def test_remote_server_exits_when_its_parent_is_killed():
    """No orphan: a parent killed with SIGKILL (no cleanup at all) still takes the server down."""
    port = find_free_port()
    parent = textwrap.dedent(f"""
        import os, signal
        from drivers.can_bus import CanRemoteServer
        server = CanRemoteServer(port={port}).start()
        print(server.pid, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    result = subprocess.run([sys.executable, "-c", parent], capture_output=True, text=True, timeout=30)
    assert result.returncode == -signal.SIGKILL, result.stderr
    server_pid = int(result.stdout.split()[0])
    try:
        assert wait_for(lambda: gone(server_pid), timeout_s=5.0), "can_remote outlived its parent"
    finally:
        if not gone(server_pid):
            os.kill(server_pid, signal.SIGKILL)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_remote_server_ignores_ctrl_c_and_closes_cleanly_on_sigterm(remote_server, sig):
    """A terminal's Ctrl-C is for its owner (who stops it last); SIGTERM/SIGHUP close it with
    its log flushed ("Closing server") and exit 0, no traceback."""
    assert os.getpgid(remote_server.pid) != os.getpgid(0)       # its own process group
    os.kill(remote_server.pid, signal.SIGINT)
    time.sleep(0.5)
    assert remote_server.running
    with open_bus(remote_server.client_config()) as bus:      # still serving
        bus.send(can.Message(arbitration_id=1, data=b"\x01", is_extended_id=True))
    proc = remote_server._proc
    os.kill(remote_server.pid, sig)
    assert proc.wait(timeout=10.0) == 0
    log = remote_server.stderr_text()
    assert "Closing server" in log and "Traceback" not in log
