"""The graph's ROS 2 access-control policy (SROS2 policy format 0.2.0), generated from the topic
table: each node may publish exactly the topics it publishes and subscribe to the ones it reads,
plus what every rclpy node needs (/rosout, /parameter_events, its parameter services). No rclpy.

    quadftc policy > policy.xml
    ros2 security create_enclave keys /quadftc/plant    # one per node, then
    ros2 security create_permission keys /quadftc/plant policy.xml

See docs/nodes.md, 'Running with DDS security', for the rest (it needs a ROS install with the security
plug-ins; the PyPI Fast DDS build has none).
"""

from xml.sax.saxutils import escape

from . import topics as T

ENCLAVE = "/quadftc"
ROS_PUBLISH = ("/rosout", "/parameter_events")
ROS_SUBSCRIBE = ("/parameter_events",)
PARAMETER_SERVICES = (
    "~/describe_parameters",
    "~/get_parameter_types",
    "~/get_parameters",
    "~/get_type_description",
    "~/list_parameters",
    "~/set_parameters",
    "~/set_parameters_atomically",
)


def node_permissions():
    """{node: (published topics, subscribed topics)} from the topic table."""
    out = {n: (set(), set()) for n in T.NODE_NAMES}
    for row in T.TOPICS:
        for node in T.publishers_of(row):
            out[node][0].add(row[0])
    for topic, nodes in T.SUBSCRIBERS.items():
        for node in nodes:
            out[node][1].add(topic)
    return {n: (sorted(p), sorted(s)) for n, (p, s) in out.items()}


def policy_xml(enclave=ENCLAVE):
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<policy version="0.2.0">', "  <enclaves>"]
    for node, (pub, sub) in node_permissions().items():
        lines += [
            f'    <enclave path="{escape(enclave)}/{node}">',
            "      <profiles>",
            f'        <profile ns="/" node="{node}">',
        ]
        for mode, names in (("publish", (*pub, *ROS_PUBLISH)), ("subscribe", (*sub, *ROS_SUBSCRIBE))):
            lines.append(f'          <topics {mode}="ALLOW">')
            lines += [f"            <topic>{escape(t.lstrip('/'))}</topic>" for t in names]
            lines.append("          </topics>")
        lines.append('          <services reply="ALLOW">')
        lines += [f"            <service>{s}</service>" for s in PARAMETER_SERVICES]
        lines += ["          </services>", "        </profile>", "      </profiles>", "    </enclave>"]
    lines += ["  </enclaves>", "</policy>", ""]
    return "\n".join(lines)
