"""Shared fixtures. Tests that start ROS get their own domain id and stay on localhost."""

import os
import random

import pytest

# One ROS domain per test session, so other ROS processes on the machine are not seen.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(20, 99)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")


@pytest.fixture
def thesis_scenario():
    from quadftc_ros.core.scenario import parse_scenario

    def make(**kw):
        data = {"name": "test"}
        data.update(kw)
        return parse_scenario(data)

    return make
