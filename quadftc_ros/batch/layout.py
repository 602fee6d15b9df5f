"""The batch engine's member arrays, declared once: every column's name, width, units and meaning.

The compiled loops (kernel.py, lanes.py) index the rows of ``ints``, ``floats`` and ``out`` by the
offsets this module makes from the declarations (I_*, F_*, O_*: ``F_KA`` is where the four ka
gains start); engine.py fills the rows by the same names, and docs/batch.md's table is written from
them (tools/make_docs.py). A member's arrays:

    Members      what every member has: ints [m, NI], floats [m, NF], its geometry, waypoints, the
                 fault timeline's entries (segments), and out [m, NO]
    SensorArrays the sensor (noise and sensor faults), or None when no member has one
    QballArrays  the Qball-X4 powertrain, or None
    DetectorArrays  the fault detector, or None
    RecoveryArrays  the spin recovery after a lost rotor, or None
    DisturbanceArrays  wind, gusts and a centre of mass offset, or None
The compiled loop is specialised by which of the optional groups are None: a batch compiles only
what its members use.
"""

from typing import NamedTuple

from ..core.sim.metrics import ACCUMULATORS


class Field(NamedTuple):
    name: str
    width: int
    units: str
    meaning: str


INTS = (
    Field("model", 1, "", "0 simplified, 1 full, 2 rigid_body"),
    Field("controller", 1, "", "0 lyapunov, 1 adaptive"),
    Field("position", 1, "", "1: the position loop (reference.mode position)"),
    Field("odometry", 1, "", "1: the measurement decoded from its Odometry encoding"),
    Field("steps", 1, "", "control steps of the trial"),
    Field("substeps", 1, "", "physics (RK4) steps per control step"),
    Field("ground", 1, "", "1: a floor at z = 0"),
    Field("limited", 1, "", "1: some rotor has a thrust limit"),
    Field("lagged", 1, "", "1: some rotor has a motor lag"),
    Field("lateral", 1, "", "1: tilted rotors push sideways"),
    Field("segments", 1, "", "entries of the fault timeline"),
    Field("waypoints", 1, "", "waypoints of the position reference"),
    Field("freeze", 1, "", "1: the adaptive law holds its estimates while the allocator saturates"),
    Field("dt_ns", 1, "ns", "control period"),
    Field("fault_source", 1, "", "what the allocator is told: 0 nothing, 1 the annunciated faults, 2 the detector"),
    Field("failsafe", 1, "", "1: the controller's failsafe (descend)"),
    Field("sensor", 1, "", "1: the member has a sensor model (its row of SensorArrays)"),
    Field("qball", 1, "", "1: the member has the Qball-X4 powertrain (its row of QballArrays)"),
    Field("detector", 1, "", "1: the member runs the fault detector (its row of DetectorArrays)"),
    Field("recovery", 1, "", "1: the member has the spin recovery (its row of RecoveryArrays)"),
    Field("disturbance", 1, "", "1: wind, gusts or a centre of mass offset (its row of DisturbanceArrays)"),
)
FLOATS = (
    Field("control", 8, "kg, m/s^2, kg m^2, m", "the controller's vehicle: mass, g, Jx, Jy, Jz, s_x, s_y, s_z"),
    Field("ka", 4, "1/s", "Lyapunov gains ka (z, roll, pitch, yaw)"),
    Field("kb", 4, "1/s", "Lyapunov gains kb"),
    Field("c1", 4, "1/s", "adaptive constants c_i1"),
    Field("c2", 4, "1/s", "adaptive constants c_i2"),
    Field("gamma", 4, "", "adaptation rates"),
    Field("alpha0", 4, "", "initial estimates alpha_hat"),
    Field("alpha_low", 1, "", "projection bounds of alpha_hat (-inf: none)"),
    Field("alpha_high", 1, "", "(inf: none)"),
    Field("position_gains", 7, "", "kp, kd, ki, i_max, i_band, tan(tilt_max), climb_accel_max"),
    Field("altitude0", 1, "m", "the thesis reference: z_r at t = 0"),
    Field("altitude_rate", 1, "m/s", "dz_r/dt"),
    Field("attitude", 3, "rad", "reference roll, pitch, yaw"),
    Field("initial", 12, "SI", "the plant's initial state vector (TrueState.to_vector)"),
    Field("fault_time", 1, "s", "first fault (NaN: none)"),
    Field("bands", 4, "m, deg", "settling bands of the 5% criterion"),
    Field("box", 1, "m", "position box: further from the setpoint the trial has diverged"),
    Field("attitude_limit", 1, "rad", "beyond this roll or pitch the trial has diverged"),
    Field("failsafe", 5, "m/s, m/s^2, m, 1, deg", "descent rate, acceleration, land z, min_effectiveness, max_tilt"),
    Field("ground_friction", 1, "m/s^2", "the floor's friction deceleration mu g (0: frictionless)"),
)
OUT = (
    Field("metrics", ACCUMULATORS, "", "the metrics' accumulators (core/sim/metrics.py)"),
    Field("diverged", 1, "", "1: the trial diverged"),
    Field("reason", 1, "", "why (core/sim/plant.py REASONS)"),
    Field("steps", 1, "", "steps run"),
    Field("final_time", 1, "s", "sim time of the last step"),
    Field("estimates", 4, "", "the adaptive law's final estimates (NaN otherwise)"),
    Field("state", 12, "SI", "the final plant state vector"),
    Field("failsafe_time", 1, "s", "when the failsafe engaged (NaN: never)"),
    Field("tracks_position", 1, "", "1: the first step tracked a position setpoint (the position metrics count)"),
)


