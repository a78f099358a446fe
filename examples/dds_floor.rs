//! The DDS floor for the node pair: a round trip through ros2-client/RustDDS between two processes
//! with nothing else on the path — one small `sensor_msgs/JointState` (a torque command's shape)
//! out, the same sample echoed back, each side a plain thread blocked on its subscription, the
//! control-stream QoS of the nodes (offered reliable, subscribed best-effort keep-last 1) and the
//! same realtime options (`--priority`, `--cpu`, as `realtime.priority` / `realtime.cpu`).
//! `scripts/bench` compares the nodes' state-to-command latency with it: what the pair adds on top
//! of this is fjr's own (the plant's step, the controller's law, the larger state sample); what
//! this costs above the raw UDP floor (`udp_floor`) is the DDS stack's (three thread hand-offs each
//! way: writer thread → event loop → socket → event loop → reader thread).
//!
//! ```sh
//! cargo build --release --example dds_floor
//! scripts/netns sh -c 'target/release/examples/dds_floor pong & \
//!     target/release/examples/dds_floor ping --count 20000 --rate 1000 --quit'
//! ```
//!
//! `pong`: echoes every ping until it receives one named `QUIT`. `ping`: waits until the pong
//! answers (discovery), then sends `--count` pings one at a time (the next only after the answer
//! or its 1 s timeout), paced on absolute deadlines at `--rate` Hz (`--rate 0`: back to back, the
//! next at once, as a lockstep run does), and prints the round-trip
//! time from `publish` to taking the echo, as a human line and a `json: {...}` line like
//! `udp_floor`'s. `ROS_DOMAIN_ID` selects the domain.

#[path = "common/round_trips.rs"]
mod round_trips;

use fjr_msgs::{Header, JointState, Time};
use fjr_ros::context::{control_qos, create_context, state_qos};
use fjr_ros::names::to_ros2_name;
use fjr_ros::names::NodeIdentity;
use fjr_ros::realtime::Realtime;
use fjr_ros::ros_args::RosArgs;
use fjr_ros::topics::message_type_name;
use fjr_ros::wait::ReadyWait;
use ros2_client::dds::{Context, Node, Publisher, Subscription};
use ros2_client::NodeOptions;
use round_trips::{cpu_json, process_cpu_seconds, RoundTrips};
use std::process::ExitCode;
use std::time::{Duration, Instant};

const USAGE: &str = "usage: dds_floor pong [--priority P] [--cpu C]\n       \
    dds_floor ping [--count N] [--rate HZ] [--warmup N] [--priority P] [--cpu C] [--quit]";

struct Args {
    mode: String,
    count: usize,
    rate: f64,
    warmup: usize,
    quit: bool,
    realtime: Realtime,
}

fn parse() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mode = it.next().ok_or("missing mode")?;
    if mode != "ping" && mode != "pong" {
        return Err(format!("unknown mode {mode}"));
    }
    let mut a = Args {
        mode,
        count: 20_000,
        rate: 1000.0,
        warmup: 200,
        quit: false,
        realtime: Realtime::default(),
    };
    let (mut priority, mut cpu) = (0i64, -1i64);
    while let Some(flag) = it.next() {
        let mut val = || it.next().ok_or(format!("{flag} needs a value"));
        let bad = |e: std::num::ParseIntError| format!("{flag}: {e}");
        match flag.as_str() {
            "--count" => a.count = val()?.parse().map_err(bad)?,
            "--warmup" => a.warmup = val()?.parse().map_err(bad)?,
            "--rate" => a.rate = val()?.parse().map_err(|e| format!("--rate: {e}"))?,
            "--priority" => priority = val()?.parse().map_err(bad)?,
            "--cpu" => cpu = val()?.parse().map_err(bad)?,
            "--quit" => a.quit = true,
            _ => return Err(format!("unknown argument {flag}")),
        }
    }
    if !(a.rate >= 0.0 && a.rate.is_finite()) {
        return Err("--rate must be >= 0 (0: back to back)".into());
    }
    a.realtime = Realtime::new(priority, cpu);
    Ok(a)
}

/// The context, its DDS threads on the transport's scheduling.
fn context(rt: &Realtime) -> anyhow::Result<Context> {
    let (ctx, scheduled) = rt.for_transport(create_context);
    if let Err(e) = scheduled {
        eprintln!(
            "dds_floor: {}: DDS threads on normal scheduling ({e})",
            rt.describe()
        );
    }
    Ok(ctx?)
}

struct Ends {
    _node: Node,
    tx: Publisher<JointState>,
    rx: Subscription<JointState>,
}

fn ends(ctx: &Context, name: &str, out: &str, inp: &str) -> anyhow::Result<Ends> {
    let id = NodeIdentity::from_args(&RosArgs::default(), name, "/")?;
    let mut node = ctx.new_node(id.node_name()?, NodeOptions::new().enable_rosout(false))?;
    // ros2-client's DDS endpoints as they are: nothing of fjr on the path.
    let ty = || message_type_name::<JointState>();
    let out = node.create_topic(&to_ros2_name(out)?, ty(), &state_qos())?;
    let inp = node.create_topic(&to_ros2_name(inp)?, ty(), &control_qos())?;
    let tx = node.create_publisher(&out, Some(state_qos()))?;
    let rx = node.create_subscription(&inp, Some(control_qos()))?;
    Ok(Ends {
        _node: node,
        tx,
        rx,
    })
}

fn ping_msg(seq: u64) -> JointState {
    JointState {
        header: Header::new(Time::from_nanos(seq), ""),
        name: vec!["joint1".into(), "joint2".into()],
        effort: vec![0.5, -0.25],
        ..Default::default()
    }
}

