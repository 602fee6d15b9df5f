"""Faults: the fault state, fault events and their timeline, the sensor model and fault detection."""
