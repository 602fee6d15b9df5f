"""Seeded Monte Carlo studies from a file, on the batch engine, here or on a Dask cluster.

A study spec (YAML):

    name: quad_x_single_rotor_loss
    base: flight_quad_x_rotor1_loss50        # a shipped scenario or a scenario file
    set:                                     # fixed changes to the base (scenario keys, dotted)
      duration: 10.0
    members: 10000
    seed: 1                                  # same spec + seed = same numbers, bit for bit
    vary:                                    # scenario key -> one distribution
      events[0].rotors: {choice: [[1], [2], [3], [4]]}
      events[0].effectiveness: {uniform: [0.0, 1.0]}
      events[0].time: {uniform: [1.0, 4.0]}
      initial.attitude_deg[0]: {normal: [0.0, 2.0]}
      controller.ka[1]: {grid: [10.0, 15.0, 20.0]}
    survival: {max_final_position_error_m: 0.5, max_peak_tilt_deg: 60}
    figures:                                 # (keys with [ ] in block lists, not [a, b])
      survival_over:
        - events[0].effectiveness
        - events[0].rotors
      heatmap:
        - events[0].effectiveness
        - events[0].time
    chunk_size: 2000

Keys are paths into the resolved scenario (``quadftc params``' scenario, or the scenario file with
its defaults): ``a.b`` for mappings, ``[i]`` for list items; a key that does not exist in the base
is refused. Distributions: ``uniform: [low, high]`` (low < high), ``normal: [mean, std]``
(std > 0), ``choice: [values]`` (equally likely), ``grid: [values]`` or ``grid: {from, to, count}``
(members cycle through the grids' product, the last key fastest). Member i draws from its own
generator, seeded by (seed, i): its values do not depend on chunking, workers or resuming.

Survival: not diverged, and within each bound given (``max_final_position_error_m``,
``max_peak_position_error_m``, ``max_peak_tilt_deg``, ``max_final_error_z_m``,
``max_final_error_deg`` the largest final attitude error).

The study folder: ``spec.yaml`` (the spec as given), ``study.json`` (its hash, the versions, the
state), ``chunks/`` (one Parquet file per finished chunk, written whole or not at all),
``members.parquet`` and ``members.csv`` (one row per member: its values and its metrics),
``summary.json`` and ``figures/``. ``--resume`` runs only the chunks that are missing.
"""

import csv
import hashlib
import json
import math
import os
import re
import sys
import time
from pathlib import Path

from ..core.errors import QuadFTCError, ScenarioError
from ..core.sim.metrics import CHANNELS
from ..core.textio import TextError, copy_data, load_yaml, name_problem

DISTRIBUTIONS = ("uniform", "normal", "integers", "choice", "grid")
SURVIVAL = {
    "max_final_position_error_m": "final_position_error_m",
    "max_peak_position_error_m": "peak_position_error_m",
    "max_peak_tilt_deg": "peak_tilt_deg",
    "max_final_error_z_m": "final_error_z",
    "max_final_error_deg": "final_error_attitude_deg",
}
SPEC_MAX_BYTES = 1_000_000  # a spec is a few hundred bytes; the bound of a scenario file
GRID_MAX = 10_000_000  # points of a grid (the most members a study may have)
SPEC_KEYS = {"name", "description", "base", "set", "members", "seed", "vary", "survival", "figures", "chunk_size"}
FIGURE_KEYS = {"survival_over", "heatmap", "bins"}
METRIC_COLUMNS = (
    "survived",
    "diverged",
    "divergence_reason",
    "steps",
    "final_time",
    *(f"final_error_{c}" for c in CHANNELS),
    "final_error_attitude_deg",
    *(f"rms_error_{c}" for c in CHANNELS),
    *(f"peak_error_after_fault_{c}" for c in CHANNELS),
    "final_position_error_m",
    "peak_position_error_m",
    "peak_tilt_deg",
    "failsafe_engaged_at",
    "recovery_engaged_at",
    "landed_at",
    "touchdown_vertical_speed",
    "touchdown_horizontal_speed",
    "detections",
    "first_detection_time",
    "first_detection_rotor",
    "first_detection_kind",
    "last_detection_time",
    "last_detection_rotor",
    "last_detection_kind",
)


class StudyError(ScenarioError):
    """A study spec (or its scheduler) that cannot run: names the file, the key and the reason."""


# -- keys: paths into the resolved scenario ----------------------------------------------------

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def parse_key(key):
    """'events[0].rotors' -> ['events', 0, 'rotors']; None when malformed."""
    if not isinstance(key, str) or not key:
        return None
    parts = []
    for piece in key.split("."):
        found = list(_PART.finditer(piece))
        if not found or "".join(m.group(0) for m in found) != piece or found[0].group(1) is None:
            return None
        parts += [m.group(1) if m.group(1) is not None else int(m.group(2)) for m in found]
    return parts


