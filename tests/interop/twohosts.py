"""Two "hosts" on one machine: two network namespaces joined by a veth pair, and link faults on it.

    with TwoHosts() as net:
        plant = launch("plant", prefix=net.robot.enter)   # runs in the robot's namespace
        ctrl = launch("controller", prefix=net.control.enter)
        net.set_loss(20)    # 20 % random loss each way (nftables on the robot's veth end)
        net.set_loss(100)   # a partition
        net.set_loss(0)     # the link back

Each namespace belongs to a holder process (`unshare -n` then `cat`, reading a pipe from this process): it
lives while the holder or anything started in it lives, and the veth pair, its addresses and the
nftables table vanish with it. `close()` (the context manager's exit, also when a test fails) ends
the holders; if this process dies, the holders see their pipe close and exit on their own.

The addresses (10.231.0.1/24, 10.231.0.2/24) exist only inside the two namespaces, which have no
default route and no interface but `lo` and their veth end: nothing leaves them. Made from inside the
suite's loopback-only namespace (scripts/netns), where we hold CAP_NET_ADMIN and CAP_SYS_ADMIN
over namespaces we create.

DDS needs one thing on such a link, as on a LAN host without a default route: a multicast route
(`224.0.0.0/4 dev <veth>`), or SPDP's multicast to 239.255.0.1 has no way out. With it, RustDDS
(fjr's nodes) and Fast DDS (rclpy) discover each other across the veth by plain multicast, with no
initial peers and no interface whitelist.

Loss is injected by nftables (`numgen random mod 100 < N drop`) on both hooks of the robot's veth
end, so each direction loses N % of its packets. The kernel here has no netem: delay and reordering
cannot be injected.
"""
import itertools
import os
import shutil
import subprocess

SUBNET = "10.231.0"
TABLE = "fjr_fault"
_names = itertools.count()


def _run(argv):
    r = subprocess.run(argv, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)}: exit {r.returncode}: {r.stderr.strip()}")
    return r.stdout


class Host:
    """One network namespace, held by a holder process."""

    def __init__(self, name):
        self.name = name
        # The holder says when it is in its own namespace: before that, moving a link to its pid
        # would move it into ours.
        self.holder = subprocess.Popen(["unshare", "-n", "sh", "-c", "echo ready; exec cat"],
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if self.holder.stdout.readline().strip() != "ready":
            raise RuntimeError(f"the {name} namespace's holder did not start (exit {self.holder.wait()})")
        self.netns = f"/proc/{self.holder.pid}/ns/net"
        self.ifname = None
        self.addr = None

    @property
    def enter(self):
        """The argv prefix that runs a command inside this namespace."""
        return ["nsenter", f"--net={self.netns}"]

    def run(self, *argv):
        return _run(self.enter + list(argv))

    def up(self, ifname, addr):
        self.ifname, self.addr = ifname, addr
        self.run("ip", "link", "set", "lo", "up")
        self.run("ip", "addr", "add", f"{addr}/24", "dev", ifname)
        self.run("ip", "link", "set", ifname, "up")
        self.run("ip", "route", "add", "224.0.0.0/4", "dev", ifname)

    def interfaces(self):
        return sorted(l.split(":")[0].strip() for l in self.run("cat", "/proc/net/dev").splitlines()[2:])

    def close(self):
        if self.holder.poll() is None:
            self.holder.stdin.close()
            try:
                self.holder.wait(5)
            except subprocess.TimeoutExpired:
                self.holder.kill()
                self.holder.wait()


class TwoHosts:
    """`robot` (the plant's host) and `control` (the controller's), joined by one veth pair."""

    def __init__(self):
        for tool in ("ip", "nsenter", "unshare", "nft"):
            if shutil.which(tool) is None:
                raise RuntimeError(f"two-host tests need `{tool}` (iproute2, util-linux, nftables)")
        self.robot = Host("robot")
        self.control = Host("control")
        self.loss = 0
        try:
            n = f"{os.getpid() % 100000}{next(_names)}"
            a, b = f"fjr{n}r"[:15], f"fjr{n}c"[:15]
            _run(["ip", "link", "add", a, "type", "veth", "peer", "name", b])
            _run(["ip", "link", "set", a, "netns", str(self.robot.holder.pid)])
            _run(["ip", "link", "set", b, "netns", str(self.control.holder.pid)])
            self.robot.up(a, f"{SUBNET}.1")
            self.control.up(b, f"{SUBNET}.2")
        except Exception:
            self.close()
            raise

    def set_loss(self, percent):
        """Random loss of `percent` % in each direction (100: a partition; 0: none)."""
        if not 0 <= percent <= 100:
            raise ValueError(f"loss {percent} % is not in [0, 100]")
        if self.loss:
            self.robot.run("nft", "delete", "table", "inet", TABLE)
        if percent:
            v = self.robot.ifname
            rule = "drop" if percent == 100 else f"numgen random mod 100 < {percent} drop"
            script = (f"table inet {TABLE} {{\n"
                      f"  chain out {{ type filter hook output priority 0; policy accept; "
                      f"oifname \"{v}\" {rule}; }}\n"
                      f"  chain in {{ type filter hook input priority 0; policy accept; "
                      f"iifname \"{v}\" {rule}; }}\n}}\n")
            r = subprocess.run(self.robot.enter + ["nft", "-f", "-"], input=script, capture_output=True, text=True)
            if r.returncode != 0:
                raise RuntimeError(f"nft: {r.stderr.strip()}\n{script}")
        self.loss = percent

    def ruleset(self):
        return self.robot.run("nft", "list", "ruleset")

    def close(self):
        self.robot.close()
        self.control.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