def _offsets(fields, prefix):
    out, at = {}, 0
    for f in fields:
        out[f"{prefix}{f.name.upper()}"] = at
        at += f.width
    return out, at


_I, NI = _offsets(INTS, "I_")
_F, NF = _offsets(FLOATS, "F_")
_O, NO = _offsets(OUT, "O_")
globals().update(_I, **_F, **_O)  # I_MODEL, F_KA, O_METRICS, ...: what the loops index by


class Members(NamedTuple):
    """Every member's arrays (m members of n rotors; S fault timeline entries and W waypoints at
    most, the shorter ones padded)."""

    ints: object  # int64 [m, NI]
    floats: object  # float64 [m, NF]
    drag: object  # [m, 6] the model's kd1..kd6 (0 for 'simplified')
    unit: object  # [m, 4, n] B_u
    allocation: object  # [m, n, 4] B_u^+
    lateral: object  # [m, 2, n] body x, y force per N of rotor thrust
    low: object  # [m, n] thrust limits, N (+-inf: none)
    high: object
    tau: object  # [m, n] motor time constants, s
    waypoints: object  # [m, W, 5] time s, x, y, z m, yaw rad
    seg_ns: object  # int64 [m, S] each entry's start
    seg_b: object  # [m, S, n] rotor effectiveness (a ramp's target)
    seg_c: object  # [m, S, 4] channel effectiveness
    seg_dyn: object  # [m, S, 7] the plant's Dynamics.constants
    seg_known: object  # [m, S, n] the annunciated effectiveness (a ramp's target when annunciated)
    seg_mode: object  # [m, S, n, 4] stuck and floating rotors (FaultState.modes)
    seg_ramp: object  # [m, S, n, 4] degradation ramps: start ns, end ns (-1: none), from, annunciated
    seg_m: object  # [m, S, n, 4] the allocation the annunciated faults leave (for the lanes)
    seg_flags: object  # int64 [m, S, 2] whether it keeps yaw, whether it is the plain B_u^+ (lanes)
    out: object  # [m, NO]


class SensorArrays(NamedTuple):
    seed: object  # int64 [m]
    white: object  # [m, 12] white noise sigma per channel and control step
    walk: object  # [m, 12] the walk's step sigma
    faults: object  # [m, S, 15, 3] each entry's sensor faults (odometry's 12, accelerometer's 3): mode, value, start ns
    estimator: object  # [m, 9] with an IMU and its filter (1, else 0), attitude, gyro bias and velocity
    #                    gains, gravity, the accelerometer's walk step and noise sigma, its range, the gyro's (rad/s)


class QballArrays(NamedTuple):
    seed: object  # int64 [m] the battery's noise seed
    pack: object  # [m, 5] BatteryParams.pack
    battery: object  # [m, 2] initial state of charge, measurement noise (V)
    motor: object  # [m, 7] MotorParams.constants
    compensation: object  # int64 [m]


class DetectorArrays(NamedTuple):
    settings: object  # [m, 15] detection.settings_tuple
    normalised: object  # [m, 4, n] the regression's B
    scale: object  # [m, 4] its row scales
    damping: object  # [m, 3] the rate damping kd4..kd6 the detector models
    detections: object  # out: [m, 2n, 4] rotor, time, kind, estimate
    estimate: object  # out: [m, n] the final estimate
    count: object  # out: int64 [m] detections made


class RecoveryArrays(NamedTuple):
    settings: object  # [m, 11] min_effectiveness, spin_min, partner_brake, ki, i_max, the lag factor, mass, g,
    #                   kp, kd, tan(tilt_max) (core/control/recovery.py)
    pairs: object  # int64 [m, 2, 2] the diagonal pairs (diagonal_pairs)
    npairs: object  # int64 [m] how many (0: not a quadrotor, it never engages)
    sign: object  # [m, 2] which way each pair spins the body
    rates: object  # [m, G] the gain schedule's spin rates
    gains: object  # [m, 2, G, 5] each pair's gain rows
    ng: object  # int64 [m] gains per row (4 without a motor lag)
    axis: object  # [m, n, 3] each rotor's partner_axis
    out: object  # out: [m, 4] when it engaged (NaN: never), the pair index, the partner (-1), lost rotors (bits)


class DisturbanceArrays(NamedTuple):
    seed: object  # int64 [m] the gusts' seed
    wind: object  # [m, 3] the mean wind, world x, y, z (m/s)
    sigma: object  # [m, 3] the gusts' standard deviation per axis (all 0: no gusts, no draws)
    coef: object  # [m, 3, 2] the gusts' a, b per control period (disturbance.gust_coefficients)
    cog: object  # [m, 3] the centre of mass offset, body (m)
    flags: object  # int64 [m, 2] whether it has gusts, whether it has an offset


def table():
    """The declarations as Markdown tables (docs/batch.md)."""
    rows = []
    for title, fields, prefix in (("ints", INTS, "I_"), ("floats", FLOATS, "F_"), ("out", OUT, "O_")):
        rows += [f"**{title}**", "", "| column | offset | width | units | meaning |", "|---|---|---|---|---|"]
        offsets = _offsets(fields, prefix)[0]
        for f in fields:
            at = offsets[prefix + f.name.upper()]
            rows.append(f"| `{f.name}` | {at} | {f.width} | {f.units or '-'} | {f.meaning} |")
        rows.append("")
    return "\n".join(rows).rstrip() + "\n"
