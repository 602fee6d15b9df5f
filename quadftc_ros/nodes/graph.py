"""Run a scenario through the real ROS 2 node graph.

Separate processes (the default): recorder, fault_injector, controller and plant each run as
their own Python process with the scenario's parameters in a --params-file, exactly as
`ros2 run quadftc_ros <node> --ros-args --params-file ...` would start them. The plant runs in
lockstep, so the trial is deterministic. Composed: the same node classes in this process,
on one executor.
"""

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

from ..analysis.rundir import NoAliasDumper, finish_run_dir, new_run_dir, record_interruption, write_resolved_scenario
from .specs import scenario_parameters

NODE_ORDER = ("recorder", "fault_detector", "fault_injector", "controller", "qball_mapper", "plant")
# Each trial gets a ROS domain of its own (two trials on one domain would hear each other's
# topics). IDs 1..101 are the ones valid for every DDS on Linux without clashing with ephemeral
# ports; a lock file held for the trial keeps two of this machine's trials off the same one.
AUTO_DOMAINS = range(1, 102)


class TrialTimeout(RuntimeError):
    """The trial did not end within its wall-clock limit."""


class DomainLease:
    """A ROS domain for one trial: ``domain_id`` given, or the first free one of AUTO_DOMAINS
    (free = no other trial of this package holds its lock file). ``release()`` when done."""

    def __init__(self, domain_id=None):
        import fcntl
        import random

        self._file = None
        if domain_id is not None:
            self.domain_id = int(domain_id)
            return
        lock_dir = Path(tempfile.gettempdir()) / "quadftc-domains"
        lock_dir.mkdir(exist_ok=True)
        ids = list(AUTO_DOMAINS)
        random.Random(os.getpid()).shuffle(ids)  # trials started together try different ones first
        for d in ids:
            f = open(lock_dir / f"{d}.lock", "w")
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                f.close()
                continue
            self._file, self.domain_id = f, d
            return
        raise RuntimeError(f"no free ROS domain among {AUTO_DOMAINS.start}..{AUTO_DOMAINS.stop - 1}")

    def release(self):
        if self._file is not None:
            self._file.close()
            self._file = None


def _nested(flat):
    """{'vehicle.mass': 1} -> {'vehicle': {'mass': 1}} (the params-file layout)."""
    out = {}
    for key, value in flat.items():
        d = out
        parts = key.split(".")
        for part in parts[:-1]:
            d = d.setdefault(part, {})
        d[parts[-1]] = value
    return out


def node_parameters(scenario, scenario_file, bag_path="", metrics_file="", storage="mcap"):
    params = scenario_parameters(scenario)
    params["plant"]["min_recorders"] = 1
    params["controller"]["min_recorders"] = 1
    params["controller"]["wait_for_fault_schedule"] = True
    if "qball_mapper" in params:
        params["qball_mapper"]["min_recorders"] = 1
    params["fault_injector"]["scenario"] = str(scenario_file)
    if "fault_detector" in params:  # it must see every step too: the plant waits for it as for the recorder
        params["fault_detector"]["min_subscribers"] = 1
        params["plant"]["wait_for_detector"] = True
    params["recorder"] = {
        "output": str(bag_path),
        "metrics_file": str(metrics_file),
        "scenario": str(scenario_file),
        "storage": storage,
    }
    return params


def stay_up_for_the_recorder(params):
    """Separate processes: every node but the recorder stays up after the trial (exit_after_trial
    0) until whoever runs the graph stops it, once the recorder has closed the bag. A process that
    exits drops the samples its DDS writers still hold, and under load the recorder is seconds of
    sim time behind the controller and the plant when the trial ends (a bag that lost its last 285
    steps so was seen)."""
    for node, values in params.items():
        if node not in ("recorder", "viewer"):  # (the viewer is stopped by whoever runs the graph)
            values["exit_after_trial"] = 0.0
    return params


def params_file_text(params):
    """A ROS 2 parameter file, keyed by node name, for ``--ros-args --params-file``."""
    doc = {f"/{node}": {"ros__parameters": _nested(values)} for node, values in params.items()}
    return yaml.dump(doc, Dumper=NoAliasDumper, sort_keys=False)


