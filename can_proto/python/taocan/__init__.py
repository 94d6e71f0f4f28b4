"""Python side of can_proto: the DBC through cantools, the E2E layer, and the udp CAN bus as a python-can bus.

The C library (tao/can_*.h) is the implementation the firmware and emulator link; this module speaks the same
wire format so people and tests can watch and inject frames:
  - `load_db()`          the DBC (can_proto/g1_arm.dbc) with cantools; the one source of truth
  - `E2eTx`, `E2eRx`     counter + CRC stamping and the receiver classification, rules as in tao/can_e2e.h
  - `UdpBus`             a python-can bus on the udp transport (same group/port mapping and bus semantics as C)
  - `open_bus(spec)`     "udp:vcan0", "socketcan:vcan0", "auto:vcan0" -> a python-can bus
  - `register()`         makes `can.Bus(interface="tao_udp", channel="vcan0")` work
"""
from __future__ import annotations

import binascii
import functools
import os
import re
import select
import socket
import struct
import time

import can
import cantools

# can_proto/python/taocan/__init__.py -> can_proto/g1_arm.dbc
DBC_PATH = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "g1_arm.dbc")

CANFD_BRS, CANFD_ESI, CANFD_FDF = 0x01, 0x02, 0x04
CANFD_MTU, CAN_MTU = 72, 16
_FRAME = struct.Struct("<IBBBB64s")  # struct canfd_frame: can_id, len, flags, __res0, __res1 (len8_dlc), data
FD_LENS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)

# Receiver classes, names as tao_e2e_status_str().
OK, SKIPPED, REPEATED, OUT_OF_ORDER = "ok", "skipped", "repeated", "out_of_order"
CORRUPTED, WRONG_LENGTH, UNKNOWN_ID, OUT_OF_RANGE = "corrupted", "wrong_length", "unknown_id", "out_of_range"
MAX_DELTA, RESYNC = 127, 3  # TAO_E2E_MAX_DELTA, TAO_E2E_RESYNC

UDP_GROUP_BASE, UDP_PORT_BASE = (239 << 24) | (255 << 16) | (67 << 8), 42000


@functools.lru_cache(maxsize=None)
def load_db(path: str = DBC_PATH) -> cantools.database.can.Database:
    return cantools.database.load_file(path)


def e2e_crc(can_id: int, data: bytes) -> int:
    """CRC-16/CCITT-FALSE over [id low, id high, data[2:]] (crc_hqx is that CRC with init 0xFFFF)."""
    return binascii.crc_hqx(bytes((can_id & 0xFF, (can_id >> 8) & 0xFF)) + bytes(data[2:]), 0xFFFF)


class E2eTx:
    """Sender side: per-ID rolling counter, CRC stamped into bytes 0..1."""

    def __init__(self) -> None:
        self.next: dict[int, int] = {}

    def protect(self, can_id: int, data: bytes) -> bytes:
        c = self.next.get(can_id, 0)
        self.next[can_id] = (c + 1) & 0xFF
        b = bytearray(data)
        b[2] = c
        b[0:2] = e2e_crc(can_id, b).to_bytes(2, "little")
        return bytes(b)

    def encode(self, name: str, signals: dict) -> tuple[int, bytes]:
        """cantools-encode message `name` (physical values, strict ranges), then stamp counter and CRC."""
        msg = load_db().get_message_by_name(name)
        data = msg.encode({"E2E_CRC": 0, "E2E_COUNTER": 0, **signals}, strict=True)
        return msg.frame_id, self.protect(msg.frame_id, data)


class E2eRx:
    """Receiver side: classification and counters, the same rules as tao_e2e_check + range check on decode."""

    def __init__(self) -> None:
        self.state: dict[int, dict] = {}
        self.counts: dict[str, int] = {}
        self.lost = 0
        self.resyncs = 0

    def _count(self, s: str) -> str:
        self.counts[s] = self.counts.get(s, 0) + 1
        return s

    def check(self, can_id: int, data: bytes, is_fd: bool = True) -> str:
        db = load_db()
        try:
            msg = db.get_message_by_frame_id(can_id)
        except KeyError:
            return self._count(UNKNOWN_ID)
        if len(data) != msg.length or not is_fd:
            return self._count(WRONG_LENGTH)
        if int.from_bytes(data[0:2], "little") != e2e_crc(can_id, data):
            return self._count(CORRUPTED)
        st = self.state.setdefault(can_id, {"last": None, "ooo_last": 0, "streak": 0})
        c = data[2]
        if st["last"] is None:
            st.update(last=c, streak=0)
            return self._count(OK)
        d = (c - st["last"]) & 0xFF
        if 1 <= d <= MAX_DELTA:
            st.update(last=c, streak=0)
            if d == 1:
                return self._count(OK)
            self.lost += d - 1
            return self._count(SKIPPED)
        if d == 0:
            return self._count(REPEATED)
        st["streak"] = st["streak"] + 1 if st["streak"] > 0 and c == (st["ooo_last"] + 1) & 0xFF else 1
        st["ooo_last"] = c
        if st["streak"] >= RESYNC:
            st.update(last=c, streak=0)
            self.resyncs += 1
            return self._count(OK)
        return self._count(OUT_OF_ORDER)

    def decode(self, can_id: int, data: bytes, is_fd: bool = True) -> tuple[str, str | None, dict | None]:
        """(class, message name, physical signals) of one frame; signals only for accepted, in-range frames."""
        s = self.check(can_id, data, is_fd)
        if s not in (OK, SKIPPED):
            return s, None, None
        msg = load_db().get_message_by_frame_id(can_id)
        sig = msg.decode(data, decode_choices=False)
        for sd in msg.signals:
            lo, hi = sd.minimum, sd.maximum
            v = sig[sd.name]
            # raw-level comparison like the generated is_in_range (half a step of slack for the float scaling)
            if lo is not None and hi is not None and not (lo - sd.scale / 2 <= v <= hi + sd.scale / 2):
                self.counts[s] -= 1
                return self._count(OUT_OF_RANGE), msg.name, None
        return s, msg.name, sig


