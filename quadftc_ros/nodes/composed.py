"""composed: plant, controller, fault_injector and recorder (and the qball_mapper when the
parameters configure one, the fault_detector when the recorder's scenario has a detector) in one
process on one executor, sharing one --params-file.

    ros2 run quadftc_ros composed --ros-args --params-file config/thesis_defaults.yaml

The process exits when the recorder has closed the trial (the plant's duration elapsed).
"""

from .controller import ControllerNode
from .fault_detector import FaultDetectorNode
from .fault_injector import FaultInjectorNode
from .plant import PlantNode
from .qball_mapper import QballMapperNode
from .recorder import RecorderNode
from .runtime import spin_nodes


def graph_factories():
    """The node factories of one trial graph, the recorder first; the mapper only when the plant
    takes PWM (the Qball-X4 set-up)."""
    built = {}

    def plant(**kw):
        built["plant"] = PlantNode(**kw)
        return built["plant"]

    def recorder(**kw):
        built["recorder"] = RecorderNode(**kw)
        return built["recorder"]

    def mapper(**kw):
        return QballMapperNode(**kw) if built["plant"].input == "pwm" else None

    def detector(**kw):
        sc = built["recorder"].scenario
        return FaultDetectorNode(**kw) if sc is not None and sc.detector is not None else None

    return [recorder, detector, FaultInjectorNode, ControllerNode, plant, mapper]


def main(args=None):
    return spin_nodes(graph_factories(), args)


if __name__ == "__main__":
    raise SystemExit(main())
