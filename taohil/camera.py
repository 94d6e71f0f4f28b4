"""The emulator's cameras on LCM (tao.image_t, CONTRACTS.md section 2): decode to numpy, receive, contact sheets.

    from taohil import camera
    img = camera.decode(tao.image_t.decode(data))        # numpy uint8 (height, width, 3), RGB, row 0 at the top
    rx = camera.Receiver(lcm.LCM(LCM_URL))             # subscribes TAO_CAMERA_HEAD / _WRIST_RIGHT / _WRIST_LEFT
    frames = rx.wait_cycle(cycle, timeout_s=1.0)         # lockstep: the three images of a state's cycle
    newest = rx.newest_at_or_before(cycle)               # real time: the newest image of each camera <= cycle
    camera.contact_sheet(camera.read_log("all.lcmlog"), "cameras.png")

The emulator (sim_ode/README.md "Cameras") renders on the cycles k % 33 == 0 (the firmware's TAO_STATE cycles);
each image carries the cycle and utime of the physics state it shows.
"""
from __future__ import annotations

import time
from collections import OrderedDict

import numpy as np

# Camera name -> LCM channel, in the order of urdf/cameras.toml (the file the emulator reads them from).
CHANNELS = OrderedDict([("head", "TAO_CAMERA_HEAD"), ("wrist_right", "TAO_CAMERA_WRIST_RIGHT"),
                        ("wrist_left", "TAO_CAMERA_WRIST_LEFT")])
ENCODING = "rgb8"


def decode(msg) -> np.ndarray:
    """A tao.image_t as a (height, width, 3) uint8 array (a copy). ValueError for anything but a consistent rgb8
    image: wrong encoding, size != width * height * 3, non-positive sizes."""
    if msg.encoding != ENCODING:
        raise ValueError(f"image from {msg.camera!r}: encoding {msg.encoding!r}, expected {ENCODING!r}")
    if msg.width <= 0 or msg.height <= 0 or msg.size != msg.width * msg.height * 3 or len(msg.data) != msg.size:
        raise ValueError(f"image from {msg.camera!r}: {msg.width} x {msg.height} rgb8 needs "
                         f"{max(msg.width, 0) * max(msg.height, 0) * 3} bytes, has size {msg.size} / {len(msg.data)}")
    return np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.width, 3).copy()


def encode(camera: str, rgb: np.ndarray, cycle: int, utime: int, seq: int = 0):
    """A tao.image_t from an (H, W, 3) uint8 array (tests, tools that inject images)."""
    from tao import image_t
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected (H, W, 3) uint8, got {rgb.shape}")
    m = image_t()
    m.utime, m.cycle, m.seq, m.camera = int(utime), int(cycle), int(seq), camera
    m.height, m.width = int(rgb.shape[0]), int(rgb.shape[1])
    m.encoding, m.size, m.data = ENCODING, rgb.size, rgb.tobytes()
    return m


class Frame:
    """One decoded image: camera, cycle, utime, seq and the (H, W, 3) array."""
    __slots__ = ("camera", "cycle", "utime", "seq", "rgb")

    def __init__(self, camera: str, cycle: int, utime: int, seq: int, rgb: np.ndarray):
        self.camera, self.cycle, self.utime, self.seq, self.rgb = camera, cycle, utime, seq, rgb

    @classmethod
    def from_msg(cls, msg) -> "Frame":
        return cls(msg.camera, msg.cycle, msg.utime, msg.seq, decode(msg))