# ---- bus specs and the udp transport ---------------------------------------------------------------------


def parse_spec(spec: str) -> tuple[str, str, tuple[str, int] | None]:
    """'udp:vcan0@239.255.67.9:42009' -> ('udp', 'vcan0', ('239.255.67.9', 42009)); kind defaults to auto."""
    kind, _, rest = spec.partition(":") if ":" in spec.split("@")[0] else ("auto", "", spec)
    name, _, gp = rest.partition("@")
    if kind not in ("auto", "udp", "socketcan") or not re.fullmatch(r"[A-Za-z0-9_.\-]{1,31}", name):
        raise ValueError(f"bad CAN bus spec {spec!r}")
    if not gp:
        return kind, name, None
    m = re.fullmatch(r"(239\.255\.\d{1,3}\.\d{1,3}):(\d{1,5})", gp)
    if not m or not 0 < int(m.group(2)) < 65536 or any(int(x) > 255 for x in m.group(1).split(".")):
        raise ValueError(f"bad udp group:port {gp!r} (must be 239.255.x.y:port)")
    return kind, name, (m.group(1), int(m.group(2)))


def udp_group(name: str) -> tuple[str, int]:
    """Default (group, port) of a bus name; the same mapping as transport_udp.c."""
    m = re.search(r"(\d{1,2})$", name)
    if m and not re.search(r"\d{3}$", name):
        g = int(m.group(1)) + 1
    else:
        h = 2166136261
        for ch in name.encode():
            h = ((h ^ ch) * 16777619) & 0xFFFFFFFF
        g = 101 + h % 150
    addr = UDP_GROUP_BASE + g
    return socket.inet_ntoa(struct.pack("!I", addr)), UDP_PORT_BASE + g


def socketcan_present(name: str) -> bool:
    """An interface of type CAN (ARPHRD_CAN = 280) exists with that name."""
    try:
        with open(f"/sys/class/net/{name}/type") as f:
            return int(f.read()) == 280
    except OSError:
        return False


def pack_frame(can_id: int, data: bytes, flags: int = CANFD_FDF | CANFD_BRS) -> bytes:
    if len(data) not in FD_LENS:
        raise ValueError(f"{len(data)} bytes is not a CAN FD payload size")
    return _FRAME.pack(can_id, len(data), flags, 0, 0, bytes(data).ljust(64, b"\0"))


def unpack_frame(buf: bytes) -> tuple[int, bytes, int] | None:
    """(can_id, data, flags) of a CAN FD (72 B) or classical (16 B) frame datagram, None if malformed."""
    if len(buf) == CANFD_MTU:
        can_id, n, flags, _, _, data = _FRAME.unpack(buf)
        return (can_id, data[:n], flags | CANFD_FDF) if n in FD_LENS else None
    if len(buf) == CAN_MTU:
        can_id, n = struct.unpack_from("<IB", buf)
        return (can_id, buf[8:8 + n], 0) if n <= 8 else None
    return None


