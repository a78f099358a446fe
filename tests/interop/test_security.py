"""SROS2: the two node binaries secured (keystore made by scripts/sros2-keystore: the real
`ros2 security` from config/security/fjr.policy.xml, and config/security/governance.xml;
ROS_SECURITY_STRATEGY=Enforce), an uncredentialed rclpy intruder on
the same domain (the registry's Fast DDS has no security plugins), a secured observer (`fjr record`
in the enclave /fjr/observer) and a raw capture of the loopback.

The control run (unsecured) shows that the intruder and the capture would see everything: the
intruder receives joint_states and the capture holds the joint names. Secured, the intruder receives
no sample of any fjr topic, its torque commands never reach the plant (which never warns about a
second command publisher) and neither its commands nor its wrenches move the arm out of its band (the
observer's joint_states), and no joint name, topic name or joint position the observer recorded
appears in plaintext on the wire.
"""
import math
import os
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from conftest import BIN_DIR, PAPER, Q_D, REPO, REGULATION, Proc

ENCLAVES = ("/fjr/fjr_plant_node", "/fjr/fjr_controller_node", "/fjr/observer")
DEFAULT = QoSProfile(depth=10)
LATCHED = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Strings every unsecured run carries in plaintext: message fields.
SECRETS = (b"joint1", b"joint2", b"tip_fts_sensor", b"motor_position", b"vibration_suppression")
# A topic name the intruder itself never announces (its own discovery is plaintext and names the
# topics it subscribes to). Secured, it is still on the wire in plaintext in one place only
# (docs/SECURITY.md), which the test pins: the authentication handshake (the stateless writer, entity id
# 0x000201c3), whose c.perm is the signed permissions document, in the clear by the DDS Security spec.
# (With sros2's default governance, rtps_protection_kind SIGN, RustDDS 0.15.1's DCPSTopic announcements,
# writer 0x000002c2, carry topic names readable too; fjr's governance, ENCRYPT, hides them.)
TOPIC_NAME = b"rt/dynamic_joint_states"
ALLOWED_WRITERS = (b"\x00\x02\x01\xc3",)


