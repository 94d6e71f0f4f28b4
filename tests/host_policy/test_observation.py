"""The one observation builder (host_policy.data.observation): the live path and the training path compute the
same arrays, the history window is the documented box-filtered tail of the 1 kHz stream, normalisation keeps a
zero wrench zero, and bad live input is refused with its reason."""
import numpy as np
import pytest

from host_policy.data.normalize import Stats
from host_policy.data.observation import ObservationBuilder, ObservationSpec, resize_image, state_vector, tokenize
from host_policy.data.schema import CAMERAS

SPEC = ObservationSpec(img_h=16, img_w=16, text_len=8, hist_h=6, hist_stride=3)


def _stats(seed=0):
    r = np.random.default_rng(seed)
    return Stats.compute(state=r.normal(0.3, 0.5, (200, 15)), action=r.normal(-0.2, 0.7, (200, 8)),
                         wrench=r.normal(0.0, 4.0, (200, 6)), contact=r.random(200) > 0.5, n_episodes=3)


def _live_frame(seed=1, hw=(40, 52)):
    r = np.random.default_rng(seed)
    return dict(state=state_vector(r.normal(size=7), r.normal(size=7), 0.03), wrench=r.normal(size=6),
                wrench_window=r.normal(size=(64, 6)),
                images={c: r.integers(0, 256, (*hw, 3), dtype=np.uint8) for c in CAMERAS},
                instruction="peel the cucumber")


def test_the_live_entry_point_computes_exactly_what_training_computes_from_cached_images():
    b = ObservationBuilder(SPEC, _stats())
    fr = _live_frame()
    live = b.build(**fr)
    # training path: images resized once into the cache (the same resize), then the batched builder
    cached = np.stack([b.image(fr["images"][c]) for c in CAMERAS])[None]
    batch = b.build_batch(fr["state"][None], fr["wrench"][None], fr["wrench_window"][None], cached,
                          tokenize(fr["instruction"], SPEC.text_len)[None])
    assert set(live) == {"images", "text", "wrench", "wrench_hist", "state"}
    for k in live:
        assert np.array_equal(live[k], batch[k][0]), k
    assert live["images"].shape == (3, 3, 16, 16) and live["images"].dtype == np.float32
    assert 0.0 <= live["images"].min() and live["images"].max() <= 1.0
    assert live["wrench_hist"].shape == (SPEC.hist_h, 6)


def test_image_resize_is_deterministic_antialiased_and_the_identity_at_model_size():
    r = np.random.default_rng(3)
    img = r.integers(0, 256, (64, 64, 3), dtype=np.uint8)
    a, b = resize_image(img, 16, 16), resize_image(img.copy(), 16, 16)
    assert a.dtype == np.uint8 and a.shape == (16, 16, 3) and np.array_equal(a, b)
    # antialiased: a 4x shrink of white noise averages ~16 pixels, so the spread shrinks (point sampling keeps it)
    assert a.astype(float).std() < 0.6 * img.astype(float).std()
    assert np.array_equal(resize_image(a, 16, 16), a)


def test_history_is_the_box_filtered_tail_of_the_1khz_stream_oldest_first():
    st = _stats()
    b = ObservationBuilder(SPEC, st)
    win = np.arange(64 * 6, dtype=np.float32).reshape(64, 6)
    h = b.history(win) * st.wrench_scale  # back to N / Nm
    tail = win[-SPEC.hist_h * SPEC.hist_stride:]
    want = tail.reshape(SPEC.hist_h, SPEC.hist_stride, 6).mean(axis=1)
    np.testing.assert_allclose(h, want, rtol=1e-6)
    assert h[-1, 0] == pytest.approx(win[-3:, 0].mean())  # the newest samples are last


def test_a_zero_wrench_stays_exactly_zero_and_outputs_decode_back_to_physical_units():
    st = _stats()
    b = ObservationBuilder(SPEC, st)
    assert np.array_equal(b.wrench(np.zeros(6)), np.zeros(6, np.float32))
    assert np.array_equal(b.history(np.zeros((64, 6))), np.zeros((SPEC.hist_h, 6), np.float32))
    r = np.random.default_rng(5)
    a = r.normal(size=(4, 8)).astype(np.float32)
    f = r.normal(size=(4, 6)).astype(np.float32) * 10
    q, grip, wd = b.decode_chunk(b.actions(a), b.wrench(f))
    np.testing.assert_allclose(q, a[:, :7], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(grip, a[:, 7], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(wd, f, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("breakage, reason", [
    (lambda f: f["images"].pop("wrist_left"), "no image from camera 'wrist_left'"),
    (lambda f: f["images"].__setitem__("head", f["images"]["head"].astype(np.float32)), "expected uint8"),
    (lambda f: f.__setitem__("wrench_window", f["wrench_window"][:10]), "the history needs 18"),
    (lambda f: f["wrench_window"].__setitem__((-1, 2), np.nan), "wrench window has non-finite"),
    (lambda f: f["wrench"].__setitem__(0, np.inf), "wrench has non-finite"),
    (lambda f: f.__setitem__("state", f["state"][:14]), "state has shape (14,)"),
])
def test_bad_live_input_is_refused_with_its_reason(breakage, reason):
    b = ObservationBuilder(SPEC, _stats())
    fr = _live_frame()
    breakage(fr)
    with pytest.raises(ValueError, match=reason.replace("(", r"\(").replace(")", r"\)")):
        b.build(**fr)


def test_stats_round_trip_through_json_and_refuse_a_broken_file():
    st = _stats()
    import json
    back = Stats.from_dict(json.loads(st.to_json()))
    for k in ("state_mean", "state_std", "action_mean", "action_std", "wrench_scale"):
        assert np.array_equal(getattr(back, k), getattr(st, k))
    d = st.to_dict()
    d["wrench_scale"] = [1, 1, 0, 1, 1, 1]
    with pytest.raises(ValueError, match="positive"):
        Stats.from_dict(d)
    with pytest.raises(ValueError, match="lack"):
        Stats.from_dict({"version": 1})


def test_wrench_scale_is_the_rms_in_contact_and_std_is_floored():
    state = np.zeros((10, 15))
    wrench = np.zeros((10, 6))
    wrench[5:, 2] = -12.0  # contact frames press with 12 N
    st = Stats.compute(state, np.zeros((10, 8)), wrench, np.r_[np.zeros(5), np.ones(5)])
    assert st.wrench_scale[2] == pytest.approx(12.0)
    assert st.state_std.min() > 0 and st.action_std.min() > 0  # constant dimensions: the floor, not 0


def test_tokenize_is_utf8_bytes_padded_and_truncated():
    assert tokenize("ab", 4).tolist() == [97, 98, 0, 0]
    assert tokenize("abcdef", 4).tolist() == [97, 98, 99, 100]
