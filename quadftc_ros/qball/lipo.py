"""A LiPo cell's open-circuit voltage against its state of charge: one plain function that the
Qball-X4's battery (qball/battery.py) runs and the batch engine's one-by-one loop compiles
(batch/kernel.py), so that the two cannot drift apart. Written without bisect so that it
compiles; it finds the same interval."""

# Open-circuit voltage of one LiPo cell vs state of charge (typical curve of a 1C discharge at
# rest; 3.0 V empty, 4.2 V full).
OCV_SOC = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
OCV_CELL = (3.00, 3.45, 3.68, 3.73, 3.77, 3.80, 3.84, 3.88, 3.93, 3.98, 4.07, 4.20)


def cell_ocv(soc):
    """One cell's open-circuit voltage at ``soc``, clamped to [0, 1] (a NaN reads as empty), linear
    between the curve's points."""
    soc = soc if soc > 0.0 else 0.0
    soc = soc if soc < 1.0 else 1.0
    i = 0
    while i < len(OCV_SOC) and OCV_SOC[i] < soc:  # bisect_left
        i += 1
    if i == 0:
        return OCV_CELL[0]
    s0, s1 = OCV_SOC[i - 1], OCV_SOC[i]
    v0, v1 = OCV_CELL[i - 1], OCV_CELL[i]
    return v0 + (v1 - v0) * (soc - s0) / (s1 - s0)
