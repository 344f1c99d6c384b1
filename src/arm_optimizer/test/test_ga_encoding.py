"""Binary encoding of the design variables (thesis section 3.6.3, "Encoding Design Variables")."""
import numpy as np
import pytest

from arm_optimizer.ga.encoding import Encoding, bits_for_resolution, resolution_for_bits


def test_bits_for_schaffer_range_and_precision():
    # range 200 at precision 0.01: 20000 steps need 15 bits (2**15 - 1 = 32767 >= 20000 >
    # 2**14 - 1 = 16383). The thesis's 22 bits per variable are not this rule's: they are the
    # F6 chromosome of its source (Davis; Lin and Lee), a grid of 200 / (2**22 - 1) = 4.8e-5.
    assert bits_for_resolution(-100, 100, 0.01).tolist() == [15]
    assert resolution_for_bits(-100, 100, 15) == pytest.approx(200 / 32767)
    assert 200 / 32767 <= 0.01 < 200 / 16383
    r22 = resolution_for_bits(-100.0, 100.0, 22)
    assert r22 == pytest.approx(4.77e-5, rel=1e-3)
    assert bits_for_resolution(-100, 100, r22).tolist() == [22]
    assert bits_for_resolution(-100, 100, 1e-4).tolist() == [21]


@pytest.mark.parametrize("lower,upper,res,bits", [
    (0.0, 1.0, 1.0, 1), (0.0, 3.0, 1.0, 2), (0.0, 4.0, 1.0, 3), (-1.0, 2.0, 0.2, 4),
    (0.0, 1.0, 0.01, 7), (0.0, 1.0, 1 / 127, 7), (0.0, 1.0, 1 / 128, 8), (5.0, 5.0, 0.1, 1),
])
def test_bits_rule(lower, upper, res, bits):
    m = int(bits_for_resolution(lower, upper, res)[0])
    assert m == bits
    if upper > lower:
        assert (upper - lower) / (2 ** m - 1) <= res * (1 + 1e-12)
        if m > 1:
            assert (upper - lower) / (2 ** (m - 1) - 1) > res


@pytest.mark.parametrize("gray", [False, True])
def test_round_trip_bits_and_values(gray):
    lo = np.array([-100.0, -1.0, 0.0, 0.0])
    hi = np.array([100.0, 2.0, 1.0, 0.35])
    enc = Encoding(lo, hi, [0.01, 0.2, 0.001, 0.01], gray=gray)
    assert enc.bits.tolist() == [15, 4, 10, 6]
    assert enc.n_bits == 35
    rng = np.random.default_rng(1)
    pop = enc.random_population(rng, 500)
    assert pop.dtype == np.uint8 and pop.shape == (500, 35)
    y = enc.decode(pop)
    assert np.all(y >= lo) and np.all(y <= hi)
    assert np.array_equal(enc.encode(y), pop)                       # bits -> y -> bits
    # values -> nearest grid point, within half a step
    v = rng.uniform(lo, hi, size=(500, 4))
    q = enc.decode(enc.encode(v))
    assert np.all(np.abs(q - v) <= enc.step / 2 + 1e-12)
    # bounds are on the grid; out-of-range values clip
    assert np.allclose(enc.decode(enc.encode(lo)), lo)
    assert np.allclose(enc.decode(enc.encode(hi)), hi)
    assert np.allclose(enc.decode(enc.encode(hi + 10)), hi)


def test_plain_binary_is_msb_first():
    enc = Encoding([0.0], [7.0], [1.0], gray=False)
    assert enc.encode(np.array([5.0])).tolist() == [1, 0, 1]
    assert enc.decode(np.array([0, 1, 1], dtype=np.uint8)).tolist() == [3.0]


def test_gray_code_neighbours_differ_in_one_bit_and_plain_binary_has_cliffs():
    gray = Encoding([-100.0], [100.0], [0.01], gray=True)
    plain = Encoding([-100.0], [100.0], [0.01], gray=False)
    k = np.arange(0, 2 ** 15 - 1)
    for enc, expected_max in [(gray, 1), (plain, 15)]:
        a = enc.from_integers(k[:, None])
        b = enc.from_integers(k[:, None] + 1)
        d = np.count_nonzero(a != b, axis=1)
        assert d.min() == 1 and d.max() == expected_max
    # the Schaffer optimum y = 0 lies between k = 16383 and 16384: 15 bits apart in plain binary
    c = plain.from_integers(np.array([[16383], [16384]]))
    assert np.count_nonzero(c[0] != c[1]) == 15
    c = gray.from_integers(np.array([[16383], [16384]]))
    assert np.count_nonzero(c[0] != c[1]) == 1


def test_keys_are_the_chromosome_integer():
    enc = Encoding([0.0, 0.0], [7.0, 1.0], [1.0, 1.0], gray=False)
    pop = np.array([[1, 0, 1, 1], [0, 0, 0, 1], [1, 0, 1, 1]], dtype=np.uint8)
    keys = enc.keys(pop)
    assert keys[0] == keys[2] != keys[1]
    assert Encoding.key_to_int(keys[0], enc.n_bits) == 0b1011
    assert Encoding.key_to_int(keys[1], enc.n_bits) == 0b0001


def test_bad_bounds_are_refused():
    with pytest.raises(ValueError):
        Encoding([1.0], [0.0], [0.1])
    with pytest.raises(ValueError):
        Encoding([0.0], [1.0], [0.0])
    with pytest.raises(ValueError):
        Encoding([0.0], [np.inf], [0.1])
