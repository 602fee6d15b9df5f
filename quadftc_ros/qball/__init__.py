"""The Quanser Qball-X4 test bed of Ch. 6 (no rclpy): battery, motors, thrust-to-PWM mapping.

Defaults come from public descriptions of the Qball-X4 and are configurable; each is named with
its source in ``params.py``.
"""
