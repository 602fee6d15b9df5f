"""Shared fixtures. Tests that start ROS get their own domain id and stay on localhost."""

import os
import random
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# One ROS domain per test process, so other ROS processes on the machine are not seen: leased as
# a trial leases its own (a lock file), so neither this session's other worker (pytest -n) nor a
# trial that picks a free domain can land on it. A domain the user set is kept, unless workers
# would share it.
WORKER = os.environ.get("PYTEST_XDIST_WORKER")  # gw0, gw1, ... under pytest-xdist; None otherwise
_LEASE = None
if WORKER or "ROS_DOMAIN_ID" not in os.environ:
    try:
        from quadftc_ros.nodes.graph import DomainLease
    except ImportError:  # the package's dependencies absent: nothing will start ROS either
        os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(20, 99)))
    else:
        _LEASE = DomainLease()
        os.environ["ROS_DOMAIN_ID"] = str(_LEASE.domain_id)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")


COMPILES_FIRST = "test_lanes_give_the_same_bits_compiled_now_and_loaded_from_the_cache"


@pytest.fixture(autouse=True)
def _compiled_only_where_marked(request, monkeypatch):
    """A test that runs the compiled batch engine must say so (marker 'compiled'): the fast subset
    (-m "not ros and not slow and not compiled") compiles nothing on a fresh clone."""
    if request.node.get_closest_marker("compiled") is not None:
        return
    try:
        from quadftc_ros.batch import engine
    except ImportError:  # no numpy: nothing could compile anyway
        return

    def refuse():
        raise AssertionError(f"{request.node.nodeid} runs the compiled batch engine: mark it 'compiled'")

    monkeypatch.setattr(engine, "_compiled", refuse)


@pytest.fixture
def thesis_scenario():
    from quadftc_ros.core.scenario import parse_scenario

    def make(**kw):
        data = {"name": "test"}
        data.update(kw)
        return parse_scenario(data)

    return make


@pytest.fixture
def launch_node(tmp_path):
    """Start package nodes as separate processes, as `ros2 run quadftc_ros <node> --ros-args
    --params-file FILE` would; each logs to tmp_path/<node>.log. Every process is stopped
    (SIGINT, then SIGKILL) and every log closed when the test ends, whatever happened."""
    import subprocess
    import sys

    from quadftc_ros.nodes.graph import stop_processes

    procs, logs = [], []

    def start(node, params_file, namespace=None):
        log = open(tmp_path / ((f"{namespace.strip('/')}_" if namespace else "") + f"{node}.log"), "w")
        logs.append(log)
        cmd = [sys.executable, "-m", f"quadftc_ros.nodes.{node}", "--ros-args", "--params-file", str(params_file)]
        if namespace:
            cmd += ["-r", f"__ns:={namespace}"]
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        procs.append(p)
        return p

    yield start
    stop_processes(procs)
    for log in logs:
        log.close()


@pytest.fixture
def probe():
    """A node in a private context to watch and poke the graph: ``probe.node``, and
    ``probe.spin_until(condition, timeout)`` (spins until the condition holds; returns it)."""
    import time as _time

    import rclpy

    from quadftc_ros.nodes.runtime import make_executor

    class Probe:
        def __init__(self):
            self.ctx = rclpy.Context()
            rclpy.init(context=self.ctx)
            self.node = rclpy.create_node("test_probe", context=self.ctx)
            self.ex = make_executor(self.ctx)
            self.ex.add_node(self.node)

        def spin_until(self, cond, timeout):
            end = _time.monotonic() + timeout
            while not cond() and _time.monotonic() < end:
                self.ex.spin_once(timeout_sec=0.05)
            return cond()

        def close(self):
            self.ex.shutdown()
            self.node.destroy_node()
            rclpy.try_shutdown(context=self.ctx)

    p = Probe()
    yield p
    p.close()


def single_trial_entry(name):
    """The single-trial engine's result of a shipped scenario (for the batch engine's agreement test)."""
    from quadftc_ros.core.scenario import load_scenario
    from quadftc_ros.core.sim.engine import run_offline

    result, _ = run_offline(load_scenario(name))
    result.pop("wall_time")
    return name, result


# Modules whose tests share a module-scoped fixture or a build: one worker runs each of them.
SHARED_MODULES = {
    "test/test_ros2_cli.py": "ros2_cli",  # the ros2 CLI built once
    "test/analysis/test_bags.py": "bags",  # one recorded trial
}
ENGINES = "engines"  # the compiled tests and the golden file's, on one worker (see below)
GOLDEN_TESTS = "test/core/test_golden.py"
BATCH_AGREES = "test/batch/test_batch.py::test_batch_agrees"


def _worker_group(item):
    """The compiled tests run on one worker: the first compiles into the package's cache, the rest
    load it (two workers would compile the same code side by side). The golden tests join them:
    the background trials they and the batch agreement test wait for then start on that worker."""
    if item.get_closest_marker("compiled") is not None or item.nodeid.startswith(GOLDEN_TESTS):
        return ENGINES
    return SHARED_MODULES.get(item.nodeid.split("::")[0])


def pytest_collection_modifyitems(session, config, items):
    """The test that compiles the batch engine's lanes in fresh processes runs first: on a fresh
    checkout it compiles into the package's cache, which the rest of the suite then loads instead
    of compiling again. When the golden test is selected, its 39 offline trials start in one
    background process (and the batch agreement test's single-trial references with them): they
    overlap the compile and the rest of the suite instead of adding to it. Under pytest-xdist
    every worker collects everything, so only the worker that runs the first of those tests
    starts them (``pytest_runtest_setup``)."""
    items.sort(key=lambda item: item.name != COMPILES_FIRST)
    for item in items:  # (pytest -n N --dist loadgroup) what shares a compile, a cache or a module fixture
        group = _worker_group(item)
        if group:
            item.add_marker(pytest.mark.xdist_group(group))
    config._background_items = items
    if not WORKER:
        _start_background(config)


def pytest_runtest_setup(item):
    if WORKER and _worker_group(item) == ENGINES:
        _start_background(item.config)


def _start_background(config):
    items = getattr(config, "_background_items", None)
    if items is None:  # started already (or nothing collected)
        return
    config._background_items = None
    golden = any(item.nodeid.startswith(GOLDEN_TESTS) for item in items)
    batch = any(item.nodeid.startswith(BATCH_AGREES) for item in items)
    if not golden and not batch:
        return
    from concurrent.futures import ProcessPoolExecutor

    sys.path.insert(0, str(ROOT / "tools"))
    try:
        from make_golden import golden_entry, thesis_names
    finally:
        sys.path.pop(0)
    pool = ProcessPoolExecutor(1)
    config._golden_pool = pool
    if batch:  # first: test/batch/test_batch.py runs before test/core/test_golden.py
        from quadftc_ros.batch.engine import unsupported
        from quadftc_ros.core.scenario import list_scenarios, load_scenario

        # (what the batch engine refuses has nothing to be compared with)
        others = [n for n in list_scenarios() if n not in thesis_names() and not unsupported(load_scenario(n))]
        config._single_trial_pending = {name: pool.submit(single_trial_entry, name) for name in others}
    if golden:
        config._golden_pending = {name: pool.submit(golden_entry, name) for name in thesis_names()}


def pytest_unconfigure(config):
    pool = getattr(config, "_golden_pool", None)
    if pool is not None:
        pool.shutdown(cancel_futures=True)
