//! The Zenoh floor: the round trip of `examples/dds_floor.rs` — one small `sensor_msgs/JointState`
//! out, the same sample echoed back, each side a plain thread blocked on its subscription — over
//! ros2-client 0.12.1's Zenoh backend, which speaks rmw_zenoh's protocol (key expressions,
//! attachments, liveliness tokens). `scripts/bench` (part `floor`) sets it beside the UDP and DDS
//! floors: what one sample each way costs on each transport, in latency and CPU.
//!
//! The sessions are configured the ROS way, from `ZENOH_CONFIG_OVERRIDE` (and
//! `ZENOH_SESSION_CONFIG_URI`) on top of ros2-client's default peer config; the bench gives the
//! pong a loopback `listen/endpoints` and the ping the same address in `connect/endpoints`, so the
//! samples go peer to peer over TCP on the loopback, as rmw_zenoh's do once its router has
//! introduced the peers.
//!
//! ```sh
//! cargo build --release --manifest-path tests/bench/zenoh_floor/Cargo.toml --target-dir target/zenoh_floor
//! scripts/netns sh -c 'ZENOH_CONFIG_OVERRIDE="listen/endpoints=[\"tcp/127.0.0.1:7450\"]" \
//!     target/zenoh_floor/release/zenoh_floor pong & \
//!     ZENOH_CONFIG_OVERRIDE="connect/endpoints=[\"tcp/127.0.0.1:7450\"]" \
//!     target/zenoh_floor/release/zenoh_floor ping --count 20000 --rate 1000 --quit'
//! ```
//!
//! `pong`: echoes every ping until one named `QUIT`, then prints its CPU over the pinging as a
//! `json: {...}` line. `ping`: pings until the pong answers, then sends `--count` pings one at a
//! time, paced at `--rate` Hz (0: back to back), and prints the round trips as `dds_floor` does:
//! a human line and a `json: {...}` line with the same fields.

// The round-trip statistics and CPU figures of the other floors, shared by path (this crate is a
// workspace of its own).
#[path = "../../../../examples/common/round_trips.rs"]
mod round_trips;

use ros2_client::zenoh::{Context, Node, Publisher, Subscription};
use ros2_client::{MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use round_trips::{cpu_json, process_cpu_seconds, RoundTrips};
use serde::{Deserialize, Serialize};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct Header {
    stamp: Time,
    frame_id: String,
}

/// `sensor_msgs/JointState`, field for field (the CDR layout the DDS floor sends).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct JointState {
    header: Header,
    name: Vec<String>,
    position: Vec<f64>,
    velocity: Vec<f64>,
    effort: Vec<f64>,
}

const DISCOVERY: u64 = u64::MAX;

fn stamp(seq: u64) -> Time {
    Time {
        sec: (seq / 1_000_000_000) as i32,
        nanosec: (seq % 1_000_000_000) as u32,
    }
}

fn ping_msg(seq: u64) -> JointState {
    JointState {
        header: Header {
            stamp: stamp(seq),
            frame_id: String::new(),
        },
        name: vec!["joint1".into(), "joint2".into()],
        effort: vec![0.5, -0.25],
        ..Default::default()
    }
}

struct Ends {
    _ctx: Context,
    _node: Node,
    tx: Publisher<JointState>,
    rx: Subscription<JointState>,
}

type Error = Box<dyn std::error::Error>;

fn ends(name: &str, out: &str, inp: &str) -> Result<Ends, Error> {
    let ctx = Context::new()?;
    let node = ctx.new_node(NodeName::new("/", name)?, NodeOptions::new())?;
    let ty = || MessageTypeName::new("sensor_msgs", "JointState");
    let qos = QosProfile::default();
    let tx = node.create_publisher(&node.create_topic(&Name::new("/", out)?, ty(), &qos), None)?;
    let rx =
        node.create_subscription(&node.create_topic(&Name::new("/", inp)?, ty(), &qos), None)?;
    Ok(Ends {
        _ctx: ctx,
        _node: node,
        tx,
        rx,
    })
}

fn take(rx: &Subscription<JointState>) -> Result<JointState, Error> {
    Ok(futures::executor::block_on(rx.async_take())?.0)
}

