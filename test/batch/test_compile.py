"""How the batch engine compiles the single-trial engine's step functions (batch/compile.py): the
compiled loops call the core's very functions, the few primitives compiled in versions of their
own give Python's numbers bit for bit, and the cache follows the code."""

import io
import math
import random
import time

import pytest

np = pytest.importorskip("numpy")
pytest.importorskip("numba", reason="the batch engine needs the package's 'batch' extra")
pytestmark = pytest.mark.compiled

from numba import njit  # noqa: E402

from quadftc_ros.batch import compile as C  # noqa: E402
from quadftc_ros.batch import kernel, mersenne  # noqa: E402
from quadftc_ros.core.faults import sensors  # noqa: E402
from quadftc_ros.core.faults.state import unit_random  # noqa: E402
from quadftc_ros.core.vehicle import frames, model  # noqa: E402
from quadftc_ros.core.vehicle.model import Dynamics, derivative  # noqa: E402
from quadftc_ros.core.vehicle.params import VehicleParams  # noqa: E402


@njit
def _gauss_draws(seed, n, out):
    rng = (np.zeros(624, np.int64), np.zeros(2, np.int64), np.zeros(1))
    mersenne.seed_into(rng[0], rng[1], seed)
    for i in range(n):
        out[i] = sensors.standard_normal(rng)  # the core's function, compiled as the batch engine does


def test_the_compiled_standard_normal_is_pythons_random_gauss_bit_for_bit():
    for seed in (0, 1, 12345, 2**31 - 1):
        out = np.empty(1500)  # past the first 624-word twist, twice
        _gauss_draws(seed, out.size, out)
        rng = random.Random(seed)
        assert out.tolist() == [sensors.standard_normal(rng) for _ in range(out.size)], seed


@njit
def _unit_randoms(seeds, out):
    for k in range(seeds.shape[0]):
        out[k] = unit_random(seeds[k], k % 7, k)


def test_the_compiled_unit_random_is_the_cores():
    seeds = np.array([0, 1, 11, 2**31, 2**53 - 1] * 40, np.float64)
    out = np.empty(seeds.size)
    _unit_randoms(seeds, out)
    assert out.tolist() == [unit_random(s, k % 7, k) for k, s in enumerate(seeds.tolist())]


@njit
def _wraps(xs, out):
    for i in range(xs.shape[0]):
        out[i] = frames.wrap_angle(xs[i])  # math.fmod, compiled as numpy's fmod


def test_the_compiled_wrap_angle_is_the_cores_bit_for_bit():
    xs = np.concatenate([np.random.default_rng(1).uniform(-60.0, 60.0, 20_000), [math.pi, -math.pi, 3 * math.pi]])
    out = np.empty(xs.size)
    _wraps(xs, out)
    assert out.tolist() == [frames.wrap_angle(x) for x in xs.tolist()]


@njit
def _derivatives(states, w, m, air, out):
    for i in range(states.shape[0]):
        d = derivative(states[i], w, m, air)
        for c in range(12):
            out[i, c] = d[c]


@pytest.mark.parametrize("model_name", ["simplified", "full", "rigid_body"])
def test_the_compiled_model_is_the_python_one_bit_for_bit(model_name):
    """The core's derivative, compiled as it is, against itself run as Python on random states."""
    dyn = Dynamics(VehicleParams(drag=(0.1, 0.2, 0.3, 0.01, 0.02, 0.03)), model_name, 0.8, 1.3)
    rng = np.random.default_rng(2)
    states = rng.normal(0.0, 1.0, (500, 12))
    w = (6.5, 0.1, -0.2, 0.03, 0.0, 0.0)
    air = (3.0, -1.5, 0.25)  # in wind too
    out = np.empty((500, 12))
    _derivatives(states, w, dyn.model, air, out)
    assert out.tolist() == [list(derivative(tuple(s), w, dyn.model, air)) for s in states.tolist()]


def test_the_kernel_calls_the_cores_functions_not_copies():
    """Every step function the one-by-one loop calls is the object the single-trial engine calls
    (registered with numba as it is); the kernel defines only its driver and a few array helpers."""
    names = kernel.run_member.py_func.__code__.co_names
    called = {n: getattr(kernel, n) for n in names if callable(getattr(kernel, n, None))}
    own = {n for n, f in called.items() if getattr(f, "py_func", None) is not None}
    own_helpers = {"_tuple4", "_tuple12", "_copy", "_fault_now", "_setpoint", "_differ", "_modes_differ"}
    own_helpers.add("_stuck_differ")
    assert own <= own_helpers, own
    core = {n: f for n, f in called.items() if n not in own and getattr(f, "__module__", "").startswith("quadftc_ros")}
    assert {"rk4", "forces", "measure", "lyapunov_law", "adaptive_law", "allocate", "metrics_update"} <= set(core)
    for name, fn in core.items():
        assert fn.__module__.startswith(("quadftc_ros.core.", "quadftc_ros.qball.", "quadftc_ros.batch.mersenne"))
        assert getattr(__import__(fn.__module__, fromlist=[name]), name) is fn, name
    assert kernel.rk4 is model.rk4


def test_the_cache_folder_follows_every_file_the_loops_take_code_from(tmp_path):
    files = C.source_files()
    for m in C.STEP_MODULES:
        assert any(str(f).endswith(m.__name__.replace(".", "/") + ".py") for f in files), m.__name__
    copies = []
    for i, f in enumerate(files):  # (two are called state.py)
        (tmp_path / str(i)).mkdir()
        c = tmp_path / str(i) / f.name
        c.write_bytes(f.read_bytes())
        copies.append(c)
    assert C.digest(copies) == C.DIGEST and C.CACHE.name.endswith(C.DIGEST)
    copies[0].write_bytes(copies[0].read_bytes() + b"\n# an edit\n")
    assert C.digest(copies) != C.DIGEST  # an edit anywhere compiles afresh


def test_a_compile_says_so_and_a_cached_call_says_nothing():
    out = io.StringIO()
    with C.Compiling("something", 10, out, after=0.05, every=0.05):
        time.sleep(0.2)
    text = out.getvalue()
    assert text.startswith("compiling something (once per install and version, about 10 s") and "compiled in" in text
    quiet = io.StringIO()
    with C.Compiling("something", 10, quiet, after=5.0):
        pass
    assert quiet.getvalue() == ""