class UdpBus(can.BusABC):
    """python-can bus on the udp transport: loopback-only multicast, one group per bus, own frames skipped.

    channel: a bus spec or name ("vcan0", "udp:vcan0", "udp:x@239.255.99.1:43001"); receive_own_messages as
    in python-can (default False, like real CAN without RECV_OWN_MSGS)."""

    def __init__(self, channel: str = "vcan0", receive_own_messages: bool = False, **kwargs) -> None:
        kind, name, gp = parse_spec(channel if ":" in channel.split("@")[0] else "udp:" + channel)
        if kind == "socketcan":
            raise ValueError("UdpBus is the udp transport; use interface='socketcan' for SocketCAN")
        self.group, self.port = gp or udp_group(name)
        self.name = name
        self.channel_info = f"udp:{name}@{self.group}:{self.port}"
        self.receive_own = receive_own_messages
        rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        rx.setsockopt(socket.IPPROTO_IP, 49, 0)  # IP_MULTICAST_ALL off: this group only
        rx.bind((self.group, self.port))
        rx.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                      socket.inet_aton(self.group) + socket.inet_aton("127.0.0.1"))
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
        tx.bind(("127.0.0.1", 0))
        tx.connect((self.group, self.port))
        tx.setblocking(False)
        self.own = tx.getsockname()
        self._rx, self._tx = rx, tx
        self.malformed = 0
        self.tx_full = 0
        super().__init__(channel=channel, **kwargs)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        flags = (CANFD_FDF | (CANFD_BRS if msg.bitrate_switch else 0) | (CANFD_ESI if msg.error_state_indicator else 0)
                 if msg.is_fd else 0)
        can_id = msg.arbitration_id | (0x80000000 if msg.is_extended_id else 0)
        try:
            if msg.is_fd:
                self._tx.send(pack_frame(can_id, bytes(msg.data), flags))
            else:
                self._tx.send(struct.pack("<IBBBB8s", can_id, msg.dlc, 0, 0, 0, bytes(msg.data).ljust(8, b"\0")))
        except BlockingIOError:
            self.tx_full += 1  # a full queue is a counted drop, as in the C transport

    def _recv_internal(self, timeout: float | None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            if not select.select([self._rx], [], [], left)[0]:
                return None, False
            buf, src = self._rx.recvfrom(256)
            if src == self.own and not self.receive_own:
                continue
            fr = unpack_frame(buf)
            if fr is None:
                self.malformed += 1
                continue
            can_id, data, flags = fr
            return can.Message(timestamp=time.time(), arbitration_id=can_id & 0x1FFFFFFF,
                               is_extended_id=bool(can_id & 0x80000000), is_fd=bool(flags & CANFD_FDF),
                               bitrate_switch=bool(flags & CANFD_BRS), error_state_indicator=bool(flags & CANFD_ESI),
                               data=data, channel=self.name, is_rx=True), False

    def fileno(self) -> int:
        return self._rx.fileno()

    def shutdown(self) -> None:
        super().shutdown()
        self._rx.close()
        self._tx.close()


def register() -> None:
    """Make python-can know this transport as interface 'tao_udp' (can.Bus(interface="tao_udp", channel=...)).

    python-can finds third-party buses through package entry points; this repository is not an installed
    package, so the name is added to the tables python-can checks (BACKENDS and the VALID_INTERFACES copies)."""
    import can.util

    can.interfaces.BACKENDS.setdefault("tao_udp", (__name__, "UdpBus"))
    valid = frozenset(set(can.interfaces.VALID_INTERFACES) | {"tao_udp"})
    can.interfaces.VALID_INTERFACES = can.util.VALID_INTERFACES = can.VALID_INTERFACES = valid


def open_bus(spec: str, receive_own_messages: bool = False) -> tuple[can.BusABC, str]:
    """A python-can bus for a spec, and the description of what was chosen (like tao_can_describe)."""
    kind, name, gp = parse_spec(spec)
    if kind == "socketcan" or (kind == "auto" and gp is None and socketcan_present(name)):
        bus = can.Bus(interface="socketcan", channel=name, fd=True, receive_own_messages=receive_own_messages)
        return bus, f"socketcan:{name}"
    bus = UdpBus(f"udp:{name}" + (f"@{gp[0]}:{gp[1]}" if gp else ""), receive_own_messages=receive_own_messages)
    return bus, bus.channel_info


def to_candump(msg: can.Message, ifname: str) -> str:
    """One frame in `candump -L` log syntax (without the timestamp): 'vcan0 101##1AABB..' / 'vcan0 123#AABB'."""
    i = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
    if msg.is_fd:
        fl = (CANFD_BRS if msg.bitrate_switch else 0) | (CANFD_ESI if msg.error_state_indicator else 0)
        return f"{ifname} {i}##{fl:X}{bytes(msg.data).hex().upper()}"
    return f"{ifname} {i}#{bytes(msg.data).hex().upper()}"


def from_cansend(text: str) -> can.Message:
    """Parse cansend syntax: '123#AABB' (classical), '123##1AABB' (FD, flags nibble), 8 hex digits = extended."""
    m = re.fullmatch(r"([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})(#|##([0-9A-Fa-f]))((?:[0-9A-Fa-f]{2}\.?)*)", text.strip())
    if not m:
        raise ValueError(f"bad frame {text!r} (cansend syntax: 123#AABB or 123##1AABB)")
    data = bytes.fromhex(m.group(4).replace(".", ""))
    fd = m.group(2).startswith("##")
    if fd and len(data) not in FD_LENS:
        raise ValueError(f"{len(data)} bytes is not a CAN FD payload size")
    if not fd and len(data) > 8:
        raise ValueError("a classical frame carries at most 8 bytes")
    fl = int(m.group(3), 16) if fd else 0
    return can.Message(arbitration_id=int(m.group(1), 16), is_extended_id=len(m.group(1)) == 8, is_fd=fd,
                       bitrate_switch=bool(fl & CANFD_BRS), error_state_indicator=bool(fl & CANFD_ESI), data=data)
