"""The vehicle: its parameters and rotor geometry, frames, the rigid-body model and its states."""