def write_params_file(params, path):
    Path(path).write_text(params_file_text(params))
    return path


def run_ros_trial(
    scenario,
    composed=False,
    out=None,
    record=True,
    timeout=600.0,
    storage="mcap",
    traces=None,
    domain_id="auto",
    live=None,
):
    """Run ``scenario`` on the node graph; return (result dict, run folder or None).

    ``traces``, if given, receives the trace read back from the bag for the run folder's
    figures (so a caller that wants it too need not read the bag again; composed, the recorder
    assembles it from the bytes it wrote into the bag, as the bag reader would). ``domain_id``: 'auto'
    (a free ROS domain of its own), None (the environment's ROS_DOMAIN_ID) or a number. ``live``:
    the viewer node's parameters (rate, web_port, grpc_port; and linger, s after the trial to keep
    it serving, None: until Ctrl-C): the graph gets a viewer (separate processes only).
    """
    if live is not None and composed:
        raise ValueError("a live view needs separate processes (not --composed): the viewer would share the loop's")
    lease = DomainLease(None if domain_id == "auto" else domain_id) if domain_id is not None else None
    try:
        return _run_ros_trial(scenario, composed, out, record, timeout, storage, traces, lease, live)
    finally:
        if lease is not None:
            lease.release()


def _run_ros_trial(scenario, composed, out, record, timeout, storage, traces, lease, live=None):
    t0 = time.perf_counter()
    run_dir = new_run_dir(out, scenario.name) if out else None
    work = run_dir if run_dir else Path(tempfile.mkdtemp(prefix="quadftc-"))
    bag = work / "bag" if (record and run_dir) else ""
    metrics = work / "metrics.json"
    resolved = write_resolved_scenario(scenario, work / "scenario.yaml")
    params = node_parameters(scenario, resolved, bag, metrics, storage)
    linger, stop_live = 0.0, None
    if live is not None:
        live = dict(live)
        linger = live.pop("linger", None)
        stop_live = live.pop("stop", None)  # a threading.Event that ends the linger early
        params["viewer"] = live
    if not composed:
        stay_up_for_the_recorder(params)
    elif run_dir and bag:  # the figures drawn here from what the recorder wrote, not read back from the bag
        params["recorder"]["keep_trace"] = True
    params_file = write_params_file(params, work / "params.yaml")
    domain = None if lease is None else lease.domain_id
    warm = None
    if run_dir and not composed:  # (composed, the loop shares this process: nothing beside it)
        warm = threading.Thread(target=_warm_up_figures, daemon=True)
        warm.start()
    try:
        figure_trace = None
        if composed:
            result, figure_trace = _run_composed(params_file, timeout, domain)
        else:
            names = [n for n in NODE_ORDER if n in params] + (["viewer"] if live is not None else [])
            result = _run_processes(params_file, names, work, timeout, domain, linger, stop_live)
    except KeyboardInterrupt:  # the nodes are stopped (bag closed); say so in the run folder
        if run_dir:
            record_interruption(run_dir / "metrics.json", run_dir / "bag", scenario, "interrupted (SIGINT)")
        raise
    result = result or (json.loads(metrics.read_text()) if metrics.exists() else None)
    if result is None:
        raise RuntimeError(f"the trial produced no metrics (logs in {work})")
    if "error" in result:
        raise RuntimeError(f"trial failed: {result['error']} (logs in {work})")
    result["wall_time"] = time.perf_counter() - t0
    result["settings"]["engine"] = "ros-composed" if composed else "ros"
    result["settings"]["ros_domain_id"] = domain if domain is not None else int(os.environ.get("ROS_DOMAIN_ID", 0))
    if run_dir:
        if warm is not None:
            warm.join()
        # the figures in two forked processes when the trial is over and this process runs no other
        # thread (a fork copies a lock another thread holds)
        alone = threading.active_count() == 1
        trace = finish_run_dir(run_dir, scenario, result, workers=2 if alone else 1, trace=figure_trace)
        if traces is not None and trace is not None:
            traces.append(trace)
    return result, run_dir


