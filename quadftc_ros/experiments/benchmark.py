"""Benchmarks that print figures (no pass/fail): the offline engine and the ROS graph.

quadftc benchmark --what core   30 s fixed-gain trial at 1 kHz, in this process and as a whole
                                cold process beside a plain-Python loop of the same arithmetic
                                (experiments/floor.py); the whole Ch. 3-5 catalogue
quadftc benchmark --what study  a first 1,000-member study of the shipped spec from an empty
                                compile cache (CPU-seconds, compiling included), then cached
quadftc benchmark --what ros    30 s lockstep trial at 1 kHz, separate processes and composed,
                                each with the bag on and off, beside a bare three-hop message
                                loop measured in the same run; the main job as a whole command
quadftc benchmark --what batch  the batch engine: start-up (compiled code cached, and compiling
                                from scratch), throughput at N = 10,000 for the fixed-gain thesis
                                vehicle with rotor limits, the adaptive law and the position
                                loop, memory per member, the Ch. 3-5 catalogue
"""

import os
import resource
import statistics
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor

from ..core.scenario import list_scenarios, load_scenario
from ..core.sim.engine import run_offline


def _timed(name):
    t0 = time.perf_counter()
    r, _ = run_offline(load_scenario(name))
    return name, time.perf_counter() - t0, r["steps"]


