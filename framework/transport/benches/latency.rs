//! One-way latency between two processes: publish → the subscriber holding the trajectory,
//! for 100, 1 000 and 10 000 samples of 6 DoFs, over iceoryx2 (busy-polling subscriber and
//! the event-woken `next`) and the same bytes over a Unix domain socket, in one run.
//!
//! Latency = the subscriber's clock at receipt − the publisher's clock just before the
//! hand-over (both CLOCK_REALTIME, one machine). For iceoryx2 the trajectory is written and
//! sealed (checksum) before the clock starts, as a planner writing straight into the loan
//! would; the subscriber checks the header, not the checksum (its cost is reported apart).
//! For the socket the clock starts before `write_all` of the same bytes and stops after the
//! reader's `read_exact`: a socket has to copy them.
//!
//! A last table compares the two message types for one 5 s, 6-DoF trajectory at 1 kHz: its
//! 5 001 dense samples against its 255 cubic pieces (the fPC plan's count on the 256-point
//! bases): bytes, the publisher's cost from a planner's output to the hand-over (written
//! into the loan, sealed), the one-way latency and the subscriber's cost of 1 kHz samples.
//!
//! Run: `cargo bench -p humotion-transport --bench latency` (`-- --quick` for fewer rounds).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use humotion_sdk::Sample;
use humotion_transport::{
    PiecesPublisher, PiecesSubscriber, TrajectoryInfo, TrajectoryPublisher, TrajectoryStatus,
    TrajectorySubscriber, WireSample, checksum, now_ns,
};

const SIZES: [usize; 3] = [100, 1_000, 10_000];
const HEADER_BYTES: usize = 112;

