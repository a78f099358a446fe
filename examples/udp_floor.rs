//! The transport floor for the node pair: a raw UDP round trip on loopback between two processes,
//! with a payload the size of one `JointState` sample, no DDS. `scripts/bench` compares the nodes'
//! state-to-command latency with it.
//!
//! ```sh
//! cargo build --release --example udp_floor
//! scripts/netns sh -c 'target/release/examples/udp_floor server --bind 127.0.0.1:47000 &
//!     target/release/examples/udp_floor client --server 127.0.0.1:47000 --size 120 --count 60000 --rate 1000'
//! ```
//!
//! `server`: echoes every datagram back to its sender, until it receives the 4-byte datagram
//! `QUIT` (or a signal). `client`: sends `--count` pings of `--size` bytes, one at a time (the next
//! ping only after the previous answer, or its 1 s timeout), paced on absolute deadlines at
//! `--rate` pings per second (`--rate 0`: as fast as possible, back to back), and prints the
//! round-trip time from `send` to the matching `recv`: a human line and a `json: {...}` line.
//! Each ping carries its sequence number; a late answer to an earlier ping is skipped. Std only.

#[path = "common/round_trips.rs"]
mod round_trips;

use round_trips::{cpu_json, process_cpu_seconds, RoundTrips};
use std::net::UdpSocket;
use std::process::ExitCode;
use std::time::{Duration, Instant};

const USAGE: &str = "usage: udp_floor server [--bind ADDR]\n       \
    udp_floor client --server ADDR [--size BYTES] [--count N] [--rate HZ (0 = as fast as possible)] \
    [--warmup N] [--quit]";

struct Args {
    mode: String,
    bind: String,
    server: String,
    size: usize,
    count: usize,
    rate: f64,
    warmup: usize,
    quit: bool,
}

fn parse() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mode = it.next().ok_or("missing mode")?;
    let mut a = Args {
        mode,
        bind: "127.0.0.1:47000".into(),
        server: "127.0.0.1:47000".into(),
        size: 120,
        count: 60_000,
        rate: 1000.0,
        warmup: 100,
        quit: false,
    };
    while let Some(flag) = it.next() {
        let mut val = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--bind" => a.bind = val()?,
            "--server" => a.server = val()?,
            "--size" => a.size = val()?.parse().map_err(|e| format!("--size: {e}"))?,
            "--count" => a.count = val()?.parse().map_err(|e| format!("--count: {e}"))?,
            "--rate" => a.rate = val()?.parse().map_err(|e| format!("--rate: {e}"))?,
            "--warmup" => a.warmup = val()?.parse().map_err(|e| format!("--warmup: {e}"))?,
            "--quit" => a.quit = true,
            _ => return Err(format!("unknown argument {flag}")),
        }
    }
    if a.size < 8 {
        return Err("--size must be >= 8 (the sequence number)".into());
    }
    if !(a.rate >= 0.0 && a.rate.is_finite()) {
        return Err("--rate must be >= 0".into());
    }
    Ok(a)
}

fn server(a: &Args) -> std::io::Result<()> {
    let sock = UdpSocket::bind(&a.bind)?;
    eprintln!("udp_floor server: echoing on {}", sock.local_addr()?);
    let mut buf = vec![0u8; 65_536];
    loop {
        let (n, from) = sock.recv_from(&mut buf)?;
        if &buf[..n] == b"QUIT" {
            eprintln!("udp_floor server: quit");
            return Ok(());
        }
        sock.send_to(&buf[..n], from)?;
    }
}

fn client(a: &Args) -> std::io::Result<()> {
    let sock = UdpSocket::bind("127.0.0.1:0")?;
    sock.connect(&a.server)?;
    sock.set_read_timeout(Some(Duration::from_secs(1)))?;
    let mut out = vec![0u8; a.size];
    for (i, b) in out.iter_mut().enumerate().skip(8) {
        *b = i as u8;
    }
    let mut buf = vec![0u8; 65_536];
    let period = (a.rate > 0.0).then(|| Duration::from_secs_f64(1.0 / a.rate));
    let mut rtts = Vec::with_capacity(a.count);
    let mut lost = 0usize;
    // Answered after the next deadline, or lost: what the plant counts as a missed period.
    let mut missed = 0usize;
    let start = Instant::now();
    let cpu0 = process_cpu_seconds();
    let mut next = Instant::now();
    let total = a.warmup + a.count;
    for seq in 0..total as u64 {
        if let Some(p) = period {
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
            next += p;
        }
        out[..8].copy_from_slice(&seq.to_le_bytes());
        let t0 = Instant::now();
        sock.send(&out)?;
        let answered = loop {
            match sock.recv(&mut buf) {
                Ok(n) if n >= 8 && buf[..8] == seq.to_le_bytes() => break true,
                Ok(_) => {} // a late answer to an earlier ping: keep waiting
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    break false
                }
                Err(e) => return Err(e),
            }
        };
        let rtt = t0.elapsed().as_secs_f64() * 1e6;
        if seq as usize >= a.warmup {
            if answered {
                rtts.push(rtt);
            } else {
                lost += 1;
            }
            if !answered || (period.is_some() && Instant::now() > next) {
                missed += 1;
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = cpu_json(cpu0);
    if a.quit {
        sock.send(b"QUIT")?;
    }
    let r = RoundTrips::of(rtts, lost, period.map(|_| missed));
    let rate = if a.rate > 0.0 {
        format!("{} Hz", a.rate)
    } else {
        "as fast as possible".to_string()
    };
    println!(
        "udp_floor: {} round trips of {} bytes ({rate}, {} warm-up pings not counted, {lost} lost) in {wall:.2} s: {}",
        r.count,
        a.size,
        a.warmup,
        r.line()
    );
    println!(
        "json: {{\"count\": {}, \"lost\": {lost}, \"size_bytes\": {}, \"rate_hz\": {}, \"warmup\": {}, \
         \"wall_s\": {wall:.3}, {cpu}, {}}}",
        r.count,
        a.size,
        a.rate,
        a.warmup,
        r.json_fields()
    );
    Ok(())
}

fn main() -> ExitCode {
    let a = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("udp_floor: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let r = match a.mode.as_str() {
        "server" => server(&a),
        "client" => client(&a),
        _ => {
            eprintln!("udp_floor: unknown mode {}\n{USAGE}", a.mode);
            return ExitCode::from(2);
        }
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("udp_floor: {e}");
            ExitCode::FAILURE
        }
    }
}