def _child_cpu(cmd, env=None):
    """CPU-seconds (user + system) of one whole child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


def _spread(xs, fmt="{:.2f}", higher_is_better=False):
    xs = sorted(xs, reverse=higher_is_better)
    return f"best {fmt.format(xs[0])}, median {fmt.format(statistics.median(xs))}, worst {fmt.format(xs[-1])}"


def _load():
    return f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"


def bench_single(repeats=5):
    """The single trial as a whole cold process (interpreter start, imports, the trial, its
    metrics, the JSON answer) beside the plain-Python loop of the same arithmetic as a whole
    process, alternated so that both see the same machine; the ratio is taken pair by pair."""
    py = sys.executable
    floor, engine, ratio = [], [], []
    for _ in range(repeats):
        f = _child_cpu([py, "-m", "quadftc_ros.experiments.floor"])
        e = _child_cpu([py, "-m", "quadftc_ros.cli", "trial", "ch4_rotor_1_loss50", "--json"])
        floor.append(f)
        engine.append(e)
        ratio.append(e / f)
    print(
        f"single trial as a cold process (quadftc trial ch4_rotor_1_loss50 --json): {_spread(engine)} CPU-s; "
        f"the plain-Python loop of its arithmetic: {_spread(floor)} CPU-s; ratio {_spread(ratio)} "
        f"(goal <= 1.2) of {repeats} alternated pairs, {_load()}"
    )


def bench_core(jobs=1):
    bench_single()
    times = [_timed("ch4_rotor_1_loss50")[1] for _ in range(3)]
    print(
        f"offline 30 s fixed-gain trial at 1 kHz (ch4_rotor_1_loss50): best {min(times):.3f} s, "
        f"median {sorted(times)[1]:.3f} s of 3 (goal < 1 s); {30000 / min(times):,.0f} steps/s"
    )
    names = [n for n in list_scenarios() if n.startswith(("ch3", "ch4", "ch5"))]
    t0 = time.perf_counter()
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            rows = list(pool.map(_timed, names))
    else:
        rows = [_timed(n) for n in names]
    total = time.perf_counter() - t0
    steps = sum(r[2] for r in rows)
    print(
        f"offline Ch. 3-5 catalogue: {len(names)} scenarios, {steps:,} control steps, {total:.1f} s wall "
        f"with {jobs} job(s) (goal < 60 s); slowest {max(rows, key=lambda r: r[1])[0]} "
        f"{max(r[1] for r in rows):.2f} s"
    )


# -- the bare three-hop loop: a -> b -> c -> a, tiny stamped messages ---------------------------


def loop_node(role, n_steps):
    import rclpy
    from std_msgs.msg import Header

    from ..nodes.qos import RELIABLE
    from ..nodes.runtime import make_executor

    rclpy.init()
    node = rclpy.create_node(f"loop_{role}")
    src, dst = {
        "a": ("/bench/c2a", "/bench/a2b"),
        "b": ("/bench/a2b", "/bench/b2c"),
        "c": ("/bench/b2c", "/bench/c2a"),
    }[role]
    pub = node.create_publisher(Header, dst, RELIABLE)
    state = {"k": 0, "t0": None, "done": False}

    def relay(msg):
        if role == "a":
            state["k"] += 1
            if state["k"] == 100:
                state["t0"] = time.perf_counter()
            if state["k"] >= n_steps:
                dt = time.perf_counter() - state["t0"]
                print(f"{(n_steps - 100) / dt:.1f}", flush=True)
                state["done"] = True
                return
        pub.publish(msg)

    node.create_subscription(Header, src, relay, RELIABLE)
    ex = make_executor()
    ex.add_node(node)
    start = time.monotonic()
    while not state["done"] and time.monotonic() - start < 120:
        if role == "a" and state["k"] == 0 and pub.get_subscription_count() > 0:
            sub_ok = node.count_publishers(src) > 0
            if sub_ok:
                state["k"] = 1
                pub.publish(Header())
        ex.spin_once(timeout_sec=0.01 if role == "a" and state["k"] == 0 else 0.1)
        if role != "a" and node.count_subscribers(dst) == 0 and time.monotonic() - start > 5:
            break
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


def bare_loop_processes(n_steps=20000):
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "quadftc_ros.experiments.benchmark", "loop", r, str(n_steps)],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        for r in ("b", "c", "a")
    ]
    out, _ = procs[2].communicate(timeout=180)
    for p in procs[:2]:
        p.terminate()
        p.wait(10)
    return float(out.strip().splitlines()[-1])


def bench_ros():
    import tempfile

    from ..nodes.graph import run_ros_trial

    sc = load_scenario("ch4_rotor_1_loss50")
    ceiling = bare_loop_processes()
    print(f"bare three-hop rclpy loop, 3 processes: {ceiling:,.0f} round trips/s")
    for composed in (False, True):
        for bag in (True, False):
            with tempfile.TemporaryDirectory() as out:
                # the main job's path: a run folder with the bag (figures are drawn after the timing)
                r, _ = run_ros_trial(sc, composed=composed, out=out if bag else None, record=bag)
            # loop_wall_time: the plant's stepping phase; wall_time adds start-up, discovery, shut-down
            # and the metrics
            loop = r.get("loop_wall_time") or r["wall_time"]
            rate = r["steps"] / loop
            label = "composed (1 process)" if composed else "separate processes (4)"
            print(
                f"lockstep 30 s trial at 1 kHz, {label}, bag {'on' if bag else 'off'}: real-time factor "
                f"{sc.duration / loop:.2f} stepping ({loop:.1f} s, {rate:,.0f} steps/s, {100 * rate / ceiling:.0f}% "
                f"of the bare loop), {sc.duration / r['wall_time']:.2f} end to end ({r['wall_time']:.1f} s)"
            )
    bench_main_job()


MAIN_JOB = "flight_quad_x_rotor1_loss50"  # the quickstart's trial


def bench_main_job(repeats=3):
    """The main job as a user runs it, the whole command timed (interpreter start, the graph, the
    bag, the metrics, the run folder's figures): quadftc trial MAIN_JOB --engine ros --out DIR,
    as processes and composed."""
    import tempfile

    duration = load_scenario(MAIN_JOB).duration
    for composed in (False, True):
        walls = []
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as out:
                cmd = [sys.executable, "-m", "quadftc_ros.cli", "trial", MAIN_JOB, "--engine", "ros", "--out", out]
                t0 = time.perf_counter()
                subprocess.run(cmd + (["--composed"] if composed else []), check=True, capture_output=True)
                walls.append(time.perf_counter() - t0)
        rtf = [duration / w for w in walls]
        label, goal = ("composed (1 process)", 3.0) if composed else ("separate processes (4)", 1.5)
        print(
            f"the main job, whole command (quadftc trial {MAIN_JOB} --engine ros --out DIR: bag, metrics, figures), "
            f"{label}: real-time factor {_spread(rtf, higher_is_better=True)} of {repeats} (goal >= {goal:g}), "
            f"{_load()}"
        )


def _startup(cache_dir=None, lanes=True):
    """Wall time of a fresh process that imports the batch engine and runs one-step members: one
    member one by one and (``lanes``) a block of lanes (compiled, or loaded from the cache)."""
    code = (
        "import time; t0 = time.perf_counter()\n"
        "from quadftc_ros.batch.engine import MIN_BLOCK, run_batch\n"
        "from quadftc_ros.core.scenario import load_scenario\n"
        "one = {'duration': 0.001}\n"
        f"lanes = [load_scenario('ch4_fault_free', one)] * (MIN_BLOCK if {lanes} else 0)\n"
        f"run_batch(lanes + [load_scenario('flight_quad_x_rotor1_loss50', one)], lanes={lanes})\n"
        "print(time.perf_counter() - t0)"
    )
    env = dict(os.environ)
    if cache_dir:
        env["NUMBA_CACHE_DIR"] = cache_dir
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1]), time.perf_counter() - t0


def batch_cases():
    """(label, scenario) of the throughput figures: 2 s trials at 1 kHz."""
    thesis = load_scenario("ch4_rotor_1_loss50", {"duration": 2.0})
    share = thesis.vehicle.mass * thesis.vehicle.gravity / thesis.vehicle.geometry.count
    limited = load_scenario(
        "ch4_rotor_1_loss50", {"duration": 2.0, "actuators": {"thrust_min": 0.0, "thrust_max": 2.5 * share}}
    )
    return [
        ("fixed-gain thesis vehicle, rotor limits 0 .. 2.5 x hover share (ch4_rotor_1_loss50)", limited),
        ("adaptive law, thesis vehicle (ch5_adaptive_loss80)", load_scenario("ch5_adaptive_loss80", {"duration": 2.0})),
        ("adaptive law, quad_x flight vehicle (flight_quad_x_adaptive_channel_loss50)",
         load_scenario("flight_quad_x_adaptive_channel_loss50", {"duration": 2.0})),
        ("position loop, quad_x flight vehicle, lag, 2 physics substeps (flight_quad_x_rotor1_loss50)",
         load_scenario("flight_quad_x_rotor1_loss50", {"duration": 2.0})),
        ("position loop, hexa_x flight vehicle, lag, 2 physics substeps (flight_hexa_x_rotor1_failure)",
         load_scenario("flight_hexa_x_rotor1_failure", {"duration": 2.0})),
        ("the same hexa_x, rotor 1 failed at 0.5 s (the zero yaw moment given up: the vertex search)",
         load_scenario("flight_hexa_x_rotor1_failure", {"duration": 2.0, "events": [
             {"time": 0.5, "type": "rotor_failure", "rotors": [1], "annunciated": True}]})),
        ("quad_x flight vehicle, rotor 1 failed at 0.5 s, the spin recovery (flight_quad_x_rotor1_failure)",
         load_scenario("flight_quad_x_rotor1_failure", {"duration": 2.0, "events": [
             {"time": 0.5, "type": "rotor_failure", "rotors": [1], "annunciated": True}]})),
        # what sets the pace of the detector's studies: the sensor's noise (random.gauss's draws) and the test
        ("quad_x flight vehicle with the sensor's noise (flight_quad_x_noisy_rotor1_loss50)",
         load_scenario("flight_quad_x_noisy_rotor1_loss50", {"duration": 2.0})),
        ("the same with the fault detector (detector: {})",
         load_scenario("flight_quad_x_noisy_rotor1_loss50", {"duration": 2.0, "detector": {}})),
    ]  # fmt: skip


def bench_batch(members=10_000, compile_from_scratch=True):
    import tempfile

    from ..batch.engine import MIN_BLOCK, _Group, run_batch

    first, _ = _startup()  # compiles (once per install or edit of the loops) or loads what was cached
    warm, whole = _startup()
    print(
        f"batch engine start-up, compiled code cached: {warm:.2f} s (import + load + a block of lanes and one member "
        f"one by one), {whole:.2f} s as a whole process (the first run here: {first:.2f} s"
        f"{', which compiled the loops' if first > 5 * warm else ''})"
    )
    if compile_from_scratch:
        with tempfile.TemporaryDirectory() as d:
            cold, _ = _startup(d)
        print(
            f"batch engine start-up compiling from scratch (an empty cache): {cold:.1f} s, once per machine and version"
        )
    from ..batch.lanes import LANES, NR, STRIDE

    threads = os.cpu_count()
    for label, sc in batch_cases():
        t0 = time.perf_counter()
        grp = _Group([sc] * members, False)
        plan = time.perf_counter() - t0
        per_member = grp.nbytes() / members
        in_lanes = bool(grp.lane_blocks())
        # the one-by-one loop beside the lanes with fewer members, for time
        runs = [("in SIMD lanes", True, members), ("one by one", False, 2_000)] if in_lanes else []
        for how, lanes, n in runs or [("one by one (not a lanes member)", False, min(members, 1_000))]:
            g = grp if n == members else _Group([sc] * n, False)
            _Group([sc] * MIN_BLOCK, False).run(lanes=lanes)  # a compile (or cache load) is not timed
            times = []
            for _ in range(5):  # the machine's speed varies from run to run: best, median, worst of 5
                t0 = time.perf_counter()
                g.run(lanes=lanes)
                times.append(time.perf_counter() - t0)
            rates = sorted((n * sc.duration / t for t in times), reverse=True)  # best first
            print(
                f"{label}: N = {n:,} {how}, {sc.duration:g} s at {sc.control_rate:g} Hz: vehicle-sim-seconds per "
                f"wall-second best {rates[0]:,.0f}, median {rates[2]:,.0f}, worst {rates[-1]:,.0f} of 5 "
                f"({1e9 * min(times) * threads / (n * sc.steps):.0f} ns per vehicle-step and core on {threads} threads "
                f"at best; {_load()})"
            )
        block = f" (+ {NR * STRIDE * 8 / LANES / 1024:.1f} KiB/member of lane block while it runs)" if in_lanes else ""
        print(f"  plan {1e3 * plan / members:.2f} ms/member, {per_member / 1024:.1f} KiB/member of arrays{block}")
    names = [n for n in list_scenarios() if n.startswith(("ch3", "ch4", "ch5", "ch6"))]
    t0 = time.perf_counter()
    scenarios = [load_scenario(n) for n in names]
    results = run_batch(scenarios)
    total = time.perf_counter() - t0
    steps = sum(r["steps"] for r in results)
    print(f"Ch. 3-6 catalogue on the batch engine: {len(names)} scenarios, {steps:,} control steps, {total:.1f} s wall")


def bench_first_study(members=1000):
    """A first study after an install: the shipped spec with ``members`` members, as a whole
    process from an empty compile cache (so compiling is in the figure), then again cached."""
    import tempfile

    import yaml

    from ..core.scenario import scenario_dirs

    shipped = [d.parent / "studies" / "quad_x_single_rotor_loss.yaml" for d in scenario_dirs()]
    with open(next(p for p in shipped if p.is_file())) as f:
        spec = yaml.safe_load(f)
    spec.update(members=members, chunk_size=members)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "spec.yaml")
        with open(path, "w") as f:
            yaml.safe_dump(spec, f)
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(d, "numba"))
        cmd = [sys.executable, "-m", "quadftc_ros.cli", "study", path, "--no-figures"]
        cold = _child_cpu(cmd + ["--out", os.path.join(d, "cold")], env)
        warm = _child_cpu(cmd + ["--out", os.path.join(d, "warm")], env)
        start = [_startup(os.path.join(d, "numba"), lanes=False)[0] for _ in range(3)]
    print(
        f"first study, {members:,} members of config/studies/{spec['name']}.yaml as a whole process: "
        f"{cold:.1f} CPU-s from an empty compile cache (goal <= 30), {warm:.1f} CPU-s cached; "
        f"start-up with the one-by-one loop cached {_spread(start)} s wall (goal <= 1.5), {_load()}"
    )


def main(what="all", jobs=1):
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if what in ("core", "all"):
        bench_core(jobs)
    if what in ("study", "all"):
        bench_first_study()
    if what in ("batch", "all"):
        bench_batch()
    if what in ("ros", "all"):
        bench_ros()
    return 0


if __name__ == "__main__":
    if sys.argv[1] == "loop":
        loop_node(sys.argv[2], int(sys.argv[3]))
