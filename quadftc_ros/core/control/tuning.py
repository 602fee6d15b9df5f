"""Gains from the vehicle: a rule for the flight profile's cascade (the backstepping attitude law
inside, the position PID outside), from what bounds an attitude loop on a real vehicle.

Each backstepping channel closes as e'' + (ka + kb) e' + (1 + ka kb) e = 0 (Eq. 3-4..3-12 with the
model exact), a second-order loop of natural frequency w = sqrt(1 + ka kb); ka = kb = k gives the
damping k / sqrt(1 + k^2), about 1. The rule picks w per axis as the smallest of three bounds:

    motor lag        w <= 1 / (2 tau)               the rotors must follow the moments asked for
    control rate     w <= 2 pi f / 40               the 1 kHz loop stays a near-continuous one
    authority        w <= sqrt(a_max / e_ref)       a step of e_ref (20 deg) asks for no more
                                                    angular acceleration than the rotors give:
                     a_max = (moment from every rotor moved by df about hover) / J,
                     df = min(f_max - f_hover, f_hover - f_min)

then k = sqrt(w^2 - 1). The position loop sits SEPARATION (6) times slower than the slowest tilt
axis: w_o = w / 6, kp = w_o^2, kd = 2 zeta w_o with zeta = 0.9, ki = kp w_o / 8 (an integral
slower still). The altitude channel of the inner law keeps its thesis gains: under position
control the outer loop sets the thrust.

Yaw gets the slower tilt axis' gains (the allocator gives yaw up first, so its authority need not
bound it). On the flight vehicle (thrust 0 .. 2.5 x hover, 30 ms lag, 1 kHz) the rule gives
ka = kb = 15.5 and kp, kd, ki = 6.7, 4.7, 2.2: the hand tuning it flies with (15; 6, 4.5, 2).
"""

import math

E_REF = math.radians(20.0)  # rad: the attitude step the authority bound is sized for
SEPARATION = 6.0  # inner over outer natural frequency
ZETA = 0.9  # position loop damping
ALTITUDE_GAINS = (5.0, 30.0)  # the inner law's z channel (ka, kb): the thesis' own


def authority(vehicle, axis):
    """The largest angular acceleration (rad/s^2) the rotors give about body axis 0, 1 or 2 from
    hover, each rotor moved by the same df the limits allow on both sides."""
    geo = vehicle.geometry
    n = geo.count
    lo, hi = geo.thrust_limits()
    hover = vehicle.mass * vehicle.gravity / n
    df = min(min(h - hover for h in hi), min(hover - low for low in lo))
    row, scale = geo.unit[axis + 1], geo.scales[axis]
    moment = df * scale * sum(abs(x) for x in row)
    return moment / vehicle.inertia[axis]


def bandwidth(vehicle, control_rate, axis):
    """The tilt (or yaw) loop's natural frequency by the rule (module docstring), rad/s, and which
    bound set it."""
    tau = max(r.time_constant for r in vehicle.geometry.rotors)
    bounds = {
        "motor lag": 1.0 / (2.0 * tau) if tau > 0.0 else math.inf,
        "control rate": 2.0 * math.pi * control_rate / 40.0,
        "authority": math.sqrt(authority(vehicle, axis) / E_REF),
    }
    which = min(bounds, key=bounds.get)
    return bounds[which], which


def tuned_gains(vehicle, control_rate):
    """{'ka': [z, roll, pitch, yaw], 'kb': [...], 'position': {'kp', 'kd', 'ki'}, 'why': ...} for
    ``vehicle`` (VehicleParams with rotor limits) flown at ``control_rate`` Hz."""
    if not vehicle.geometry.limited:
        raise ValueError("gains from the vehicle need its rotor limits (actuators.thrust_min/thrust_max)")
    k, why, w = [], [], []
    for axis in range(2):
        wn, bound = bandwidth(vehicle, control_rate, axis)
        if wn <= 1.0:
            raise ValueError(f"axis {'xy'[axis]}: the rule's bandwidth {wn:.2f} rad/s leaves no gain (k^2 = w^2 - 1)")
        k.append(math.sqrt(wn * wn - 1.0))
        why.append(f"{('roll', 'pitch')[axis]}: {wn:.1f} rad/s ({bound})")
        w.append(wn)
    # yaw: as fast as the slower tilt axis; its authority does not bound it, the allocator gives
    # yaw up first when the rotors cannot give it (a yaw loop slowed to its authority, 3.3 rad/s
    # on the flight vehicle, left 5 deg of yaw after a silent 50% loss instead of 1)
    k.append(min(k))
    why.append(f"yaw: {min(w):.1f} rad/s (the tilt's; yaw is given up first)")
    wo = min(w) / SEPARATION
    kp = wo * wo
    return {
        "ka": [ALTITUDE_GAINS[0], *k],
        "kb": [ALTITUDE_GAINS[1], *k],
        "position": {"kp": kp, "kd": 2.0 * ZETA * wo, "ki": kp * wo / 8.0},
        "why": why + [f"position: {wo:.2f} rad/s (tilt / {SEPARATION:g})"],
    }
