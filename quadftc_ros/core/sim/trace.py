"""A trial's time series, column by column (compact arrays, one value per control step)."""

import struct
from array import array

NAN = float("nan")
NAN4 = (NAN,) * 4

# column name -> unit, for the columns every trace has; the per-rotor and Qball-X4 columns
# follow (see Trace.units)
FIXED = {
    "t": "s",
    "x": "m",
    "y": "m",
    "z": "m",
    "vx": "m/s",
    "vy": "m/s",
    "vz": "m/s",
    "roll": "rad",
    "pitch": "rad",
    "yaw": "rad",
    "droll": "rad/s",
    "dpitch": "rad/s",
    "dyaw": "rad/s",
    "x_ref": "m",
    "y_ref": "m",
    "z_ref": "m",
    "roll_ref": "rad",
    "pitch_ref": "rad",
    "yaw_ref": "rad",
    # the controller's wrench: total thrust along body z and the body moments it asked for
    "thrust": "N",
    "mx": "N m",
    "my": "N m",
    "mz": "N m",
    "lyapunov": "1",
    "alpha1": "1",
    "alpha2": "1",
    "alpha3": "1",
    "alpha4": "1",
    # rotors the allocator left at a limit
    "n_saturated": "1",
    # Qball-X4 (NaN otherwise): measured battery voltage
    "voltage": "V",
}
_STATE = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "droll", "dpitch", "dyaw")
_REF = ("x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref")
_WRENCH = ("thrust", "mx", "my", "mz")
_ALPHA = ("alpha1", "alpha2", "alpha3", "alpha4")


def rotor_columns(prefix, n):
    return tuple(f"{prefix}{i + 1}" for i in range(n))


class Trace:
    """Per rotor i = 1..N: f<i> thrust produced (N), b<i> true effectiveness; with a Qball-X4
    powertrain also pwm<i> (duty) and beq<i> (equivalent effectiveness). Rows are kept in one flat
    array (a step appends one row); ``trace[name]`` is a column."""

    def __init__(self, n_rotors=4):
        self.n_rotors = n_rotors
        self._f, self._b = rotor_columns("f", n_rotors), rotor_columns("b", n_rotors)
        self._pwm, self._beq = rotor_columns("pwm", n_rotors), rotor_columns("beq", n_rotors)
        self.names = (
            "t",
            *_STATE,
            *_REF,
            *_WRENCH,
            "lyapunov",
            *_ALPHA,
            "n_saturated",
            "voltage",
            *self._f,
            *self._b,
            *self._pwm,
            *self._beq,
        )  # the row order
        self._width = len(self.names)
        # a row goes in as the bytes of its doubles: array.extend converts a tuple item by item,
        # struct packs it at a third of the cost, the same bits
        self._pack = struct.Struct(f"{self._width}d").pack
        self._index = {name: i for i, name in enumerate(self.names)}
        self._rows = array("d")
        self._columns = None
        self._nan_rotors = (NAN,) * n_rotors

    def units(self):
        u = dict(FIXED)
        for prefix, unit in (("f", "N"), ("b", "1"), ("pwm", "1"), ("beq", "1")):
            u.update({c: unit for c in rotor_columns(prefix, self.n_rotors)})
        return u

    def __len__(self):
        return len(self._rows) // self._width

    @property
    def columns(self):
        """{name: array of its values}, made from the rows when asked for."""
        return {name: self[name] for name in self.names}

    def __getitem__(self, name):
        """The column ``name`` (an array), cut from the rows when first asked for at this length:
        a caller that reads a few columns pays for those alone."""
        n = len(self)
        if self._columns is None or self._columns[0] != n:
            self._columns = (n, {})
        cut = self._columns[1]
        if name not in cut:
            cut[name] = self._rows[self._index[name] :: self._width]
        return cut[name]

    def append(
        self,
        t,
        state,
        reference,
        wrench,
        thrust,
        rotor_eff,
        lyapunov,
        estimates,
        voltage=NAN,
        pwm=None,
        beq=None,
        n_saturated=0,
    ):
        """One step: ``state`` a VehicleState (what the controller saw), ``reference`` the
        (x, y, z, roll, pitch, yaw) it tracked (x, y NaN under the thesis' reference), ``wrench``
        (thrust N, mx, my, mz N m), ``n_saturated`` rotors at a limit."""
        self._rows.frombytes(
            self._pack(
                t,
                *state.values,
                *reference,
                *wrench,
                lyapunov,
                *(estimates if estimates is not None else NAN4),
                n_saturated,
                voltage,
                *thrust,
                *rotor_eff,
                *(pwm or self._nan_rotors),
                *(beq or self._nan_rotors),
            )
        )