class Receiver:
    """Subscribes the camera channels of `cameras` on an lcm.LCM and keeps the last `keep` frames per camera.
    Undecodable messages are counted in `bad` (with the last reason in `last_error`), never raised from the
    LCM callback."""

    def __init__(self, lc, cameras=tuple(CHANNELS), keep: int = 64):
        from tao import image_t
        self._image_t = image_t
        self.lc = lc
        self.keep = keep
        self.frames: dict[str, OrderedDict[int, Frame]] = {c: OrderedDict() for c in cameras}
        self.bad = 0
        self.last_error = ""
        self._subs = [lc.subscribe(CHANNELS[c], self._on_image) for c in cameras]

    def _on_image(self, channel: str, data: bytes) -> None:
        try:
            f = Frame.from_msg(self._image_t.decode(data))
        except (ValueError, IndexError, KeyError) as e:
            self.bad += 1
            self.last_error = f"{channel}: {e}"
            return
        per = self.frames.get(f.camera)
        if per is None:
            self.bad += 1
            self.last_error = f"{channel}: unexpected camera {f.camera!r}"
            return
        per[f.cycle] = f
        while len(per) > self.keep:
            per.popitem(last=False)

    def close(self) -> None:
        for s in self._subs:
            self.lc.unsubscribe(s)
        self._subs = []

    def poll(self, timeout_s: float = 0.0) -> None:
        """Handle what has arrived (waiting at most timeout_s for the first message)."""
        if self.lc.handle_timeout(int(timeout_s * 1000)) > 0:
            while self.lc.handle_timeout(0) > 0:
                pass

    def at(self, cycle: int) -> dict[str, Frame] | None:
        """Every camera's frame of exactly this cycle, or None if one is missing."""
        got = {c: per.get(cycle) for c, per in self.frames.items()}
        return None if any(f is None for f in got.values()) else got

    def wait_cycle(self, cycle: int, timeout_s: float) -> dict[str, Frame] | None:
        """Lockstep: wait (at most timeout_s) for every camera's frame of `cycle`; None on timeout."""
        end = time.monotonic() + timeout_s
        while (got := self.at(cycle)) is None:
            left = end - time.monotonic()
            if left <= 0:
                return None
            self.poll(min(left, 0.05))
        return got

    def newest_at_or_before(self, cycle: int) -> dict[str, Frame | None]:
        """Real time: each camera's newest frame with frame.cycle <= cycle (None where there is none)."""
        out = {}
        for c, per in self.frames.items():
            best = None
            for k, f in per.items():
                if k <= cycle and (best is None or k > best.cycle):
                    best = f
            out[c] = best
        return out


def read_log(path, cameras=tuple(CHANNELS), every: int = 1) -> dict[str, list[Frame]]:
    """The camera frames of an LCM log (e.g. a run's all.lcmlog), per camera in log order; `every`: keep one
    cycle in `every` rendered ones."""
    import lcm
    from tao import image_t
    by_channel = {CHANNELS[c]: c for c in cameras}
    out: dict[str, list[Frame]] = {c: [] for c in cameras}
    seen: dict[str, int] = {c: 0 for c in cameras}
    for ev in lcm.EventLog(str(path), "r"):
        cam = by_channel.get(ev.channel)
        if cam is None:
            continue
        if seen[cam] % every == 0:
            out[cam].append(Frame.from_msg(image_t.decode(ev.data)))
        seen[cam] += 1
    return out


def contact_sheet(frames: dict[str, list[Frame]], path, rows: int = 6, scale: int = 2, title: str = "") -> dict:
    """A PNG: one column per camera, `rows` rows at evenly spaced cycles the cameras share (the first and the
    last included), each image scaled up `scale` x (nearest), its camera and cycle beside it. Returns what it
    drew: {"cycles": [...], "cameras": [...], "path": path}. ValueError when no cycle has every camera's frame."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cams = [c for c, fs in frames.items() if fs]
    if not cams:
        raise ValueError("contact sheet: no camera frames")
    by_cycle = [{f.cycle: f for f in frames[c]} for c in cams]
    shared = sorted(set.intersection(*(set(d) for d in by_cycle)))
    if not shared:
        raise ValueError("contact sheet: no cycle with a frame of every camera")
    n = min(rows, len(shared))
    pick = [shared[round(i * (len(shared) - 1) / max(n - 1, 1))] for i in range(n)]
    h, w = by_cycle[0][pick[0]].rgb.shape[:2]
    fig, axes = plt.subplots(n, len(cams), figsize=(len(cams) * scale * w / 100 + 0.4, n * (scale * h / 100 + 0.3)),
                             squeeze=False, dpi=100)
    for r, k in enumerate(pick):
        for c, cam in enumerate(cams):
            ax = axes[r][c]
            ax.imshow(by_cycle[c][k].rgb, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{cam}  cycle {k} ({by_cycle[c][k].utime * 1e-6:.2f} s)", fontsize=7)
    if title:
        fig.suptitle(title, fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return {"cycles": pick, "cameras": cams, "path": str(path)}