def _warm_up_figures():
    """Import what the run folder's figures need (matplotlib, its fonts, the bag reader) while the
    nodes run the trial: this process only waits on them then, and the half second it takes would
    otherwise come after the trial."""
    try:
        import io

        from rosbags.rosbag2 import Reader  # noqa: F401
        from rosbags.typesys import Stores, get_typestore

        from ..analysis import bagio  # noqa: F401
        from ..analysis.figures import plt

        get_typestore(Stores.ROS2_JAZZY)
        fig, ax = plt.subplots()
        ax.set_title("0")
        fig.savefig(io.BytesIO(), format="png")
        plt.close(fig)
    except Exception:  # noqa: BLE001 - a warm-up only: the figures say what fails, later
        pass


def _last_error_line(log_path):
    """The node's own 'error: ...' line (a refused parameter), if its log has one."""
    try:
        lines = Path(log_path).read_text(errors="replace").splitlines()
    except OSError:
        return ""
    errors = [ln for ln in lines if ln.startswith("error:") or "[ERROR]" in ln]
    return errors[-1][:300] if errors else ""


def _run_processes(params_file, node_names, work, timeout, domain=None, linger=0.0, stop_live=None):
    env = dict(os.environ)
    if domain is not None:
        env["ROS_DOMAIN_ID"] = str(domain)
    env.setdefault("ROS_LOG_DIR", str(work / "ros_log"))
    procs = {}
    logs = []
    try:
        for node in node_names:
            log = open(work / f"{node}.log", "w")
            logs.append(log)
            cmd = [sys.executable, "-m", f"quadftc_ros.nodes.{node}", "--ros-args", "--params-file", str(params_file)]
            procs[node] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        deadline = time.monotonic() + timeout
        recorder = procs["recorder"]
        while recorder.poll() is None:
            for name, p in procs.items():
                # code 0: a node that ended with its trial (the recorder may still be writing)
                if name != "recorder" and p.poll() is not None and p.returncode != 0:
                    said = _last_error_line(work / f"{name}.log")
                    raise RuntimeError(
                        f"node {name} exited with code {p.returncode}"
                        + (f": {said}" if said else "")
                        + f"; see {work / (name + '.log')}"
                    )
            if time.monotonic() > deadline:
                raise TrialTimeout(f"trial did not finish within {timeout} s (--timeout); logs in {work}")
            time.sleep(0.05)
        if recorder.returncode != 0:
            raise RuntimeError(f"recorder exited with code {recorder.returncode}; see {work / 'recorder.log'}")
        viewer = procs.get("viewer")
        if viewer is not None and linger != 0:  # the trial is over; its view stays up to be looked at
            stop_processes([p for name, p in procs.items() if name != "viewer"])
            what = "until Ctrl-C" if linger is None else f"for {linger:g} s"
            print(f"trial ended; the live view stays up {what}", file=sys.stderr, flush=True)
            end = None if linger is None else time.monotonic() + linger
            try:
                while viewer.poll() is None and (end is None or time.monotonic() < end):
                    if stop_live is not None and stop_live.is_set():
                        break
                    time.sleep(0.1)
            except KeyboardInterrupt:
                pass
    finally:
        stop_processes(procs.values())
        for log in logs:
            log.close()
    return None


def stop_processes(procs, grace=5.0):
    """SIGINT (clean shutdown: bags closed), then SIGKILL what is left."""
    procs = [p for p in procs if p.poll() is None]
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
    end = time.monotonic() + grace
    for p in procs:
        try:
            p.wait(max(0.0, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def _run_composed(params_file, timeout, domain=None):
    import rclpy

    from .composed import graph_factories
    from .runtime import spin_nodes

    t0 = time.monotonic()
    nodes = []
    code = spin_nodes(
        graph_factories(),
        ["--ros-args", "--params-file", str(params_file)],
        context=rclpy.Context(),
        domain_id=domain,
        timeout=timeout,
        nodes=nodes,
    )
    if code:
        raise RuntimeError("the composed graph refused to start (reason printed above)")
    recorder = nodes[0]
    if not recorder.done:
        if time.monotonic() - t0 >= timeout:
            raise TrialTimeout(f"trial did not finish within {timeout} s (--timeout)")
        raise RuntimeError("the trial stopped before it finished")
    return recorder.result, recorder.figure_trace
