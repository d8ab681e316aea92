import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from stoch_pi.periodic import PeriodicSum, PeriodicTable


def _signal(x):
    w = 2 * np.pi * x
    return np.stack([np.sin(w) + 0.3 * np.cos(3 * w), 0.2 * np.sin(5 * w + 1.0)], axis=-1)


def _dsignal(x):
    w = 2 * np.pi * x
    return 2 * np.pi * np.stack([np.cos(w) - 0.9 * np.sin(3 * w), np.cos(5 * w + 1.0)], axis=-1)


TABLE = PeriodicTable(_signal(np.arange(64) / 64))


@given(st.floats(-3.0, 3.0))
def test_scalar_evaluation_matches_the_series_and_the_vectorised_path(phase):
    assert np.allclose(TABLE(phase), _signal(phase), atol=1e-8)
    assert np.allclose(TABLE(phase), TABLE.many(np.array([phase]))[0], atol=1e-12)
    assert np.allclose(TABLE.derivative(phase), _dsignal(phase), atol=1e-4)


def test_values_and_slopes_are_continuous_across_the_wrap_and_every_knot():
    eps = 1e-9
    for p in [0.0, 1.0 / 512, 0.5, 1.0 - 1.0 / 512]:
        assert np.allclose(TABLE(p - eps), TABLE(p + eps), atol=1e-7)
        assert np.allclose(TABLE.derivative(p - eps), TABLE.derivative(p + eps), atol=1e-5)


def test_the_table_passes_through_the_samples():
    x = np.arange(64) / 64
    assert np.allclose(TABLE.many(x), _signal(x), atol=1e-10)


def test_truncation_low_passes():
    noisy = _signal(np.arange(64) / 64) + 0.05 * np.cos(2 * np.pi * 20 * np.arange(64) / 64)[:, None]
    smooth = PeriodicTable(noisy, harmonics=6)
    x = np.linspace(0, 1, 333)
    assert np.abs(smooth.many(x) - _signal(x)).max() < 1e-8


WIDE = PeriodicTable(np.hstack([_signal(np.arange(64) / 64 + k / 7) for k in range(4)]))  # four 2-wide blocks


@given(st.floats(-3.0, 3.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))
def test_a_sum_of_blocks_is_the_weighted_blocks_of_the_table_plus_the_scaled_constant(phase, w0, w1, scale):
    c = np.array([0.25, -1.5])
    y = WIDE(phase).reshape(4, 2)
    three = PeriodicSum(WIDE, [3, 1, 0], c)(phase, (w0, w1, 0.5), scale)
    assert np.allclose(three, w0 * y[3] + w1 * y[1] + 0.5 * y[0] + scale * c, atol=1e-12)
    assert np.allclose(PeriodicSum(WIDE, [2], c)(phase, (w1,), scale), w1 * y[2] + scale * c, atol=1e-12)