fn pong(a: &Args) -> anyhow::Result<()> {
    let ctx = context(&a.realtime)?;
    let mut e = ends(&ctx, "dds_floor_pong", "/dds_floor/pong", "/dds_floor/ping")?;
    if let Err(err) = a.realtime.enter_loop() {
        eprintln!(
            "dds_floor pong: {}: normal scheduling ({err})",
            a.realtime.describe()
        );
    }
    let mut wait = ReadyWait::new()?;
    wait.register(&mut e.rx, 0)?;
    eprintln!("dds_floor pong: echoing /dds_floor/ping");
    let mut quit = false;
    // The CPU both sides report is taken over the pinging, not discovery: from the first real ping.
    let mut window: Option<(Instant, Option<f64>)> = None;
    while !quit {
        wait.until_done(Instant::now() + Duration::from_secs(3600), |_| {
            while let Ok(Some((m, _))) = e.rx.take() {
                if m.name.first().map(String::as_str) == Some("QUIT") {
                    quit = true;
                } else if window.is_none() && m.header.stamp != Time::from_nanos(u64::MAX) {
                    window = Some((Instant::now(), process_cpu_seconds()));
                }
                let _ = e.tx.publish(m);
            }
            quit
        })?;
    }
    wait.release(&mut e.rx);
    eprintln!("dds_floor pong: quit");
    if let Some((t0, cpu0)) = window {
        println!(
            "json: {{\"wall_s\": {:.3}, {}}}",
            t0.elapsed().as_secs_f64(),
            cpu_json(cpu0)
        );
    }
    Ok(())
}

fn ping(a: &Args) -> anyhow::Result<()> {
    let ctx = context(&a.realtime)?;
    let mut e = ends(&ctx, "dds_floor_ping", "/dds_floor/ping", "/dds_floor/pong")?;
    if let Err(err) = a.realtime.enter_loop() {
        eprintln!(
            "dds_floor ping: {}: normal scheduling ({err})",
            a.realtime.describe()
        );
    }
    let mut wait = ReadyWait::new()?;
    wait.register(&mut e.rx, 0)?;
    // Discovery: ping u64::MAX until it comes back (volatile QoS: pings before matching are lost).
    let discovery = Instant::now() + Duration::from_secs(30);
    let mut matched = false;
    while !matched {
        anyhow::ensure!(Instant::now() < discovery, "no pong within 30 s");
        let _ = e.tx.publish(ping_msg(u64::MAX));
        wait.until(Instant::now() + Duration::from_millis(50), |_| {
            while let Ok(Some(_)) = e.rx.take() {
                matched = true;
            }
        })?;
    }
    // Back to back (rate 0): no pacing, and nothing counts as missed.
    let period = (a.rate > 0.0).then(|| Duration::from_secs_f64(1.0 / a.rate));
    let mut rtts = Vec::with_capacity(a.count);
    let mut lost = 0usize;
    // Answered after the next deadline, or lost: what the plant counts as a missed period.
    let mut missed = 0usize;
    let start = Instant::now();
    let cpu0 = process_cpu_seconds();
    let mut next = period.map(|p| Instant::now() + p);
    for seq in 0..(a.warmup + a.count) as u64 {
        if let Some(left) = next.and_then(|n| n.checked_duration_since(Instant::now())) {
            wait.until(Instant::now() + left, |_| {
                while let Ok(Some(_)) = e.rx.take() {}
            })?;
        }
        next = next.zip(period).map(|(n, p)| n + p);
        let msg = ping_msg(seq);
        let t0 = Instant::now();
        let _ = e.tx.publish(msg);
        let mut got = None;
        wait.until_done(t0 + Duration::from_secs(1), |_| {
            while let Ok(Some((m, _))) = e.rx.take() {
                if m.header.stamp == Time::from_nanos(seq) {
                    got = Some(t0.elapsed());
                }
            }
            got.is_some()
        })?;
        if seq as usize >= a.warmup {
            match got {
                Some(d) => rtts.push(d.as_secs_f64() * 1e6),
                None => lost += 1,
            }
            if got.map_or(true, |d| next.is_some_and(|n| t0 + d > n)) {
                missed += 1;
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = cpu_json(cpu0);
    if a.quit {
        let mut q = ping_msg(0);
        q.name = vec!["QUIT".into()];
        let _ = e.tx.publish(q);
        // Let the event loop send it before the process (and its writer) goes.
        std::thread::sleep(Duration::from_millis(200));
    }
    wait.release(&mut e.rx);
    let r = RoundTrips::of(rtts, lost, period.map(|_| missed));
    println!(
        "dds_floor: {} round trips ({} Hz, {} warm-up pings not counted, {lost} lost; {}) in {wall:.2} s: {}",
        r.count,
        a.rate,
        a.warmup,
        a.realtime.describe(),
        r.line()
    );
    println!(
        "json: {{\"count\": {}, \"lost\": {lost}, \"rate_hz\": {}, \"warmup\": {}, \"priority\": {}, \
         \"cpu\": {}, \"wall_s\": {wall:.3}, {cpu}, {}}}",
        r.count,
        a.rate,
        a.warmup,
        a.realtime.priority,
        a.realtime.cpu.map_or("null".to_string(), |c| c.to_string()),
        r.json_fields()
    );
    Ok(())
}

fn main() -> ExitCode {
    let a = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("dds_floor: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let r = if a.mode == "pong" { pong(&a) } else { ping(&a) };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dds_floor {}: {e:#}", a.mode);
            ExitCode::from(1)
        }
    }
}