def _get(data, parts):
    for p in parts:
        if isinstance(p, int):
            if not isinstance(data, list) or p >= len(data):
                raise KeyError(p)
        elif not isinstance(data, dict) or p not in data:
            raise KeyError(p)
        data = data[p]
    return data


def _set(data, parts, value):
    _get(data, parts[:-1])[parts[-1]] = value


# -- the spec ----------------------------------------------------------------------------------


def _number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _integer(source, key, value, low, high=None):
    """``value`` when it is an integer in low..high (high None: no upper bound), else StudyError."""
    if not isinstance(value, int) or isinstance(value, bool) or value < low or (high is not None and value > high):
        want = f"an integer >= {low}" if high is None else f"an integer in {low}..{high}"
        raise StudyError(source, key, f"expected {want}, got {value!r}")
    return value


class Distribution:
    def __init__(self, source, key, spec):
        where = f"vary.{key}"
        if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
            raise StudyError(source, where, f"expected one of {', '.join(DISTRIBUTIONS)}, e.g. {{uniform: [0.0, 1.0]}}")
        ((self.kind, args),) = spec.items()
        self.key = key
        if self.kind in ("uniform", "normal"):
            if not (isinstance(args, list) and len(args) == 2 and all(_number(a) for a in args)):
                raise StudyError(source, f"{where}.{self.kind}", f"expected two numbers, got {args!r}")
            a, b = float(args[0]), float(args[1])
            if self.kind == "uniform" and not a < b:
                raise StudyError(source, f"{where}.uniform", f"empty range: low {a:g} must be below high {b:g}")
            if self.kind == "normal" and not b > 0.0:
                raise StudyError(source, f"{where}.normal", f"std must be positive, got {b:g}")
            self.args = (a, b)
        elif self.kind == "integers":  # (seeds: every member its own, beside a grid)
            whole = isinstance(args, list) and len(args) == 2
            whole = whole and all(isinstance(a, int) and not isinstance(a, bool) for a in args)
            if not whole or not args[0] <= args[1] or args[0] < -(2**62) or args[1] >= 2**62:
                raise StudyError(source, f"{where}.integers", f"expected two integers low <= high, got {args!r}")
            self.args = (args[0], args[1])
        elif self.kind == "choice":
            if not isinstance(args, list) or not args:
                raise StudyError(source, f"{where}.choice", "expected a non-empty list of values")
            self.args = list(args)
        else:
            if isinstance(args, dict):
                if set(args) != {"from", "to", "count"} or not (_number(args["from"]) and _number(args["to"])):
                    raise StudyError(source, f"{where}.grid", "expected {from: number, to: number, count: integer}")
                n = _integer(source, f"{where}.grid.count", args["count"], 1, GRID_MAX)
                a, b = float(args["from"]), float(args["to"])
                args = [a + (b - a) * i / (n - 1) for i in range(n)] if n > 1 else [a]
            if not isinstance(args, list) or not args:
                raise StudyError(source, f"{where}.grid", "expected a non-empty list of values or {from, to, count}")
            self.args = list(args)

    @property
    def numeric(self):
        return self.kind in ("uniform", "normal", "integers") or all(_number(v) for v in self.args)


