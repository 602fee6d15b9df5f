"""A trial's time series, column by column (compact arrays, one value per control step)."""

from array import array

# column name -> unit; the order is the recording order
COLUMNS = {
    "t": "s",
    "x": "m", "y": "m", "z": "m",
    "vx": "m/s", "vy": "m/s", "vz": "m/s",
    "roll": "rad", "pitch": "rad", "yaw": "rad",
    "droll": "rad/s", "dpitch": "rad/s", "dyaw": "rad/s",
    "z_ref": "m", "roll_ref": "rad", "pitch_ref": "rad", "yaw_ref": "rad",
    "u1": "N", "u2": "N", "u3": "N", "u4": "N",
    "f1": "N", "f2": "N", "f3": "N", "f4": "N",
    "b1": "1", "b2": "1", "b3": "1", "b4": "1",
    "lyapunov": "1",
    "alpha1": "1", "alpha2": "1", "alpha3": "1", "alpha4": "1",
    # Qball-X4 (NaN otherwise): measured battery voltage, PWM duty, equivalent effectiveness
    "voltage": "V", "pwm1": "1", "pwm2": "1", "pwm3": "1", "pwm4": "1",
    "beq1": "1", "beq2": "1", "beq3": "1", "beq4": "1",
}
NAN4 = (float("nan"),) * 4


class Trace:
    def __init__(self):
        self.columns = {name: array("d") for name in COLUMNS}

    def __len__(self):
        return len(self.columns["t"])

    def __getitem__(self, name):
        return self.columns[name]

    def append(self, t, state, euler_rates, reference, u, thrust, rotor_eff, lyapunov, estimates,
               voltage=float("nan"), pwm=NAN4, beq=NAN4):
        c = self.columns
        c["t"].append(t)
        for name, v in zip(("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw"), state):
            c[name].append(v)
        for name, v in zip(("droll", "dpitch", "dyaw"), euler_rates):
            c[name].append(v)
        for name, v in zip(("z_ref", "roll_ref", "pitch_ref", "yaw_ref"), reference):
            c[name].append(v)
        for name, v in zip(("u1", "u2", "u3", "u4"), u):
            c[name].append(v)
        for name, v in zip(("f1", "f2", "f3", "f4"), thrust):
            c[name].append(v)
        for name, v in zip(("b1", "b2", "b3", "b4"), rotor_eff):
            c[name].append(v)
        c["lyapunov"].append(lyapunov)
        est = estimates if estimates is not None else NAN4
        for name, v in zip(("alpha1", "alpha2", "alpha3", "alpha4"), est):
            c[name].append(v)
        c["voltage"].append(voltage)
        for name, v in zip(("pwm1", "pwm2", "pwm3", "pwm4"), pwm):
            c[name].append(v)
        for name, v in zip(("beq1", "beq2", "beq3", "beq4"), beq):
            c[name].append(v)
