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
import time
from pathlib import Path

import yaml

from .analysis.rundir import NoAliasDumper, finish_run_dir, new_run_dir, write_resolved_scenario
from .nodes.specs import scenario_parameters

NODE_ORDER = ("recorder", "fault_injector", "controller", "qball_mapper", "plant")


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
    params["recorder"] = {
        "output": str(bag_path),
        "metrics_file": str(metrics_file),
        "scenario": str(scenario_file),
        "storage": storage,
    }
    return params


def params_file_text(params):
    """A ROS 2 parameter file, keyed by node name, for ``--ros-args --params-file``."""
    doc = {f"/{node}": {"ros__parameters": _nested(values)} for node, values in params.items()}
    return yaml.dump(doc, Dumper=NoAliasDumper, sort_keys=False)


def write_params_file(params, path):
    Path(path).write_text(params_file_text(params))
    return path


def run_ros_trial(scenario, composed=False, out=None, record=True, timeout=600.0, storage="mcap", traces=None):
    """Run ``scenario`` on the node graph; return (result dict, run folder or None).

    ``traces``, if given, receives the trace read back from the bag for the run folder's
    figures (so a caller that wants it too need not read the bag again).
    """
    t0 = time.perf_counter()
    run_dir = new_run_dir(out, scenario.name) if out else None
    work = run_dir if run_dir else Path(tempfile.mkdtemp(prefix="quadftc-"))
    bag = work / "bag" if (record and run_dir) else ""
    metrics = work / "metrics.json"
    resolved = write_resolved_scenario(scenario, work / "scenario.yaml")
    params = node_parameters(scenario, resolved, bag, metrics, storage)
    params_file = write_params_file(params, work / "params.yaml")
    if composed:
        result = _run_composed(params_file, timeout)
    else:
        result = _run_processes(params_file, [n for n in NODE_ORDER if n in params], work, timeout)
    result = result or (json.loads(metrics.read_text()) if metrics.exists() else None)
    if result is None:
        raise RuntimeError(f"the trial produced no metrics (logs in {work})")
    if "error" in result:
        raise RuntimeError(f"trial failed: {result['error']} (logs in {work})")
    result["wall_time"] = time.perf_counter() - t0
    result["settings"]["engine"] = "ros-composed" if composed else "ros"
    if run_dir:
        trace = finish_run_dir(run_dir, scenario, result)
        if traces is not None and trace is not None:
            traces.append(trace)
    return result, run_dir


def _run_processes(params_file, node_names, work, timeout):
    env = dict(os.environ)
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
                if name != "recorder" and p.poll() is not None:
                    raise RuntimeError(f"node {name} exited with code {p.returncode}; see {work / (name + '.log')}")
            if time.monotonic() > deadline:
                raise TimeoutError(f"trial did not finish within {timeout} s; logs in {work}")
            time.sleep(0.05)
        if recorder.returncode != 0:
            raise RuntimeError(f"recorder exited with code {recorder.returncode}; see {work / 'recorder.log'}")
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


def _run_composed(params_file, timeout):
    import rclpy
    from .nodes.common import spin_nodes
    from .nodes.composed import graph_factories

    t0 = time.monotonic()
    nodes = []
    code = spin_nodes(
        graph_factories(),
        ["--ros-args", "--params-file", str(params_file)],
        context=rclpy.Context(),
        timeout=timeout,
        nodes=nodes,
    )
    if code:
        raise RuntimeError("the composed graph refused to start (reason printed above)")
    recorder = nodes[0]
    if not recorder.done:
        if time.monotonic() - t0 >= timeout:
            raise TimeoutError(f"trial did not finish within {timeout} s")
        raise RuntimeError("the trial stopped before it finished")
    return recorder.result