class Spec:
    def __init__(self, raw, path):
        from ..core.scenario import load_scenario

        self.path = str(path)
        self.raw = raw
        src = self.path
        if not isinstance(raw, dict):
            raise StudyError(src, "file", "a study spec is a mapping (name, base, members, seed, vary, ...)")
        bad = sorted(str(k) for k in set(raw) - SPEC_KEYS)
        if bad:
            raise StudyError(src, bad[0], f"unknown key (allowed: {', '.join(sorted(SPEC_KEYS))})")
        for k in ("base", "members", "vary"):
            if k not in raw:
                raise StudyError(src, k, "missing")
        self.name = str(raw.get("name") or Path(self.path).stem)
        if not re.fullmatch(r"[A-Za-z0-9_.-]+", self.name) or name_problem(self.name):
            raise StudyError(src, "name", "letters, digits, '_', '-' and '.' only, not starting with '.'")
        self.members = _integer(src, "members", raw["members"], 1, 10_000_000)
        self.seed = _integer(src, "seed", raw.get("seed", 0), 0)
        self.chunk_size = _integer(src, "chunk_size", raw.get("chunk_size", 2000), 1, 100_000)
        try:
            base = load_scenario(raw["base"])
        except (QuadFTCError, OSError) as exc:
            raise StudyError(src, "base", str(exc)) from None
        self.base_name = base.name
        data = base.to_dict()
        fixed = raw.get("set") or {}
        if not isinstance(fixed, dict):
            raise StudyError(src, "set", "expected a mapping of scenario keys to values")
        for key, value in fixed.items():
            self._path(key, data, "set")
            _set(data, parse_key(key), copy_data(value))
        self.base = data
        vary = raw["vary"]
        if not isinstance(vary, dict) or not vary:
            raise StudyError(src, "vary", "expected a mapping of scenario keys to distributions")
        self.vary = []
        for key, d in vary.items():
            self._path(key, data, "vary")
            self.vary.append((key, parse_key(key), Distribution(src, key, d)))
        grids = [d for _, _, d in self.vary if d.kind == "grid"]
        self.grid_size = math.prod(len(d.args) for d in grids) if grids else 1
        if self.grid_size > GRID_MAX:
            raise StudyError(src, "vary", f"the grids make {self.grid_size:,} points; at most {GRID_MAX:,}")
        surv = raw.get("survival") or {}
        if not isinstance(surv, dict):
            raise StudyError(src, "survival", f"expected a mapping with keys {', '.join(SURVIVAL)}")
        for k, v in surv.items():
            if k not in SURVIVAL:
                raise StudyError(src, f"survival.{k}", f"unknown bound (allowed: {', '.join(SURVIVAL)})")
            if not _number(v) or v <= 0:
                raise StudyError(src, f"survival.{k}", f"expected a positive number, got {v!r}")
        self.survival = {SURVIVAL[k]: float(v) for k, v in surv.items()}
        figs = raw.get("figures") or {}
        if not isinstance(figs, dict) or set(figs) - FIGURE_KEYS:
            raise StudyError(src, "figures", f"expected a mapping with keys {', '.join(sorted(FIGURE_KEYS))}")
        names = [k for k, _, _ in self.vary]
        for k in ("survival_over", "heatmap"):
            if k in figs and not (isinstance(figs[k], list) and len(figs[k]) == 2 and set(figs[k]) <= set(names)):
                raise StudyError(src, f"figures.{k}", f"expected two of the varied keys ({', '.join(names)})")
        self.figures = figs
        self.bins = _integer(src, "figures.bins", figs.get("bins", 10), 1, 1000)
        # every member is a scenario of the base: the first must parse and be one the batch engine
        # runs, and so must each distribution's extremes (a value out of range, a type the key does
        # not take: said now, not in the middle of the study)
        for key, parts, d in self.vary:  # each key's extremes, the others as in the base
            if d.kind == "uniform":  # draws are in [low, high); low itself has probability 2^-53
                lo, hi = d.args
                extremes = (lo + (hi - lo) * 1e-9, hi - (hi - lo) * 1e-9)
            else:
                extremes = d.args[:50] if d.kind in ("choice", "grid", "integers") else (d.args[0],)
            for v in extremes:
                data = copy_data(self.base)
                _set(data, parts, copy_data(v))
                try:
                    self._parse(data, "a check")
                except StudyError as exc:
                    raise StudyError(
                        src, f"vary.{key}", f"the value {v!r} gives a scenario that cannot run: {exc.reason}"
                    ) from None

    def _path(self, key, data, section):
        parts = parse_key(key)
        if parts is None:
            raise StudyError(self.path, f"{section}.{key}", "malformed key (e.g. controller.ka[1], events[0].time)")
        if parts[0] == "name":
            raise StudyError(self.path, f"{section}.{key}", "the study names its members")
        try:
            _get(data, parts)
        except KeyError:
            raise StudyError(
                self.path, f"{section}.{key}", f"no such key in the resolved scenario {self.base_name}"
            ) from None

    @property
    def digest(self):
        return hashlib.sha256(json.dumps(self.raw, sort_keys=True, default=str).encode()).hexdigest()[:16]

    def values(self, i):
        """Member i's values, in the order of ``vary``."""
        import numpy as np

        rng = np.random.default_rng([self.seed, i])
        out, stride = [], self.grid_size
        for _, _, d in self.vary:
            if d.kind == "uniform":
                out.append(float(rng.uniform(*d.args)))
            elif d.kind == "normal":
                out.append(float(rng.normal(*d.args)))
            elif d.kind == "integers":
                out.append(int(rng.integers(d.args[0], d.args[1] + 1)))
            elif d.kind == "choice":
                out.append(copy_data(d.args[int(rng.integers(len(d.args)))]))
            else:
                stride //= len(d.args)
                out.append(copy_data(d.args[(i // stride) % len(d.args)]))
        return out

    def scenario(self, i, values=None):
        data = copy_data(self.base)
        for (_, parts, _), v in zip(self.vary, values if values is not None else self.values(i)):
            _set(data, parts, v)
        data["name"] = f"{self.name}_{i:07d}"
        return self._parse(data, f"member {i}")

    def _parse(self, data, what):
        from ..core.scenario import parse_scenario

        try:
            return parse_scenario(data, source=f"{self.path} ({what})")
        except ScenarioError as exc:
            raise StudyError(self.path, f"{what}: {exc.key}", exc.reason) from None

    def chunks(self):
        return [(a, min(a + self.chunk_size, self.members)) for a in range(0, self.members, self.chunk_size)]


def yaml_text(data):
    import yaml

    return yaml.safe_dump(data, sort_keys=False)


def load_spec(path, members=None):
    """A study spec through the scenarios' bounded loader: at most SPEC_MAX_BYTES, no anchors or
    aliases (a few hundred bytes of them expand to gigabytes), no duplicate keys, bounded nesting.
    ``members``: that many members instead of the spec's."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > SPEC_MAX_BYTES:
            raise StudyError(str(path), "file", f"larger than {SPEC_MAX_BYTES:,} bytes ({size:,})")
        raw = load_yaml(path.read_text(encoding="utf-8"), SPEC_MAX_BYTES)
    except (OSError, UnicodeDecodeError) as exc:
        raise StudyError(str(path), "file", f"cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    except TextError as exc:
        raise StudyError(str(path), "file", str(exc)) from None
    if isinstance(raw, dict) and isinstance(raw.get("base"), str):
        beside = path.parent / raw["base"]
        if beside.suffix in (".yaml", ".yml") and beside.is_file():  # a scenario file next to the spec
            raw["base"] = str(beside.resolve())  # workers elsewhere get the path it was found at
    if members is not None and isinstance(raw, dict):
        raw["members"] = members  # checked as the spec's own would be
    return Spec(raw, path)


# -- members -> rows ---------------------------------------------------------------------------


def _cell(v):
    """A varied value as a column entry: numbers and strings as they are, the rest as JSON."""
    if isinstance(v, bool) or not isinstance(v, (int, float, str)):
        return json.dumps(v)
    return float(v) if isinstance(v, (int, float)) else v


def _metrics_row(res, survival):
    fe = res["final_error"]
    pos = res["position"] or {}
    row = {
        "diverged": res["diverged"],
        "divergence_reason": res["divergence_reason"] or "",
        "steps": res["steps"],
        "final_time": res["final_time"],
    }
    nan = math.nan
    for c in CHANNELS:
        row[f"final_error_{c}"] = nan if fe[c] is None else fe[c]
        row[f"rms_error_{c}"] = nan if res["rms_error"][c] is None else res["rms_error"][c]
        pk = res["peak_error_after_fault"][c]
        row[f"peak_error_after_fault_{c}"] = nan if pk is None else pk
    att = [abs(fe[c]) for c in CHANNELS[1:] if fe[c] is not None]
    row["final_error_attitude_deg"] = max(att) if len(att) == 3 else nan
    for k, src in (
        ("final_position_error_m", "final_error_m"),
        ("peak_position_error_m", "peak_error_after_fault_m"),
        ("peak_tilt_deg", "peak_tilt_deg"),
    ):
        v = pos.get(src)
        row[k] = nan if v is None else v
    # the control step's modes and the touchdown (s, m/s; NaN: never, or not configured)
    fs, rec, td = res.get("failsafe") or {}, res.get("recovery") or {}, res.get("touchdown") or {}
    engaged = res.get("failsafe_engaged_at", fs.get("engaged_at"))
    for k, v in (
        ("failsafe_engaged_at", engaged),
        ("recovery_engaged_at", rec.get("engaged_at")),
        ("landed_at", fs.get("landed_at")),
        ("touchdown_vertical_speed", td.get("vertical_speed")),
        ("touchdown_horizontal_speed", td.get("horizontal_speed")),
    ):
        row[k] = nan if v is None else v
    # the fault detector's first verdict (NaN / empty: no detector, or nothing declared)
    dets = (res.get("detection") or {}).get("detections") or []
    row["detections"] = len(dets)
    row["first_detection_time"] = dets[0]["time"] if dets else nan
    row["first_detection_rotor"] = dets[0]["rotor"] if dets else 0
    row["first_detection_kind"] = dets[0]["kind"] if dets else ""
    # and its last (a verdict moved to another rotor, or a kind it was told apart as later)
    row["last_detection_time"] = dets[-1]["time"] if dets else nan
    row["last_detection_rotor"] = dets[-1]["rotor"] if dets else 0
    row["last_detection_kind"] = dets[-1]["kind"] if dets else ""
    ok = not res["diverged"]
    for col, bound in survival.items():
        v = abs(row[col])
        ok = ok and math.isfinite(v) and v <= bound
    row["survived"] = bool(ok)
    return row


def run_chunk(raw, path, first, last):
    """Members first .. last - 1 of the spec ``raw`` (from ``path``), checked again where it runs:
    the unit of work a Dask worker gets."""
    return _run_members(Spec(raw, path), first, last)


def _run_members(spec, first, last):
    """(first, last, a dict of columns) for members first .. last - 1 of ``spec``."""
    from ..batch.engine import run_batch

    members = range(first, last)
    values = [spec.values(i) for i in members]
    scenarios, errors = {}, {}
    for i, v in zip(members, values):
        try:
            scenarios[i] = spec.scenario(i, v)
        except StudyError as exc:  # a draw the scenario refuses: recorded as failed, the study goes on
            errors[i] = f"{exc.key}: {exc.reason}"
    share = (last - first) / spec.members  # (the lanes pay, or not, on the whole study's work)
    results = dict(zip(scenarios, run_batch(list(scenarios.values()), share=share)))
    cols = {"member": list(members)}
    for c, (key, _, _) in enumerate(spec.vary):
        cols[key] = [_cell(v[c]) for v in values]
    rows = [_metrics_row(results[i], spec.survival) if i in results else _failed_row() for i in members]
    for k in METRIC_COLUMNS:
        cols[k] = [r[k] for r in rows]
    cols["error"] = [errors.get(i, "") for i in members]
    return first, last, cols


def _failed_row():
    """The row of a member that could not run (its values make no valid scenario): not survived."""
    row = {k: math.nan for k in METRIC_COLUMNS}
    row.update(survived=False, diverged=False, divergence_reason="", steps=0, detections=0)
    row.update(first_detection_rotor=0, first_detection_kind="", last_detection_rotor=0, last_detection_kind="")
    return row


# -- the study folder --------------------------------------------------------------------------


def _versions():
    import platform
    from importlib import metadata

    out = {"python": platform.python_version()}
    for pkg in ("quadftc_ros", "numpy", "numba", "pyarrow", "dask", "distributed"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def _write_atomic_parquet(table, path):
    import pyarrow.parquet as pq

    tmp = path.with_suffix(".parquet.part")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _chunk_path(folder, a, b):
    return folder / "chunks" / f"members_{a:07d}_{b:07d}.parquet"


class Progress:
    """members/s and ETA on stderr: one line rewritten on a terminal, a line per chunk otherwise."""

    def __init__(self, total, done, stream=None):
        self.total, self.done, self.start_done = total, done, done
        self.t0 = time.perf_counter()
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def add(self, n):
        self.done += n
        dt = time.perf_counter() - self.t0
        rate = (self.done - self.start_done) / dt if dt > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 30
        filled = int(width * self.done / self.total)
        line = (
            f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} members, "
            f"{rate:,.0f} members/s, ETA {eta:.0f} s"
        )
        print(("\r" + line) if self.tty else line, end="" if self.tty else "\n", file=self.stream, flush=True)

    def close(self):
        if self.tty:
            print(file=self.stream)


def run_study(spec_path, out=None, resume=False, scheduler=None, figures=True, stream=None, members=None):
    """Run (or continue) a study; returns the summary dict. Raises StudyError for a bad spec, an
    existing folder without ``resume`` or an unreachable scheduler; KeyboardInterrupt leaves the
    folder resumable. ``members``: that many instead of the spec's (the folder's spec.yaml says so)."""
    spec = load_spec(spec_path, members)
    folder = Path(out) if out else Path("studies") / spec.name
    state = folder / "study.json"
    if state.exists():
        old = json.loads(state.read_text())
        if not resume:
            raise StudyError(str(folder), "--out", "a study folder is already there: --resume continues it")
        if old.get("digest") != spec.digest:
            changed = _changed_keys(folder / "spec.yaml", spec.raw)
            raise StudyError(
                str(folder),
                "--resume",
                f"the folder holds another spec (changed: {changed}); its finished members would not be this "
                "spec's: run the changed spec into a new folder (--out)",
            )
    elif resume and folder.exists() and any(folder.iterdir()):
        raise StudyError(str(folder), "--resume", "not a study folder (no study.json)")
    (folder / "chunks").mkdir(parents=True, exist_ok=True)
    (folder / "spec.yaml").write_text(
        Path(spec_path).read_text() if members is None else yaml_text({**spec.raw, "members": spec.members})
    )
    info = {"name": spec.name, "digest": spec.digest, "members": spec.members, "seed": spec.seed}
    info.update({"base": spec.base_name, "chunk_size": spec.chunk_size, "versions": _versions(), "state": "running"})
    state.write_text(json.dumps(info, indent=1) + "\n")
    todo = []
    for a, b in spec.chunks():
        path = _chunk_path(folder, a, b)
        if not path.exists():
            todo.append((a, b))
            continue
        bad = _chunk_problem(spec, path, a, b)  # a chunk is trusted only once checked
        if bad:
            print(f"{path.name}: {bad}: running its members again", file=stream or sys.stderr, flush=True)
            todo.append((a, b))
    done = spec.members - sum(b - a for a, b in todo)
    progress = Progress(spec.members, done, stream)
    t0 = time.perf_counter()

    def finished(a, b, cols):
        import pyarrow as pa

        table = pa.table(cols).replace_schema_metadata({CHUNK_DIGEST: spec.digest})
        _write_atomic_parquet(table, _chunk_path(folder, a, b))
        progress.add(b - a)

    try:
        if scheduler:
            _run_on_dask(spec, todo, scheduler, finished)
        else:
            for a, b in todo:
                finished(*_run_members(spec, a, b))
    except KeyboardInterrupt:
        progress.close()
        info["state"] = "interrupted"
        state.write_text(json.dumps(info, indent=1) + "\n")
        raise
    progress.close()
    wall = time.perf_counter() - t0
    summary = _finish(spec, folder, figures)
    summary["wall_time_s"] = wall
    summary["members_run_now"] = sum(b - a for a, b in todo)
    summary["members_per_s"] = summary["members_run_now"] / wall if wall > 0 else None
    (folder / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    info["state"] = "finished"
    state.write_text(json.dumps(info, indent=1) + "\n")
    return summary


CHUNK_DIGEST = "quadftc.spec_digest"  # a chunk's Parquet metadata: the digest of the spec that ran it


def _chunk_problem(spec, path, a, b):
    """Why the chunk file of members a .. b - 1 is not this spec's (None: it is): unreadable,
    written for another spec, other members, or values that are not this spec's seeded draws."""
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except Exception as exc:  # noqa: BLE001 - a truncated or foreign file raises any of several errors
        return f"damaged ({type(exc).__name__})"
    digest = (table.schema.metadata or {}).get(CHUNK_DIGEST.encode())
    if digest != spec.digest.encode():
        return "written for another spec"
    cols = table.to_pydict()
    if cols.get("member") != list(range(a, b)):
        return "holds other members"
    values = [spec.values(i) for i in range(a, b)]
    for c, (key, _, _) in enumerate(spec.vary):
        if cols.get(key) != [_cell(v[c]) for v in values]:
            return f"its {key} values are not this spec's seeded draws"
    if any(k not in cols or len(cols[k]) != b - a for k in (*METRIC_COLUMNS, "error")):
        return "lacks metric columns"
    return None


def _changed_keys(old_path, raw):
    """The spec keys (one level into set/vary/survival/figures) that differ from the folder's spec."""
    try:
        old = load_yaml(Path(old_path).read_text(encoding="utf-8"), SPEC_MAX_BYTES) or {}
    except (OSError, UnicodeDecodeError, TextError):
        return "the folder's spec.yaml cannot be read"
    out = []
    for k in sorted(set(old) | set(raw), key=str):
        a, b = old.get(k), raw.get(k)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            out += [f"{k}.{j}" for j in sorted(set(a) | set(b), key=str) if a.get(j) != b.get(j)]
        else:
            out.append(str(k))
    return ", ".join(out) or "the base scenario's file"


def _run_on_dask(spec, todo, address, finished):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise StudyError(address, "--scheduler", "needs dask[distributed] (the package's 'batch' extra)") from None
    try:
        client = Client(address, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise StudyError(address, "--scheduler", f"cannot reach the Dask scheduler: {exc}") from None
    try:
        # each chunk is one task; a worker lost mid-chunk costs that chunk, which is retried
        futures = [
            client.submit(run_chunk, spec.raw, spec.path, a, b, key=f"quadftc-{spec.digest}-{a}", retries=3, pure=False)
            for a, b in todo
        ]
        for fut in as_completed(futures):
            finished(*fut.result())
    finally:
        client.close()


def _finish(spec, folder, figures):
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = [pq.read_table(_chunk_path(folder, a, b)) for a, b in spec.chunks()]
    table = pa.concat_tables(tables)
    _write_atomic_parquet(table, folder / "members.parquet")
    cols = table.to_pydict()
    with open(folder / "members.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for row in zip(*cols.values()):
            w.writerow([repr(v) if isinstance(v, float) else v for v in row])
    summary = summarise(spec, cols)
    if figures:
        summary["figures"] = study_figures(spec, cols, folder / "figures", summary.get("survival_over"))
    return summary


# -- summary and figures -----------------------------------------------------------------------


def _bins(values, n):
    lo, hi = min(values), max(values)
    if hi == lo:
        hi = lo + 1.0
    edges = [lo + (hi - lo) * i / n for i in range(n + 1)]
    return edges, [min(n - 1, int((v - lo) / (hi - lo) * n)) for v in values]


def _default_figures(spec):
    numeric = [k for k, _, d in spec.vary if d.numeric and d.kind != "choice"]
    categorical = [k for k, _, d in spec.vary if not d.numeric or d.kind == "choice"]
    names = [k for k, _, _ in spec.vary]
    over = spec.figures.get("survival_over")
    if over is None and numeric:
        over = [numeric[0], categorical[0] if categorical else None]
    heat = spec.figures.get("heatmap") or (names[:2] if len(names) >= 2 else None)
    return over, heat


def survival_curves(cols, x_key, group_key, bins):
    """Survival rate per bin of x_key, per value of group_key: {group: [(x_centre, rate, n)]}."""
    xs = cols[x_key]
    edges, idx = _bins(xs, bins)
    groups = cols[group_key] if group_key else ["all"] * len(xs)
    out = {}
    for g in sorted(set(groups), key=str):
        counts = [[0, 0] for _ in range(bins)]
        for b, gg, s in zip(idx, groups, cols["survived"]):
            if gg == g:
                counts[b][0] += 1
                counts[b][1] += bool(s)
        out[str(g)] = [
            (0.5 * (edges[i] + edges[i + 1]), (c[1] / c[0]) if c[0] else None, c[0]) for i, c in enumerate(counts)
        ]
    return out


def boundary(curve):
    """The x where the survival rate crosses 50% going up (linear between bin centres), or None."""
    pts = [(x, r) for x, r, _ in curve if r is not None]
    for (x0, r0), (x1, r1) in zip(pts, pts[1:]):
        if r0 < 0.5 <= r1:
            return x0 + (0.5 - r0) * (x1 - x0) / (r1 - r0)
    return None


def summarise(spec, cols):
    n = len(cols["member"])
    survived = sum(bool(s) for s in cols["survived"])
    out = {
        "study": spec.name,
        "base": spec.base_name,
        "members": n,
        "seed": spec.seed,
        "survival": spec.survival,
        "survived": survived,
        "survival_rate": survived / n if n else None,
        "diverged": sum(bool(d) for d in cols["diverged"]),
        # members whose drawn values make no valid scenario (each row's 'error' says why)
        "failed_to_run": sum(bool(e) for e in cols.get("error", ())),
    }
    over, _ = _default_figures(spec)
    if over and over[0]:
        curves = survival_curves(cols, over[0], over[1], spec.bins)
        out["survival_over"] = {"x": over[0], "group": over[1], "curves": curves}
        out["boundary_50pct"] = {g: boundary(c) for g, c in curves.items()}
    return out


# A varied key in words, with its unit: the last name of the key -> (words, unit); an index
# names the axis or channel it picks.
KEY_WORDS = {
    "time": ("time", "s"),
    "effectiveness": ("effectiveness", ""),
    "rotors": ("rotor(s)", ""),
    "mass_scale": ("mass scale", ""),
    "inertia_scale": ("inertia scale", ""),
    "attitude_deg": ("initial attitude", "deg"),
    "rates_deg": ("initial rates", "deg/s"),
    "position": ("position", "m"),
    "velocity": ("velocity", "m/s"),
    "wind": ("wind", "m/s"),
    "gust_intensity": ("gust intensity", "m/s"),
    "cog_offset": ("centre of mass offset", "m"),
    "duration": ("duration", "s"),
    "thrust_max": ("rotor thrust limit", "N"),
    "time_constant": ("motor time constant", "s"),
}
INDEX_WORDS = {
    "attitude_deg": ("roll", "pitch", "yaw"),
    "rates_deg": ("roll", "pitch", "yaw"),
    "ka": ("z", "roll", "pitch", "yaw"),
    "kb": ("z", "roll", "pitch", "yaw"),
}


def key_label(key):
    """'events[1].effectiveness' -> 'event 2: effectiveness'; 'initial.attitude_deg[0]' ->
    'initial attitude, roll [deg]'; a key it does not know stays as it is, with no unit."""
    parts = parse_key(key) or [key]
    names = [p for p in parts if isinstance(p, str)]
    last = names[-1]
    index = parts[-1] if isinstance(parts[-1], int) else None
    words, unit = KEY_WORDS.get(last, (last.replace("_", " "), None))
    if index is not None:
        axes = INDEX_WORDS.get(last, ("x", "y", "z") if unit in ("m", "m/s") else ())
        words += f", {axes[index]}" if index < len(axes) else f" [{index}]"
    if parts[0] == "events" and len(parts) > 1 and isinstance(parts[1], int):
        words = f"event {parts[1] + 1}: {words}"
    return f"{words} [{unit}]" if unit else words


def study_figures(spec, cols, folder, survival_over=None):
    """The figures into ``folder``; ``survival_over``: the summary's curves (computed once)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    bins = spec.bins
    written = []
    _, heat = _default_figures(spec)
    if survival_over:
        x_key, group_key = survival_over["x"], survival_over["group"]
        fig, ax = plt.subplots(figsize=(7, 4))
        for g, curve in survival_over["curves"].items():
            pts = [(x, r) for x, r, _ in curve if r is not None]
            ax.plot([p[0] for p in pts], [100 * p[1] for p in pts], marker="o", label=f"{key_label(group_key)} = {g}")
        ax.axhline(50, color="grey", lw=0.8, ls="--")
        ax.set_xlabel(key_label(x_key))
        ax.set_ylabel("survived, %")
        ax.set_ylim(-2, 102)
        ax.set_title(f"{spec.name}: survival ({len(cols['member'])} members)", fontsize=10)
        ax.legend(fontsize=8)
        fig.tight_layout()
        p = folder / "survival.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p.name)
    if heat:
        kx, ky = heat
        grid = {}
        xs, ys = cols[kx], cols[ky]
        ex, ix = _bins(xs, bins) if _numeric_column(xs) else (None, None)
        ey, iy = _bins(ys, bins) if _numeric_column(ys) else (None, None)
        xcat = sorted(set(xs), key=str) if ix is None else None
        ycat = sorted(set(ys), key=str) if iy is None else None
        for k in range(len(xs)):
            a = ix[k] if ix is not None else xcat.index(xs[k])
            b = iy[k] if iy is not None else ycat.index(ys[k])
            c = grid.setdefault((a, b), [0, 0])
            c[0] += 1
            c[1] += bool(cols["survived"][k])
        nx = bins if ix is not None else len(xcat)
        ny = bins if iy is not None else len(ycat)
        img = [[(grid[(a, b)][1] / grid[(a, b)][0] * 100) if (a, b) in grid else math.nan for a in range(nx)]
               for b in range(ny)]  # fmt: skip
        fig, ax = plt.subplots(figsize=(7, 4.5))
        extent = [ex[0] if ex else -0.5, ex[-1] if ex else nx - 0.5, ey[0] if ey else -0.5, ey[-1] if ey else ny - 0.5]
        im = ax.imshow(img, origin="lower", aspect="auto", extent=extent, cmap="RdYlGn", vmin=0, vmax=100)
        if xcat:
            ax.set_xticks(range(nx), [str(v) for v in xcat])
        if ycat:
            ax.set_yticks(range(ny), [str(v) for v in ycat])
        if ex and ey:  # the boundary of the survivable region
            cx = [0.5 * (ex[i] + ex[i + 1]) for i in range(nx)]
            cy = [0.5 * (ey[i] + ey[i + 1]) for i in range(ny)]
            try:
                ax.contour(cx, cy, img, levels=[50], colors="k", linewidths=1.2)
            except (ValueError, TypeError):
                pass  # too few filled bins for a contour
        fig.colorbar(im, ax=ax, label="survived, %")
        ax.set_xlabel(key_label(kx))
        ax.set_ylabel(key_label(ky))
        ax.set_title(f"{spec.name}: survival over {key_label(kx)} x {key_label(ky)}", fontsize=9)
        fig.tight_layout()
        p = folder / "survival_heatmap.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p.name)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    col = "final_position_error_m" if any(math.isfinite(v) for v in cols["final_position_error_m"]) else "final_error_z"
    ok = [abs(v) for v, s in zip(cols[col], cols["survived"]) if s and math.isfinite(v)]
    if ok:
        axes[0].hist(ok, bins=40)
    axes[0].set_xlabel(f"{col} (survivors)")
    axes[0].set_ylabel("members")
    tilt = [v for v in cols["peak_tilt_deg"] if math.isfinite(v)]
    if tilt:
        axes[1].hist(tilt, bins=40)
        axes[1].set_xlabel("peak tilt, deg (all members)")
    else:
        rms = [v for v in cols["rms_error_z"] if math.isfinite(v)]
        axes[1].hist(rms, bins=40)
        axes[1].set_xlabel("RMS altitude error, m")
    fig.suptitle(f"{spec.name}: error distributions")
    fig.tight_layout()
    p = folder / "errors.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    written.append(p.name)
    return written


def _numeric_column(values):
    return all(isinstance(v, float) for v in values)


def summary_text(summary):
    lines = [
        f"study {summary['study']} (base {summary['base']}, seed {summary['seed']}): {summary['members']} members, "
        f"{summary['survived']} survived ({100 * summary['survival_rate']:.1f}%), {summary['diverged']} diverged"
    ]
    if summary.get("failed_to_run"):
        lines.append(f"{summary['failed_to_run']} member(s) could not run: their values make no valid scenario "
                     "(members.csv, column error, says why)")  # fmt: skip
    if summary.get("members_per_s"):
        lines.append(f"ran {summary['members_run_now']} members in {summary['wall_time_s']:.1f} s "
                     f"({summary['members_per_s']:,.0f} members/s)")  # fmt: skip
    b = summary.get("boundary_50pct")
    if b:
        over = summary["survival_over"]
        lines.append(f"50% survival boundary in {over['x']}" + (f" by {over['group']}:" if over["group"] else ":"))
        for g, x in b.items():
            lines.append(f"  {g}: {'none crossed' if x is None else f'{x:.3g}'}")
    return "\n".join(lines)
