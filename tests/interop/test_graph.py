"""Graph: rclpy sees both nodes, every documented topic with its type, on the right nodes."""
import pytest
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

JS, WS = "sensor_msgs/msg/JointState", "geometry_msgs/msg/WrenchStamped"
DJS = "control_msgs/msg/DynamicJointState"
STR, F64A = "std_msgs/msg/String", "std_msgs/msg/Float64MultiArray"
DIAG, CLOCK = "diagnostic_msgs/msg/DiagnosticArray", "rosgraph_msgs/msg/Clock"
STD_PUBS = {"/rosout": "rcl_interfaces/msg/Log", "/parameter_events": "rcl_interfaces/msg/ParameterEvent"}

PLANT_PUBS = {"dynamic_joint_states": DJS, "joint_states": JS, "motor_states": JS, "fjr/wrench": WS,
              "/diagnostics": DIAG}
PLANT_SUBS = {"fjr/torque_cmd": JS, "fjr/wrench_cmd": WS}
CTRL_PUBS = {"fjr/torque_cmd": JS, "fjr/controller/mode": STR, "fjr/controller/state": F64A, "/diagnostics": DIAG}
CTRL_SUBS = {"dynamic_joint_states": DJS}
# The control streams the loop waits on: fjr subscribes to them best-effort (the newest sample,
# never a retransmission), everything else reliable; every publisher offers reliable.
BEST_EFFORT_SUBS = {"dynamic_joint_states", "fjr/torque_cmd"}
PARAM_SERVICES = ["describe_parameters", "get_parameter_types", "get_parameters", "list_parameters",
                  "set_parameters", "set_parameters_atomically"]


def resolve(ns, name):
    if name.startswith("/"):
        return name
    return (ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name


@pytest.mark.parametrize("ns,clock_mode", [("/", "realtime"), ("/robot1", "lockstep")])
def test_graph(launch, ros, ns, clock_mode):
    args = dict(params={"clock_mode": clock_mode}, ns=None if ns == "/" else ns)
    plant = launch("plant", **args)
    ctrl = launch("controller", **args)
    n = ros.node
    want_nodes = {("fjr_plant_node", ns), ("fjr_controller_node", ns)}
    ros.wait_for(lambda: want_nodes <= set(n.get_node_names_and_namespaces()), 15, "both nodes in the graph",
                 procs=[plant, ctrl])

    plant_pubs = {resolve(ns, k): v for k, v in PLANT_PUBS.items()}
    if clock_mode == "lockstep":
        plant_pubs["/clock"] = CLOCK
    plant_pubs.update(STD_PUBS)
    ctrl_pubs = {resolve(ns, k): v for k, v in CTRL_PUBS.items()} | STD_PUBS
    plant_subs = {resolve(ns, k): v for k, v in PLANT_SUBS.items()}
    ctrl_subs = {resolve(ns, k): v for k, v in CTRL_SUBS.items()}

    def by_node(fn, name):
        return {t: tuple(ty) for t, ty in fn(name, ns)}

    def graph_complete():
        try:
            return (by_node(n.get_publisher_names_and_types_by_node, "fjr_plant_node").keys() >= plant_pubs.keys()
                    and by_node(n.get_publisher_names_and_types_by_node, "fjr_controller_node").keys() >= ctrl_pubs.keys()
                    and by_node(n.get_subscriber_names_and_types_by_node, "fjr_plant_node").keys() >= plant_subs.keys()
                    and by_node(n.get_subscriber_names_and_types_by_node, "fjr_controller_node").keys() >= ctrl_subs.keys())
        except Exception:
            return False

    ros.wait_for(graph_complete, 15, "every endpoint of both nodes in the graph")
    assert by_node(n.get_publisher_names_and_types_by_node, "fjr_plant_node") == {k: (v,) for k, v in plant_pubs.items()}
    assert by_node(n.get_publisher_names_and_types_by_node, "fjr_controller_node") == {k: (v,) for k, v in ctrl_pubs.items()}
    assert by_node(n.get_subscriber_names_and_types_by_node, "fjr_plant_node") == {k: (v,) for k, v in plant_subs.items()}
    assert by_node(n.get_subscriber_names_and_types_by_node, "fjr_controller_node") == {k: (v,) for k, v in ctrl_subs.items()}

    # Topic list: every documented topic with exactly its documented type.
    topics = dict((t, list(ty)) for t, ty in n.get_topic_names_and_types())
    for t, ty in {**plant_pubs, **ctrl_pubs, **plant_subs, **ctrl_subs}.items():
        if t == "/clock":
            continue
        assert topics.get(t) == [ty], (t, topics.get(t))
    if ns != "/":
        # Nothing of ours outside the namespace except the absolute topics.
        outside = {t for t in topics if not t.startswith(ns + "/")}
        assert outside <= {"/diagnostics", "/clock", "/rosout", "/parameter_events"}, outside

    # Per-topic endpoint info: right nodes, reliable, volatile except the latched mode topic.
    def endpoints(fn, topic):
        return sorted((i.node_name, i.node_namespace, i.topic_type) for i in fn(topic))

    for topic, ty in plant_pubs.items() | ctrl_pubs.items():
        if topic in STD_PUBS:
            continue
        expect = sorted({(nm, ns, ty) for nm, pubs in (("fjr_plant_node", plant_pubs), ("fjr_controller_node", ctrl_pubs))
                         if topic in pubs})
        assert endpoints(n.get_publishers_info_by_topic, topic) == expect, topic
        for i in n.get_publishers_info_by_topic(topic):
            assert i.qos_profile.reliability == ReliabilityPolicy.RELIABLE, topic
            latched = topic.endswith("fjr/controller/mode")
            want_d = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
            assert i.qos_profile.durability == want_d, (topic, i.qos_profile.durability)
    for topic, ty in plant_subs.items() | ctrl_subs.items():
        expect = sorted({(nm, ns, ty) for nm, subs in (("fjr_plant_node", plant_subs), ("fjr_controller_node", ctrl_subs))
                         if topic in subs})
        assert endpoints(n.get_subscriptions_info_by_topic, topic) == expect, topic
        control = any(topic == resolve(ns, c) for c in BEST_EFFORT_SUBS)
        want_r = ReliabilityPolicy.BEST_EFFORT if control else ReliabilityPolicy.RELIABLE
        for i in n.get_subscriptions_info_by_topic(topic):
            assert i.qos_profile.reliability == want_r, (topic, i.qos_profile.reliability)

    # /clock: only where fjr publishes it (lockstep), only as rosgraph_msgs/msg/Clock, and no
    # subscription at all (ros2-client's spinner used to add one typed builtin_interfaces/msg/Time;
    # fjr runs no spinner, see fjr_ros::param_server).
    assert n.get_subscriptions_info_by_topic("/clock") == []
    clock_pubs = endpoints(n.get_publishers_info_by_topic, "/clock")
    if clock_mode == "lockstep":
        assert clock_pubs == [("fjr_plant_node", ns, CLOCK)]
        assert topics["/clock"] == [CLOCK]
    else:
        assert clock_pubs == []
        assert "/clock" not in topics

    # Parameter services, under the node's namespace.
    for node in ("fjr_plant_node", "fjr_controller_node"):
        services = {s for s, _ in n.get_service_names_and_types_by_node(node, ns)}
        for s in PARAM_SERVICES:
            assert resolve(ns, f"{node}/{s}") in services, (node, s, services)
