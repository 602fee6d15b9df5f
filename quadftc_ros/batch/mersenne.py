"""Python's random.Random, bit for bit, in arrays a compiled loop can keep: the Mersenne Twister
(MT19937), its seeding from one integer, random() and gauss(). The sensor's noise and the Qball-X4
battery's measured voltage draw from random.Random in the single-trial engine; the batch engine
draws the same numbers from these (test/batch/test_compile.py holds them to each other). And
faults.state.unit_random's splitmix64 in wrapping uint64 arithmetic. Plain functions over arrays:
batch/compile.py compiles them with the step functions."""

import math

import numpy as np

MASK32 = 0xFFFFFFFF
TWO_PI = 2.0 * math.pi


def seed_into(mt, st, seed):
    """random.Random(seed) for 0 <= seed < 2**32 (one key word): init_by_array([seed]). mt: 624
    state words (int64), st: [index, has a cached gauss]; a third array, one float, keeps the
    cached gauss."""
    mt[0] = 19650218
    for i in range(1, 624):
        mt[i] = (1812433253 * (mt[i - 1] ^ (mt[i - 1] >> 30)) + i) & MASK32
    i = 1
    for _ in range(624):
        mt[i] = ((mt[i] ^ (((mt[i - 1] ^ (mt[i - 1] >> 30)) * 1664525) & MASK32)) + seed) & MASK32
        i += 1
        if i >= 624:
            mt[0] = mt[623]
            i = 1
    for _ in range(623):
        mt[i] = ((mt[i] ^ (((mt[i - 1] ^ (mt[i - 1] >> 30)) * 1566083941) & MASK32)) - i) & MASK32
        i += 1
        if i >= 624:
            mt[0] = mt[623]
            i = 1
    mt[0] = 0x80000000
    st[0] = 624
    st[1] = 0


def _regenerate(mt):
    """The next 624 state words (genrand_uint32's twist), in three runs without a modulo: words
    0-226 take word k + 397, 227-622 word k - 227, and 623 words 0 and 396."""
    for k in range(227):
        y = (mt[k] & 0x80000000) | (mt[k + 1] & 0x7FFFFFFF)
        mt[k] = mt[k + 397] ^ (y >> 1) ^ (0x9908B0DF if y & 1 else 0)
    for k in range(227, 623):
        y = (mt[k] & 0x80000000) | (mt[k + 1] & 0x7FFFFFFF)
        mt[k] = mt[k - 227] ^ (y >> 1) ^ (0x9908B0DF if y & 1 else 0)
    y = (mt[623] & 0x80000000) | (mt[0] & 0x7FFFFFFF)
    mt[623] = mt[396] ^ (y >> 1) ^ (0x9908B0DF if y & 1 else 0)


def _next(mt, st):
    """The next 32-bit output (genrand_uint32). (No loop of its own: the compiled loops inline it,
    see batch/compile.py's INLINE.)"""
    if st[0] >= 624:
        _regenerate(mt)
        st[0] = 0
    y = mt[st[0]]
    st[0] += 1
    y ^= y >> 11
    y ^= (y << 7) & 0x9D2C5680
    y ^= (y << 15) & 0xEFC60000
    y ^= y >> 18
    return y


def uniform(mt, st):
    """Random.random: 53 bits from two outputs."""
    a = _next(mt, st) >> 5
    b = _next(mt, st) >> 6
    return (a * 67108864.0 + b) * (1.0 / 9007199254740992.0)


def gauss(mt, st, cached):
    """Random.gauss(0.0, 1.0): Box-Muller, the second value kept for the next call."""
    if st[1]:
        st[1] = 0
        z = cached[0]
    else:
        x2pi = uniform(mt, st) * TWO_PI
        g2rad = math.sqrt(-2.0 * math.log(1.0 - uniform(mt, st)))
        z = math.cos(x2pi) * g2rad
        cached[0] = math.sin(x2pi) * g2rad
        st[1] = 1
    return 0.0 + z * 1.0


def splitmix(seed, rotor, step):
    """faults.state.unit_random: splitmix64 of (seed, rotor, step) in wrapping uint64 arithmetic
    (the Python version masks its big integers to 64 bits: the same bits)."""
    c1, c2, c3 = np.uint64(0x9E3779B97F4A7C15), np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
    z = np.uint64(seed) * c1 + np.uint64(rotor) * c2 + np.uint64(step) * c3
    for _ in range(2):
        z = (z ^ (z >> np.uint64(30))) * c2
        z = (z ^ (z >> np.uint64(27))) * c3
        z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)
