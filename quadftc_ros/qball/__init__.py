"""The Quanser Qball-X4 test bed of Ch. 6 (no rclpy): battery, motors, thrust-to-PWM mapping.

Defaults come from public descriptions of the Qball-X4 and are configurable; each is named with
its source in ``params.py``. Importing this package registers the scenario files' ``qball``
section with the (qball-agnostic) scenario parser.
"""

from ..core.scenario import register_section
from .config import parse_qball

register_section("qball", parse_qball)
