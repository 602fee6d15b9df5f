"""Simulation: the plant (the vehicle with its faults over time), the offline engine, traces,
metrics and the trial JSON."""
