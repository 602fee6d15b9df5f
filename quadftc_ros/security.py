"""The graph's ROS 2 access-control policy (SROS2 policy format 0.2.0), generated from the topic
table: each node may publish exactly the topics it publishes and subscribe to the ones it reads,
plus what every rclpy node needs (/rosout, /parameter_events, its parameter services). No rclpy.

One more enclave, /quadftc/operator, is the person at the keyboard: it alone may send fault
commands, references and rotor health (the topics whose publisher is 'user'), call the nodes'
parameter services (`ros2 param set`), and read what `quadftc fault` and `quadftc watch` read. No
node enclave may call a parameter service, so under enforcement a gain changes only from there.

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


OPERATOR = "operator"
# what the operator's tools read: `quadftc fault` its answer, `quadftc watch` the trial
OPERATOR_READS = (
    T.FAULT_RESULT,
    T.ODOM,
    T.GROUND_TRUTH,
    T.ROTOR_THRUST,
    T.REFERENCE_ACTIVE,
    T.EFFECTIVENESS,
    T.CONTROLLER_MODE,
    T.FAULT_DETECTION,
    T.TRIAL_STATUS,
)


def operator_permissions():
    """(published topics, subscribed topics, parameter services it may call) of the operator."""
    pub = sorted(row[0] for row in T.TOPICS if row[3] == "user")
    services = [f"{node}/{s[2:]}" for node in T.NODE_NAMES for s in PARAMETER_SERVICES]
    return pub, sorted(OPERATOR_READS), services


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


def _profile(node, pub, sub, services):
    lines = [f'    <enclave path="{node[0]}">', "      <profiles>", f'        <profile ns="/" node="{node[1]}">']
    for mode, names in (("publish", (*pub, *ROS_PUBLISH)), ("subscribe", (*sub, *ROS_SUBSCRIBE))):
        lines.append(f'          <topics {mode}="ALLOW">')
        lines += [f"            <topic>{escape(t.lstrip('/'))}</topic>" for t in names]
        lines.append("          </topics>")
    for mode, names in services:
        lines.append(f'          <services {mode}="ALLOW">')
        lines += [f"            <service>{escape(s)}</service>" for s in names]
        lines.append("          </services>")
    return lines + ["        </profile>", "      </profiles>", "    </enclave>"]


def policy_xml(enclave=ENCLAVE):
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<policy version="0.2.0">', "  <enclaves>"]
    root = escape(enclave)
    for node, (pub, sub) in node_permissions().items():
        lines += _profile((f"{root}/{node}", node), pub, sub, [("reply", PARAMETER_SERVICES)])
    pub, sub, calls = operator_permissions()
    lines += _profile((f"{root}/{OPERATOR}", OPERATOR), pub, sub, [("request", calls)])
    lines += ["  </enclaves>", "</policy>", ""]
    return "\n".join(lines)
