"""The generated access-control policy against what the nodes really create: every topic a node
publishes or subscribes in any shipped set-up is allowed to it, and every allowance is used."""

import xml.etree.ElementTree as ET

import pytest

from quadftc_ros.core.scenario import load_scenario
from quadftc_ros.nodes.graph import node_parameters, write_params_file, write_resolved_scenario
from quadftc_ros.security import node_permissions, policy_xml

pytestmark = pytest.mark.ros
ROS_OWN = {"/rosout", "/parameter_events"}


def created_topics(scenario_name, tmp_path):
    import rclpy

    from quadftc_ros.nodes.composed import graph_factories

    sc = load_scenario(scenario_name)
    resolved = write_resolved_scenario(sc, tmp_path / f"{scenario_name}.yaml")
    params = node_parameters(sc, resolved, "", "")
    pf = write_params_file(params, tmp_path / f"{scenario_name}.params.yaml")
    ctx = rclpy.Context()
    rclpy.init(args=["--ros-args", "--params-file", str(pf)], context=ctx)
    out = {}
    nodes = []
    from quadftc_ros.nodes.views import ViewsNode

    try:
        for factory in [*graph_factories(), ViewsNode]:  # (the views node is started beside a trial)
            node = factory(context=ctx)
            if node is None:
                continue
            nodes.append(node)
            out[node.get_name()] = (
                {p.topic_name for p in node.publishers} - ROS_OWN,
                {s.topic_name for s in node.subscriptions} - ROS_OWN,
            )
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return out


def test_the_policy_allows_exactly_what_the_nodes_use(tmp_path):
    allowed = node_permissions()
    used = {n: (set(), set()) for n in allowed}
    cases = ("ch4_rotor_3_loss50", "ch5_adaptive_loss80", "ch6_battery_low", "flight_quad_x_noisy_rotor1_loss50_active")
    cases += ("flight_quad_x_rotor1_failure_land",)  # the failsafe and the spin recovery: /quadftc/controller_mode
    cases += ("flight_quad_x_wind5_gusts",)  # wind: /quadftc/wind
    for name in cases:
        for node, (pub, sub) in created_topics(name, tmp_path).items():
            assert pub <= set(allowed[node][0]), (name, node, pub - set(allowed[node][0]))
            assert sub <= set(allowed[node][1]), (name, node, sub - set(allowed[node][1]))
            used[node][0].update(pub)
            used[node][1].update(sub)
    from quadftc_ros.nodes.views import TFMessage

    if TFMessage is None:  # the PyPI wheels have no tf2_msgs: the views node cannot create /tf there
        used["views"][0].add("/tf")
    for node, (pub, sub) in allowed.items():
        assert set(pub) == used[node][0], (node, "publish allowed but never used", set(pub) - used[node][0])
        assert set(sub) == used[node][1], (node, "subscribe allowed but never used", set(sub) - used[node][1])


def test_the_policy_is_well_formed_sros2_xml():
    root = ET.fromstring(policy_xml())
    assert root.tag == "policy" and root.get("version") == "0.2.0"
    enclaves = root.findall("./enclaves/enclave")
    assert [e.get("path") for e in enclaves] == [f"/quadftc/{n}" for n in (*node_permissions(), "operator")]
    plant = root.find("./enclaves/enclave[@path='/quadftc/plant']/profiles/profile")
    published = [t.text for t in plant.find("topics[@publish='ALLOW']")]
    assert "quadftc/odom" in published and "quadftc/rotor_cmd" not in published


def test_a_recorder_subscribes_only_to_the_topics_its_scenario_has(tmp_path):
    """A plain Ch. 4 graph shows no Qball, adaptive or saturation topics (the recorder used to
    subscribe to every topic the package has, so `ros2 topic list` listed them all)."""
    qball = {"/quadftc/battery", "/quadftc/rotor_pwm", "/quadftc/equivalent_effectiveness"}
    extra = qball | {"/quadftc/adaptive_estimates", "/quadftc/saturation"}
    subs = {
        name: created_topics(name, tmp_path)["recorder"][1]
        for name in ("ch4_rotor_3_loss50", "ch5_adaptive_loss80", "ch6_battery_low", "flight_quad_x_rotor1_loss50")
    }
    assert not subs["ch4_rotor_3_loss50"] & extra
    assert subs["ch5_adaptive_loss80"] & extra == {"/quadftc/adaptive_estimates"}
    assert subs["ch6_battery_low"] & extra == qball
    assert subs["flight_quad_x_rotor1_loss50"] & extra == {"/quadftc/saturation"}
    assert "/quadftc/odom" in subs["ch4_rotor_3_loss50"]


def test_the_operator_enclave_allows_exactly_what_quadftc_fault_and_watch_use(monkeypatch):
    """The operator's tools, run against an empty graph, create exactly the topics the operator's
    enclave allows (plus the 'user' topics people publish with ros2 topic pub), and serve nothing."""
    import rclpy

    from quadftc_ros import topics as T
    from quadftc_ros.nodes import fault_command, watch
    from quadftc_ros.security import operator_permissions

    made = []
    real = rclpy.create_node

    def spy(*args, **kwargs):
        node = real(*args, **kwargs)
        destroy = node.destroy_node

        def destroyed():
            made.append(
                (
                    {p.topic_name for p in node.publishers} - ROS_OWN,
                    {s.topic_name for s in node.subscriptions} - ROS_OWN,
                    {s.srv_name for s in node.services},
                )
            )
            return destroy()

        node.destroy_node = destroyed
        return node

    monkeypatch.setattr(rclpy, "create_node", spy)
    assert fault_command.send('{"type": "clear"}', timeout=0.2)[0] == fault_command.NO_INJECTOR
    assert watch.watch(timeout=0.2, out=lambda line: None)[0] == watch.NO_TRIAL
    pub, sub, calls = operator_permissions()
    assert len(made) == 2 and all(not served for _, _, served in made)
    assert set().union(*(p for p, _, _ in made)) == {T.FAULT_COMMAND}
    assert set(pub) == {T.FAULT_COMMAND, T.REFERENCE, T.ROTOR_HEALTH}  # the 'user' rows of the topic table
    assert set().union(*(s for _, s, _ in made)) == set(sub)
    assert "controller/set_parameters" in calls and len(calls) == 7 * len(T.NODE_NAMES)


def test_only_the_operator_may_call_parameter_services():
    root = ET.fromstring(policy_xml())
    requests = {
        e.get("path"): [s.text for s in e.iter("service")]
        for e in root.findall("./enclaves/enclave")
        if e.find(".//services[@request='ALLOW']") is not None
    }
    assert list(requests) == ["/quadftc/operator"]
    assert "controller/set_parameters" in requests["/quadftc/operator"]
    op = root.find("./enclaves/enclave[@path='/quadftc/operator']/profiles/profile")
    assert "quadftc/fault_command" in [t.text for t in op.find("topics[@publish='ALLOW']")]
    assert op.find("services[@reply='ALLOW']") is None
