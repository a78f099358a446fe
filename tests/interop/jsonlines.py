"""What the suite's helper processes (observe.py, listen.py) share: JSON lines on stdout, the
/diagnostics record, and spinning until SIGINT/SIGTERM."""
import json
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def emit(obj):
    """One JSON object per line on stdout, flushed (the test reads it live)."""
    sys.stdout.write(json.dumps(obj, separators=(",", ":")) + "\n")
    sys.stdout.flush()


def ns(stamp):
    return stamp.sec * 10**9 + stamp.nanosec


def emit_diagnostics(msg):
    """One {"k": "diag", ...} line per status of a DiagnosticArray."""
    for s in msg.status:
        emit({"k": "diag", "name": s.name, "level": int.from_bytes(s.level, "little")
              if isinstance(s.level, bytes) else int(s.level), "msg": s.message,
              "stamp": ns(msg.header.stamp), "v": {kv.key: kv.value for kv in s.values}})


def spin(node):
    """Says ready, spins `node` until SIGINT/SIGTERM, then shuts down cleanly (exit 0)."""
    emit({"k": "ready"})
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        ex.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
