"""Trials as data: trace assembly from messages, bags, run folders, figures, reports."""