fn pong() -> Result<(), Error> {
    let e = ends("zenoh_floor_pong", "pong", "ping")?;
    eprintln!("zenoh_floor pong: echoing /zenoh_floor/ping");
    let mut window: Option<(Instant, Option<f64>)> = None;
    loop {
        let m = take(&e.rx)?;
        if m.name.first().map(String::as_str) == Some("QUIT") {
            break;
        }
        if window.is_none() && m.header.stamp != stamp(DISCOVERY) {
            window = Some((Instant::now(), process_cpu_seconds()));
        }
        e.tx.publish(m).map_err(|e| format!("publish: {e:?}"))?;
    }
    eprintln!("zenoh_floor pong: quit");
    if let Some((t0, cpu0)) = window {
        println!(
            "json: {{\"wall_s\": {:.3}, {}}}",
            t0.elapsed().as_secs_f64(),
            cpu_json(cpu0)
        );
    }
    Ok(())
}

struct PingArgs {
    count: usize,
    rate: f64,
    warmup: usize,
    quit: bool,
}

fn ping(a: &PingArgs) -> Result<(), Error> {
    let e = ends("zenoh_floor_ping", "ping", "pong")?;
    // Discovery: ping until one comes back (pings before the subscriptions meet are lost).
    let give_up = Instant::now() + Duration::from_secs(30);
    'found: loop {
        if Instant::now() > give_up {
            return Err("no pong within 30 s".into());
        }
        e.tx.publish(ping_msg(DISCOVERY))
            .map_err(|e| format!("publish: {e:?}"))?;
        let until = Instant::now() + Duration::from_millis(50);
        while Instant::now() < until {
            if e.rx.try_take()?.is_some() {
                break 'found;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    // Late echoes of the discovery pings.
    std::thread::sleep(Duration::from_millis(100));
    while e.rx.try_take()?.is_some() {}
    let period = (a.rate > 0.0).then(|| Duration::from_secs_f64(1.0 / a.rate));
    let mut rtts = Vec::with_capacity(a.count);
    let mut missed = 0usize;
    let start = Instant::now();
    let cpu0 = process_cpu_seconds();
    let mut next = period.map(|p| Instant::now() + p);
    for seq in 0..(a.warmup + a.count) as u64 {
        if let Some(left) = next.and_then(|n| n.checked_duration_since(Instant::now())) {
            std::thread::sleep(left);
        }
        next = next.zip(period).map(|(n, p)| n + p);
        let t0 = Instant::now();
        e.tx.publish(ping_msg(seq))
            .map_err(|e| format!("publish: {e:?}"))?;
        while take(&e.rx)?.header.stamp != stamp(seq) {}
        let d = t0.elapsed();
        if seq as usize >= a.warmup {
            rtts.push(d.as_secs_f64() * 1e6);
            if next.is_some_and(|n| t0 + d > n) {
                missed += 1;
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = cpu_json(cpu0);
    if a.quit {
        let mut q = ping_msg(0);
        q.name = vec!["QUIT".into()];
        e.tx.publish(q).map_err(|e| format!("publish: {e:?}"))?;
        std::thread::sleep(Duration::from_millis(200));
    }
    let r = RoundTrips::of(rtts, 0, period.map(|_| missed));
    println!(
        "zenoh_floor: {} round trips ({} Hz, {} warm-up pings not counted, 0 lost) in {wall:.2} s: {}",
        r.count,
        a.rate,
        a.warmup,
        r.line()
    );
    println!(
        "json: {{\"count\": {}, \"lost\": 0, \"rate_hz\": {}, \"warmup\": {}, \"wall_s\": {wall:.3}, {cpu}, {}}}",
        r.count,
        a.rate,
        a.warmup,
        r.json_fields()
    );
    Ok(())
}

fn parse(mut it: impl Iterator<Item = String>) -> Result<PingArgs, String> {
    let mut a = PingArgs {
        count: 20_000,
        rate: 1000.0,
        warmup: 200,
        quit: false,
    };
    while let Some(flag) = it.next() {
        let mut val = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--count" => a.count = val()?.parse().map_err(|e| format!("--count: {e}"))?,
            "--warmup" => a.warmup = val()?.parse().map_err(|e| format!("--warmup: {e}"))?,
            "--rate" => a.rate = val()?.parse().map_err(|e| format!("--rate: {e}"))?,
            "--quit" => a.quit = true,
            _ => return Err(format!("unknown argument {flag}")),
        }
    }
    if !(a.rate >= 0.0 && a.rate.is_finite()) || a.count == 0 {
        return Err("--rate must be >= 0 (0: back to back) and --count > 0".into());
    }
    Ok(a)
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let r = match args.next().as_deref() {
        Some("pong") => pong(),
        Some("ping") => match parse(args) {
            Ok(a) => ping(&a),
            Err(e) => Err(e.into()),
        },
        _ => Err("usage: zenoh_floor pong | zenoh_floor ping [--count N] [--rate HZ] [--warmup N] [--quit]".into()),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("zenoh_floor: {e}");
            ExitCode::from(1)
        }
    }
}