fn trajectory(count: usize) -> Vec<Sample> {
    (0..count)
        .map(|i| {
            let t = i as f64 * 0.01;
            Sample {
                t,
                position: [t, -t, 0.5 * t, 0.1, 0.2, 0.3],
                velocity: [1.0; 6],
                acceleration: [0.0; 6],
            }
        })
        .collect()
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// The subscriber side: `mode` is `busy`, `event` or `socket`; prints one latency (ns) per
/// line after `rounds` receipts.
fn child(mode: &str, name: &str, size: usize, rounds: usize) {
    let mut latencies = Vec::with_capacity(rounds);
    if mode == "socket" {
        let mut stream = UnixStream::connect(name).unwrap();
        let mut buffer = vec![0u8; HEADER_BYTES + size * size_of::<WireSample>()];
        println!("ready");
        for _ in 0..rounds {
            stream.read_exact(&mut buffer).unwrap();
            let received = now_ns();
            let sent = u64::from_le_bytes(buffer[104..112].try_into().unwrap());
            latencies.push(received.saturating_sub(sent));
        }
    } else if mode == "pieces" {
        let mut subscriber = PiecesSubscriber::open(name).unwrap();
        subscriber.verify_checksums(false);
        println!("ready");
        while latencies.len() < rounds {
            let Some(message) = subscriber.try_next().unwrap() else {
                std::hint::spin_loop();
                continue;
            };
            let received = now_ns();
            assert_eq!(message.pieces().map(|p| p.pieces().len()), Some(size));
            latencies.push(received.saturating_sub(message.header().send_time_ns));
        }
    } else {
        let mut subscriber = TrajectorySubscriber::open(name).unwrap();
        subscriber.verify_checksums(false);
        println!("ready");
        while latencies.len() < rounds {
            let trajectory = if mode == "busy" {
                match subscriber.try_next().unwrap() {
                    Some(t) => t,
                    None => {
                        std::hint::spin_loop();
                        continue;
                    }
                }
            } else {
                subscriber.next(Some(Duration::from_secs(10))).unwrap().expect("a trajectory")
            };
            let received = now_ns();
            assert_eq!(trajectory.samples().len(), size);
            latencies.push(received.saturating_sub(trajectory.header().send_time_ns));
        }
    }
    let mut out = std::io::stdout().lock();
    for l in latencies {
        writeln!(out, "{l}").unwrap();
    }
}

fn spawn(
    mode: &str,
    name: &str,
    size: usize,
    rounds: usize,
) -> (std::process::Child, BufReader<std::process::ChildStdout>) {
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args(["--child", mode, name, &size.to_string(), &rounds.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap());
    let mut ready = String::new();
    lines.read_line(&mut ready).unwrap();
    assert_eq!(ready.trim(), "ready", "child did not start");
    (child, lines)
}

fn collect(mut child: std::process::Child, lines: BufReader<std::process::ChildStdout>) -> Vec<f64> {
    let mut values: Vec<f64> = lines.lines().map(|l| l.unwrap().parse::<f64>().unwrap() / 1000.0).collect();
    assert!(child.wait().unwrap().success());
    values.sort_by(f64::total_cmp);
    values
}

/// Publisher side over iceoryx2; returns sorted latencies (µs).
fn iceoryx2(mode: &str, size: usize, rounds: usize, gap: Duration) -> Vec<f64> {
    let name = format!("humotion/bench/{}/{mode}/{size}", std::process::id());
    let mut publisher = TrajectoryPublisher::open(&name).unwrap();
    let (child, lines) = spawn(mode, &name, size, rounds);
    let samples = trajectory(size);
    let info = TrajectoryInfo {
        planner: "bench",
        dof_count: 6,
        sample_period: 0.01,
        status: TrajectoryStatus::Planned,
    };
    // Let the subscriber connect before the first trajectory.
    publisher.serve(Duration::from_millis(100)).unwrap();
    for _ in 0..rounds {
        let prepared = publisher.prepare(&info, &samples).unwrap();
        prepared.send().unwrap();
        std::thread::sleep(gap);
    }
    collect(child, lines)
}

/// From the end of planning to the subscriber holding the trajectory (µs, sorted), over
/// iceoryx2 with a busy-polling subscriber. `in_place`: the planner wrote into a loan of
/// shared memory, so only the seal (header and checksum) and the hand-over remain; else it
/// wrote a `Vec`, which is copied into shared memory first (the publish path before the
/// loan). The planner's own writing is not timed in either case.
fn plan_end(in_place: bool, size: usize, rounds: usize, gap: Duration) -> Vec<f64> {
    use humotion_sdk::SampleBuffer;
    let name = format!("humotion/bench/{}/plan-end-{in_place}/{size}", std::process::id());
    let mut publisher = TrajectoryPublisher::open(&name).unwrap();
    let (child, lines) = spawn("busy", &name, size, rounds);
    let samples = trajectory(size);
    let info = TrajectoryInfo {
        planner: "bench",
        dof_count: 6,
        sample_period: 0.01,
        status: TrajectoryStatus::Planned,
    };
    publisher.serve(Duration::from_millis(100)).unwrap();
    let mut before_send = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        let started = if in_place {
            let mut loan = publisher.loan();
            loan.allocate(size).unwrap().copy_from_slice(&samples);
            let started = Instant::now();
            let sealed = loan.seal(&info).unwrap();
            before_send.push(started.elapsed().as_secs_f64() * 1e6);
            sealed.send().unwrap();
            started
        } else {
            let started = Instant::now();
            let prepared = publisher.prepare(&info, &samples).unwrap();
            before_send.push(started.elapsed().as_secs_f64() * 1e6);
            prepared.send().unwrap();
            started
        };
        std::hint::black_box(started);
        std::thread::sleep(gap);
    }
    // The child's values are send → receipt, in send order; add each round's time before
    // the send. (`collect` sorts, so read them unsorted here.)
    let mut child = child;
    let transit: Vec<f64> = lines.lines().map(|l| l.unwrap().parse::<f64>().unwrap() / 1000.0).collect();
    assert!(child.wait().unwrap().success());
    let mut total: Vec<f64> = transit.iter().zip(&before_send).map(|(t, b)| t + b).collect();
    total.sort_by(f64::total_cmp);
    total
}

/// A 5 s, 6-DoF trajectory as `pieces` cubic pieces (C², smooth).
fn pieces(count: usize) -> humotion_sdk::PiecewiseCubic {
    let mut p = humotion_sdk::PiecewiseCubic::new(6).unwrap();
    let h = 5.0 / count as f64;
    for k in 0..count {
        let t = k as f64 * h;
        let c: Vec<[f64; 4]> = (0..6)
            .map(|d| {
                let a = 0.1 * (1.0 + d as f64);
                [a * (t.sin() + 0.1 * t), a * (t.cos() + 0.1), -0.5 * a * t.sin(), -a * t.cos() / 6.0]
            })
            .collect();
        p.push(t, if k + 1 == count { 5.0 } else { (k + 1) as f64 * h }, &c).unwrap();
    }
    p
}

/// One message type's row of the dense-against-pieces table: (bytes, publisher cost µs
/// median, one-way latency µs sorted, subscriber's 1 kHz sampling µs median).
fn form_row(as_pieces: bool, rounds: usize, gap: Duration) -> (usize, f64, Vec<f64>, f64) {
    use humotion_sdk::{PieceBuffer, SampleBuffer};
    let trajectory = pieces(255);
    let view = trajectory.view().unwrap();
    let mut dense = vec![Sample::default(); 5001];
    view.sample_into(1000.0, &mut dense);
    let info = TrajectoryInfo {
        planner: "bench",
        dof_count: 6,
        sample_period: 1e-3,
        status: TrajectoryStatus::Planned,
    };
    let name = format!("humotion/bench/{}/form-{as_pieces}", std::process::id());
    let mut cost = Vec::with_capacity(rounds);
    let (bytes, (child, lines)) = if as_pieces {
        let mut publisher = PiecesPublisher::open(&name).unwrap();
        let spawned = spawn("pieces", &name, 255, rounds);
        publisher.serve(Duration::from_millis(100)).unwrap();
        for _ in 0..rounds {
            let started = Instant::now();
            let mut loan = publisher.loan();
            loan.allocate(255).unwrap().copy_from_slice(trajectory.pieces());
            let sealed = loan.seal(&info, 5.0).unwrap();
            cost.push(started.elapsed().as_secs_f64() * 1e6);
            sealed.send().unwrap();
            std::thread::sleep(gap);
        }
        (HEADER_BYTES + 255 * size_of::<humotion_sdk::Piece>(), spawned)
    } else {
        let mut publisher = TrajectoryPublisher::open(&name).unwrap();
        let spawned = spawn("busy", &name, 5001, rounds);
        publisher.serve(Duration::from_millis(100)).unwrap();
        for _ in 0..rounds {
            let started = Instant::now();
            let mut loan = publisher.loan();
            loan.allocate(5001).unwrap().copy_from_slice(&dense);
            let sealed = loan.seal(&info).unwrap();
            cost.push(started.elapsed().as_secs_f64() * 1e6);
            sealed.send().unwrap();
            std::thread::sleep(gap);
        }
        (HEADER_BYTES + 5001 * size_of::<WireSample>(), spawned)
    };
    let latency = collect(child, lines);
    cost.sort_by(f64::total_cmp);
    // The subscriber's side for pieces: its 1 kHz samples (dense ones arrive as samples).
    let mut sampling = Vec::with_capacity(200);
    let mut out = vec![Sample::default(); 5001];
    for _ in 0..200 {
        let started = Instant::now();
        view.sample_into(1000.0, std::hint::black_box(&mut out));
        sampling.push(started.elapsed().as_secs_f64() * 1e6);
    }
    sampling.sort_by(f64::total_cmp);
    (bytes, percentile(&cost, 0.5), latency, percentile(&sampling, 0.5))
}

/// The same bytes over a Unix domain socket; returns sorted latencies (µs).
fn socket(size: usize, rounds: usize, gap: Duration) -> Vec<f64> {
    let path = std::env::temp_dir().join(format!("humotion-bench-{}-{size}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let listener = UnixListener::bind(&path).unwrap();
    let (child, lines) = {
        let path = path.to_str().unwrap().to_owned();
        let handle = std::thread::spawn(move || spawn("socket", &path, size, rounds));
        let (mut stream, _) = listener.accept().unwrap();
        let (child, lines) = handle.join().unwrap();
        let samples: Vec<WireSample> = trajectory(size).iter().map(WireSample::from).collect();
        // SAFETY: repr(C) plain data, viewed as bytes.
        let payload = unsafe {
            std::slice::from_raw_parts(samples.as_ptr().cast::<u8>(), samples.len() * size_of::<WireSample>())
        };
        let mut message = vec![0u8; HEADER_BYTES];
        message.extend_from_slice(payload);
        for _ in 0..rounds {
            message[104..112].copy_from_slice(&now_ns().to_le_bytes());
            stream.write_all(&message).unwrap();
            std::thread::sleep(gap);
        }
        (child, lines)
    };
    let values = collect(child, lines);
    let _ = std::fs::remove_file(&path);
    values
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--child") {
        child(&args[2], &args[3], args[4].parse().unwrap(), args[5].parse().unwrap());
        return;
    }
    let quick = args.iter().any(|a| a == "--quick");
    let rounds = if quick { 200 } else { 2000 };
    let gap = Duration::from_micros(500);
    println!(
        "one-way latency, {rounds} trajectories each, 6 DoFs ({} B per sample), median / p99 in µs",
        size_of::<WireSample>()
    );
    println!(
        "| samples | bytes | iceoryx2, busy-polling | iceoryx2, event-woken `next` | Unix socket | socket / busy (median) | checksum (publish + verify) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for size in SIZES {
        let busy = iceoryx2("busy", size, rounds, gap);
        let event = iceoryx2("event", size, rounds, gap);
        let uds = socket(size, rounds, gap);
        let samples: Vec<WireSample> = trajectory(size).iter().map(WireSample::from).collect();
        let header = humotion_transport::TrajectoryHeader::default();
        let start = Instant::now();
        let mut sink = 0u64;
        for _ in 0..100 {
            sink ^= checksum(std::hint::black_box(&header), std::hint::black_box(&samples));
        }
        let checksum_us = start.elapsed().as_secs_f64() * 1e6 / 100.0;
        std::hint::black_box(sink);
        let cell = |v: &[f64]| format!("{:.2} / {:.2}", percentile(v, 0.5), percentile(v, 0.99));
        println!(
            "| {size} | {} | {} | {} | {} | {:.0}× | {:.1} µs each |",
            HEADER_BYTES + size * size_of::<WireSample>(),
            cell(&busy),
            cell(&event),
            cell(&uds),
            percentile(&uds, 0.5) / percentile(&busy, 0.5),
            checksum_us
        );
    }
    println!();
    println!("end of planning → subscriber holding the trajectory (busy-polling), median / p99 in µs");
    println!(
        "| samples | planner wrote a Vec, copied into shared memory | planner wrote into the loan (zero-copy) |"
    );
    println!("|---|---|---|");
    for size in [1_000, 10_000] {
        let copied = plan_end(false, size, rounds, gap);
        let in_place = plan_end(true, size, rounds, gap);
        let cell = |v: &[f64]| format!("{:.2} / {:.2}", percentile(v, 0.5), percentile(v, 0.99));
        println!("| {size} | {} | {} |", cell(&copied), cell(&in_place));
    }
    println!();
    println!(
        "one 5 s, 6-DoF trajectory at 1 kHz: dense samples against cubic pieces (busy-polling subscriber)"
    );
    println!(
        "| message | bytes | publisher: loan, write, seal (median µs) | one-way latency (median / p99 µs) | subscriber: samples at 1 kHz (median µs) |"
    );
    println!("|---|---|---|---|---|");
    for (label, as_pieces) in [("5001 samples", false), ("255 pieces", true)] {
        let (bytes, cost, latency, sampling) = form_row(as_pieces, rounds, gap);
        let sampling = if as_pieces { format!("{sampling:.2}") } else { "— (received as samples)".into() };
        println!(
            "| {label} | {bytes} | {cost:.2} | {:.2} / {:.2} | {sampling} |",
            percentile(&latency, 0.5),
            percentile(&latency, 0.99)
        );
    }
}