def make_keystore(path, domain_id):
    """scripts/sros2-keystore: `ros2 security` commands, and fjr's governance (rtps ENCRYPT)."""
    venv = Path(sys.executable).parent.parent
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               AMENT_PREFIX_PATH=os.pathsep.join(p for p in (str(venv), os.environ.get("AMENT_PREFIX_PATH")) if p))
    r = subprocess.run([sys.executable, str(REPO / "scripts" / "sros2-keystore"), str(path)], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return path


class Capture:
    """Every frame on `lo` (a raw AF_PACKET socket: the namespace's own CAP_NET_RAW)."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(0x0003))
        self.sock.bind(("lo", 0))
        self.sock.settimeout(0.2)
        self.frames = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        while not self._stop.is_set():
            try:
                self.frames.append(self.sock.recv(65536))
            except socket.timeout:
                pass

    def stop(self):
        self._stop.set()
        self._t.join()
        self.sock.close()
        return b"".join(self.frames)


def read_bag(bag):
    out = {}
    types = {"/joint_states": JointState}
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        for _, ch, msg in make_reader(fh).iter_messages():
            if ch.topic in types:
                out.setdefault(ch.topic, []).append(deserialize_message(msg.data, types[ch.topic]))
    return out


@pytest.mark.parametrize("secured", [False, True], ids=["control_unsecured", "secured"])
def test_intruder_sees_nothing_and_commands_nothing(launch, ros, ros_env, domain_id, tmp_path, secured):
    env = {}
    if secured:
        ks = make_keystore(tmp_path / "keystore", domain_id)
        env = {"ROS_SECURITY_ENABLE": "true", "ROS_SECURITY_STRATEGY": "Enforce",
               "ROS_SECURITY_KEYSTORE": str(ks)}
    cap = Capture()
    files = (PAPER, REGULATION)
    # Lockstep: the arm's path does not depend on the machine's load (in realtime, missed periods
    # on a busy machine move it too; the cost of security in realtime is measured by scripts/bench).
    lockstep = {"clock_mode": "lockstep"}
    plant = launch("plant", "--enclave", ENCLAVES[0], params_files=files, params=lockstep, env=env)
    ctrl = launch("controller", "--enclave", ENCLAVES[1], params_files=files, params=lockstep, env=env)
    bag = tmp_path / "bag"
    rec_env = dict(ros_env, **env, ROS_SECURITY_ENCLAVE_OVERRIDE=ENCLAVES[2])
    rec = Proc("fjr_record", [str(BIN_DIR / "fjr"), "record", "-o", str(bag), "--duration", "8"], rec_env, tmp_path)
    launch.procs.append(rec)

    # The intruder: reads every fjr topic, commands 30 N·m and pushes 50 N at 100 Hz.
    got = {}
    n = ros.node
    for topic, typ, qos in (("/joint_states", JointState, DEFAULT), ("/motor_states", JointState, DEFAULT),
                            ("/fjr/wrench", WrenchStamped, DEFAULT),
                            ("/fjr/controller/state", Float64MultiArray, DEFAULT),
                            ("/fjr/controller/mode", String, LATCHED), ("/diagnostics", DiagnosticArray, DEFAULT)):
        n.create_subscription(typ, topic, lambda m, t=topic: got.setdefault(t, []).append(m), qos)
    tau = n.create_publisher(JointState, "/fjr/torque_cmd", DEFAULT)
    push = n.create_publisher(WrenchStamped, "/fjr/wrench_cmd", DEFAULT)
    end = time.monotonic() + 8.0
    while time.monotonic() < end:
        for p in (plant, ctrl):
            assert p.alive(), f"{p.name} exited ({p.popen.returncode}):\n{p.stderr()[-3000:]}"
        cmd = JointState()
        cmd.header.stamp = n.get_clock().now().to_msg()
        cmd.effort = [30.0, -30.0]
        tau.publish(cmd)
        w = WrenchStamped()
        w.header.frame_id = "base_link"
        w.wrench.force.x = 50.0
        push.publish(w)
        ros.spin_for(0.01)
    assert rec.wait(30) == 0, rec.stderr()[-3000:]
    wire = cap.stop()
    recorded = read_bag(bag)

    if not secured:
        # The control: everything is in the open.
        assert got.get("/joint_states"), f"the control intruder received nothing: {sorted(got)}"
        assert all(x in wire for x in SECRETS + (TOPIC_NAME,) if x != b"vibration_suppression"), \
            [x for x in SECRETS if x not in wire]
        assert "second publisher" in plant.stderr(), "the control intruder's commands reached no plant"
        return

    assert not got, {t: len(v) for t, v in got.items()}
    # The secured observer saw the secured pair run, and the plant counted nothing from the intruder.
    js = recorded.get("/joint_states", [])
    assert len(js) > 100, f"the secured observer recorded {len(js)} joint_states"
    # The intruder's torque commands never reached the plant: it never saw a second publisher. Its
    # 50 N push never did either: the arm stays in its band around q_d (regulation settles in ~3 s;
    # a 3 N push moves it more than 0.1 rad, tests/interop/test_inject.py).
    assert "second publisher" not in plant.stderr(), plant.stderr()[-3000:]
    tail = js[-len(js) // 4:]
    worst = max(math.hypot(m.position[0] - Q_D[0], m.position[1] - Q_D[1]) for m in tail)
    assert worst < 0.05, f"the arm left its band: |q - q_d| up to {worst:.3f} rad in the last quarter"
    # No plaintext: names, topic names, and the joint positions the observer decrypted.
    leaked = [s for s in SECRETS if s in wire]
    assert not leaked, f"plaintext on the loopback: {leaked}"
    named = [f for f in cap.frames if TOPIC_NAME in f]
    other = [f for f in named if not any(w in f[:f.index(TOPIC_NAME)] for w in ALLOWED_WRITERS)]
    assert not other, f"{len(other)} frames with a topic name in plaintext outside the handshake"
    values = {struct.pack("<d", q) for m in js[len(js) // 2:][:200] for q in m.position if q != 0.0}
    assert values, "no nonzero positions recorded"
    seen = [v for v in values if v in wire]
    assert not seen, f"{len(seen)} of {len(values)} recorded joint positions appear in plaintext on the wire"
    assert len(wire) > 100_000, f"the capture saw only {len(wire)} bytes"


def test_enforce_stops_the_binary_before_it_publishes_and_permissive_warns(launch, ros, ros_env, tmp_path):
    """The node binary itself: Enforce with a missing enclave exits 2, naming the directory, and never
    published (an rclpy reader of joint_states gets nothing); Permissive runs unsecured and says so."""
    ks = tmp_path / "empty_keystore"
    (ks / "enclaves").mkdir(parents=True)
    seen = []
    ros.node.create_subscription(JointState, "/joint_states", seen.append, DEFAULT)
    env = {"ROS_SECURITY_ENABLE": "true", "ROS_SECURITY_STRATEGY": "Enforce", "ROS_SECURITY_KEYSTORE": str(ks)}
    r = subprocess.run([str(BIN_DIR / "fjr_plant_node"), "--ros-args", "--params-file", str(PAPER),
                        "--enclave", "/fjr/fjr_plant_node"], env=dict(ros_env, **env), capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2, r.stderr
    err = r.stderr
    assert "SROS2" in err and str(ks / "enclaves" / "fjr" / "fjr_plant_node") in err, err
    ros.spin_for(0.5)
    assert not seen
    env["ROS_SECURITY_STRATEGY"] = "Permissive"
    plant = launch("plant", "--enclave", "/fjr/fjr_plant_node", env=env)
    ros.wait_for(lambda: seen, 30, "joint_states from the unsecured (Permissive) plant", procs=[plant])
    assert "running WITHOUT security" in plant.stderr(), plant.stderr()
