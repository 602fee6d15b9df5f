"""How the batch engine compiles the single-trial engine's step functions.

The step's parts are plain Python functions in the core (core/vehicle, control, faults, sim, and
qball): the single-trial engine and the nodes run them as they are. Here each of them is handed to
numba as it is (``register_jitable``: the compiled loops in kernel.py and lanes.py call the very
functions the single-trial engine calls, not copies). A few primitives numba cannot compile as the
core writes them get compiled equivalents of their own, each tested bit for bit against the
original (test/batch/test_compile.py):

    math.fmod              numpy's fmod (C fmod, as Python's)
    standard_normal(rng)   random.Random's gauss from a Mersenne Twister kept in arrays (mersenne.py)
    unit_random            splitmix64 in wrapping uint64 arithmetic (the core masks Python ints)

numba caches machine code per source file and does not notice when a function that a cached one
calls changes in another file. The cache folder is therefore named by a digest of every module the
compiled loops take code from: an edit anywhere in them compiles afresh, and the folders of older
versions are removed. It is NUMBA_CACHE_DIR/quadftc_ros-<digest> when that is set, else
~/.cache/quadftc_ros/numba/<digest> (XDG_CACHE_HOME respected).
"""

import hashlib
import inspect
import math
import os
import shutil
import sys
import threading
import time
from pathlib import Path

import numba
import numpy as np
from numba.extending import overload, register_jitable

from ..core.control import adaptive, allocation, failsafe, lyapunov, position, recovery, step
from ..core.faults import detection, residuals, sensors, state
from ..core.sim import metrics, plant
from ..core.vehicle import actuators, disturbance, estimator, frames, geometry, model
from ..core.vehicle import state as vehicle_state
from ..qball import battery, lipo, motor
from . import mersenne

# The modules whose functions the compiled loops call (every function of theirs is registered;
# numba compiles only those a loop reaches).
STEP_MODULES = (
    frames, geometry, model, actuators, disturbance, estimator, vehicle_state, state, sensors, residuals, detection,
    lyapunov, adaptive, position, failsafe, recovery, allocation, step, metrics, plant, lipo, battery, motor, mersenne,
)  # fmt: skip
HERE = Path(__file__).resolve().parent


def source_files():
    """Every file the compiled loops take code from: the step modules and this package."""
    return sorted({Path(inspect.getfile(m)) for m in STEP_MODULES} | set(HERE.glob("*.py")))


def digest(files):
    """What names a cache folder: the files' names and texts, numba's, numpy's and Python's versions."""
    h = hashlib.sha256(f"{numba.__version__} {np.__version__} {sys.version}".encode())
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cache_dir():
    """Where this version's compiled code is cached (see the module docstring)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / f"quadftc_ros-{DIGEST}"
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "quadftc_ros" / "numba" / DIGEST


def _prune(folder, keep=3):
    """Remove the cache folders of older versions beside this one, all but the ``keep`` most
    recently used (never anything else)."""
    prefix = "quadftc_ros-" if folder.name.startswith("quadftc_ros-") else ""
    others = [p for p in folder.parent.glob(prefix + "*") if p != folder and p.is_dir()]
    others = [p for p in others if len(p.name) == len(folder.name)]
    for old in sorted(others, key=lambda p: p.stat().st_mtime, reverse=True)[keep:]:
        shutil.rmtree(old, ignore_errors=True)


DIGEST = digest(source_files())
CACHE = cache_dir()
CACHE.mkdir(parents=True, exist_ok=True)
_prune(CACHE)
numba.config.CACHE_DIR = str(CACHE)  # read when each function below is decorated

OWN = (sensors.standard_normal, state.unit_random)  # compiled in their own versions, below
# Inlined where they are called (numba's IR inlining): the noise's draws, 15-24 per step and member
# with the sensor. Called, each level cost about 20 ns more than its arithmetic, and a draw 71 ns;
# inlined, the same bits in about half the time. (Only small functions without a loop: of a loop or
# a conditional expression the inliner's SSA pass warned of variables out of scope.)
INLINE = (mersenne._next, mersenne.uniform, mersenne.gauss)

for _module in STEP_MODULES:
    for _fn in vars(_module).values():
        if inspect.isfunction(_fn) and _fn.__module__ == _module.__name__ and _fn not in OWN:
            register_jitable(inline="always" if _fn in INLINE else "never")(_fn)


@overload(math.fmod)
def _fmod(x, y):
    return lambda x, y: np.fmod(x, y)


@overload(sensors.standard_normal)
def _standard_normal(rng):
    """rng: a generator's arrays (mersenne.generator): its state, position and cached draw."""
    return lambda rng: mersenne.gauss(rng[0], rng[1], rng[2])


@overload(state.unit_random)
def _unit_random(seed, rotor, step):
    return lambda seed, rotor, step: mersenne.splitmix(seed, rotor, step)


def _here_in_cache():
    """The folder numba keeps this checkout's functions in: named after the source folder's
    absolute path (numba's rule), so two checkouts of one version do not see each other's."""
    here = os.path.dirname(os.path.abspath(__file__))
    return CACHE / f"{os.path.basename(here)}_{hashlib.sha1(here.encode()).hexdigest()}"


def cached(name, variant=None):
    """Whether machine code of the function ``module.qualname`` of this checkout is cached; with
    ``variant``, that one of its compiled variants (noted by ``note_compiled``: numba's index
    file lists every variant of a function, and does not say which in its name)."""
    if variant is not None:
        return (_here_in_cache() / f"{name}.{variant}.compiled").is_file()
    return any(_here_in_cache().glob(f"{name}-*.nbi"))


def note_compiled(name, variant):
    """Notes, beside numba's cache, that ``variant`` of the function ``name`` is compiled there."""
    folder = _here_in_cache()
    if folder.is_dir():
        (folder / f"{name}.{variant}.compiled").touch()


def jit(fn=None, **options):
    """numba.njit with the batch engine's options: cached (in CACHE), no fused multiply-adds (the
    same bits compiled now and loaded from the cache), errors as numpy's (a division by zero gives
    inf: the loops have no exception paths)."""
    options = {"cache": True, "error_model": "numpy", **options}
    if fn is None:
        return lambda f: numba.njit(**options)(f)
    return numba.njit(**options)(fn)


class Compiling:
    """Says so while a call compiles: a line after ``after`` s without an answer, with what is
    being compiled and the estimate, and one every ``every`` s after it (the first use after an
    install or an edit of the loops compiles; a cached call returns well within ``after``)."""

    def __init__(self, what, estimate_s, stream=None, after=2.0, every=15.0):
        self.what, self.estimate, self.after, self.every = what, estimate_s, after, every
        self.stream = sys.stderr if stream is None else stream
        self._done = threading.Event()
        self.said = False

    def _watch(self):
        t0 = time.monotonic()
        if self._done.wait(self.after):
            return
        self.said = True
        print(
            f"compiling {self.what} (once per install and version, about {self.estimate:.0f} s; cached in {CACHE})",
            file=self.stream,
            flush=True,
        )
        while not self._done.wait(self.every):
            print(f"  still compiling ({time.monotonic() - t0:.0f} s)", file=self.stream, flush=True)

    def __enter__(self):
        self._t0 = time.monotonic()
        self._thread = threading.Thread(target=self._watch, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._done.set()
        self._thread.join()
        if self.said:
            print(f"  compiled in {time.monotonic() - self._t0:.0f} s", file=self.stream, flush=True)
        return False
