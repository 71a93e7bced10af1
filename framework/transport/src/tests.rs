//! The transport's own tests: two ports in one process, over real iceoryx2 services.

#![allow(clippy::unwrap_used)]
use super::*;

fn service(test: &str) -> String {
    format!("humotion/test/{}/{test}", std::process::id())
}

fn trajectory(count: usize, seed: f64) -> Vec<Sample> {
    (0..count)
        .map(|i| {
            let t = i as f64 * 0.01;
            Sample {
                t,
                position: [seed + t, (t * 3.0).sin(), -t, 0.1, 0.2, 0.3],
                velocity: [1.0, 3.0 * (t * 3.0).cos(), -1.0, 0.0, 0.0, 0.0],
                acceleration: [0.0, -9.0 * (t * 3.0).sin(), 0.0, 0.0, 0.0, 0.0],
            }
        })
        .collect()
}

const INFO: TrajectoryInfo<'static> =
    TrajectoryInfo { planner: "fpc", dof_count: 6, sample_period: 0.01, status: TrajectoryStatus::Planned };

#[test]
fn trajectories_arrive_bit_identical_in_order_and_a_late_subscriber_gets_the_last() {
    let name = service("roundtrip");
    let mut publisher = TrajectoryPublisher::open(&name).unwrap();
    let mut early = TrajectorySubscriber::open(&name).unwrap();
    let sent: Vec<Vec<Sample>> = [3, 1500, 5000].iter().map(|&n| trajectory(n, n as f64)).collect();
    for samples in &sent {
        publisher.publish(&INFO, samples).unwrap();
    }

    for (k, samples) in sent.iter().enumerate() {
        let got = early.next(Some(Duration::from_secs(5))).unwrap().unwrap();
        assert_eq!(got.header().sequence, k as u64 + 1);
        assert_eq!(got.header().planner(), "fpc");
        assert_eq!(got.missed(), 0);
        let bits = |s: &[Sample]| s.iter().flat_map(|s| s.position.map(f64::to_bits)).collect::<Vec<_>>();
        assert_eq!(got.samples(), samples.as_slice());
        assert_eq!(bits(got.samples()), bits(samples));
    }
    assert!(early.try_next().unwrap().is_none());
    let mut late = TrajectorySubscriber::open(&name).unwrap();
    publisher.serve(Duration::from_millis(20)).unwrap();
    let last = late.next(Some(Duration::from_secs(5))).unwrap().unwrap();
    assert_eq!(last.header().sequence, 3);
    assert_eq!(last.samples().len(), 5000);
}

#[test]
fn a_slow_subscriber_counts_what_it_missed() {
    let name = service("slow");
    let mut publisher = TrajectoryPublisher::open(&name).unwrap();
    let mut slow = TrajectorySubscriber::open(&name).unwrap();
    publisher.publish(&INFO, &trajectory(10, 0.0)).unwrap();
    assert_eq!(slow.try_next().unwrap().unwrap().header().sequence, 1);
    // Counting starts at the first trajectory received; now fall behind by five.
    let burst = SUBSCRIBER_QUEUE as u64 + 5;
    for k in 0..burst {
        publisher.publish(&INFO, &trajectory(10, k as f64)).unwrap();
    }
    let (mut received, mut missed) = (Vec::new(), 0);
    while let Some(t) = slow.try_next().unwrap() {
        received.push(t.header().sequence);
        missed += t.missed();
    }
    assert_eq!(*received.last().unwrap(), burst + 1, "the newest is kept");
    assert_eq!(received.len() as u64 + missed, burst, "{received:?} + {missed} missed");
    assert_eq!(missed, 5, "the queue holds {SUBSCRIBER_QUEUE}");
}

#[test]
fn two_publishers_taking_turns_cause_no_false_misses() {
    let name = service("two-publishers");
    let mut a = TrajectoryPublisher::open(&name).unwrap();
    let mut b = TrajectoryPublisher::open(&name).unwrap();
    let mut subscriber = TrajectorySubscriber::open(&name).unwrap();
    assert_eq!(subscriber.publishers(), 2);
    // Received in turn, as a listener between two planners sees them.
    let mut received = Vec::new();
    for k in 0..3 {
        for (publisher, count) in [(&mut a, 10), (&mut b, 20)] {
            publisher.publish(&INFO, &trajectory(count, k as f64)).unwrap();
            let t = subscriber.try_next().unwrap().unwrap();
            received.push((t.samples().len(), t.header().sequence, t.missed(), t.publisher_restarted()));
        }
    }
    assert_eq!(
        received,
        [
            (10, 1, 0, false),
            (20, 1, 0, true),
            (10, 2, 0, false),
            (20, 2, 0, false),
            (10, 3, 0, false),
            (20, 3, 0, false)
        ]
    );
}

#[test]
fn a_service_of_another_type_is_named_in_the_error() {
    let name = service("other-type");
    let _state = crate::arm_state::ArmStatePublisher::open(
        &name,
        crate::arm_state::ArmStateLayout::new(["joint"], [], 0).unwrap(),
    )
    .unwrap();
    let e = TrajectorySubscriber::open(&name).unwrap_err().to_string();
    assert!(e.contains("cannot open it as a humotion trajectory service (TrajectoryHeader header"), "{e}");
    assert!(
        e.contains(
            "differs in user header `humotion::ArmStateHeader/v2` (humotion: `humotion::TrajectoryHeader/v1`)"
        ),
        "{e}"
    );
    assert!(!e.contains("another version of humotion"), "{e}");
}

/// Sends a raw message on `name`'s service with `edit` applied to a valid header, and keeps
/// the publisher (its segment holds the sample) until `read` says the subscriber is done.
fn send_raw(
    name: &str,
    edit: impl Fn(&mut TrajectoryHeader),
    samples: &[Sample],
    read: std::sync::mpsc::Receiver<()>,
) {
    let endpoint = Endpoint::<WireSample, TrajectoryHeader>::open(name, "trajectory").unwrap();
    let publisher = endpoint.pubsub.publisher_builder().initial_max_slice_len(64).create().unwrap();
    let notifier = endpoint.event.notifier_builder().create().unwrap();
    let loan = publisher.loan_slice_uninit(samples.len()).unwrap();
    let mut sample = loan.write_from_fn(|i| WireSample::from(&samples[i]));
    let mut header = TrajectoryHeader {
        magic: MAGIC,
        format_version: FORMAT_VERSION,
        publisher_id: 99,
        sequence: 1,
        planner: planner_name("raw"),
        dof_count: 3,
        dof_mask: 7,
        sample_count: samples.len() as u64,
        sample_period_s: 0.01,
        ..Default::default()
    };
    header.checksum = checksum(&header, sample.payload());
    edit(&mut header);
    *sample.user_header_mut() = header;
    sample.send().unwrap();
    notifier.notify_with_custom_event_id(EventId::new(TRAJECTORY_EVENT)).unwrap();
    read.recv_timeout(Duration::from_secs(30)).expect("the subscriber reads within 30 s");
}

#[test]
fn other_format_versions_and_corrupt_messages_are_refused_by_name() {
    for (test, edit, expect) in [
        (
            "version",
            (|h: &mut TrajectoryHeader| h.format_version = 2) as fn(&mut TrajectoryHeader),
            "format version 2",
        ),
        ("checksum", |h: &mut TrajectoryHeader| h.checksum ^= 1, "checksum"),
        ("magic", |h: &mut TrajectoryHeader| h.magic = 0, "magic"),
    ] {
        let name = service(test);
        let mut subscriber = TrajectorySubscriber::open(&name).unwrap();
        let (done, read) = std::sync::mpsc::channel();
        let sender = {
            let name = name.clone();
            std::thread::spawn(move || send_raw(&name, edit, &trajectory(4, 0.0), read))
        };
        let error = subscriber.next(Some(Duration::from_secs(5))).unwrap_err();
        done.send(()).unwrap();
        let text = error.to_string();
        assert!(text.contains(&name) && text.contains(expect), "{test}: {text}");
        if test == "version" {
            assert!(matches!(error, TransportError::Version { found: 2, expected: FORMAT_VERSION, .. }));
        }
        sender.join().unwrap();
    }
}

#[test]
fn a_service_of_another_message_type_is_refused_at_open() {
    let name = service("foreign");
    let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
    let _foreign = node
        .service_builder(&name.as_str().try_into().unwrap())
        .publish_subscribe::<[u64]>()
        .open_or_create()
        .unwrap();
    let error = TrajectorySubscriber::open(&name).unwrap_err();
    assert!(matches!(error, TransportError::Service { .. }), "{error}");
    assert!(error.to_string().contains(&name), "{error}");
}

#[test]
fn nothing_arrives_within_a_timeout_when_nothing_is_published() {
    let mut subscriber = TrajectorySubscriber::open(&service("quiet")).unwrap();
    let start = std::time::Instant::now();
    assert!(subscriber.next(Some(Duration::from_millis(50))).unwrap().is_none());
    assert!(start.elapsed() >= Duration::from_millis(50));
}

#[test]
fn bad_requests_are_refused_with_the_service_named() {
    let name = service("invalid");
    let mut publisher = TrajectoryPublisher::open(&name).unwrap();
    let error = publisher.publish(&TrajectoryInfo { dof_count: 4, ..INFO }, &trajectory(3, 0.0)).unwrap_err();
    assert!(error.to_string().contains(&name) && error.to_string().contains("dof_count"), "{error}");
    assert!(
        matches!(TrajectoryPublisher::open(""), Err(TransportError::InvalidName(name)) if name.is_empty())
    );
}

/// Six DoFs over [0, 2] s in `count` pieces of a smooth, C² cubic spline-like function.
fn pieces(count: usize) -> humotion_sdk::PiecewiseCubic {
    let mut p = humotion_sdk::PiecewiseCubic::new(6).unwrap();
    let h = 2.0 / count as f64;
    for k in 0..count {
        let t = k as f64 * h;
        // x(t) = t³ − t on every DoF, scaled per DoF, expanded about t.
        let c: Vec<[f64; 4]> = (0..6)
            .map(|d| {
                let a = 1.0 + d as f64;
                [a * (t * t * t - t), a * (3.0 * t * t - 1.0), a * 3.0 * t, a]
            })
            .collect();
        p.push(t, if k + 1 == count { 2.0 } else { (k + 1) as f64 * h }, &c).unwrap();
    }
    p
}

#[test]
fn pieces_arrive_bit_identical_and_evaluate_as_sent() {
    let name = service("pieces");
    let mut publisher = PiecesPublisher::open(&name).unwrap();
    let mut subscriber = PiecesSubscriber::open(&name).unwrap();
    let sent = pieces(300);
    let view = sent.view().unwrap();
    publisher.publish(&INFO, &view).unwrap();
    // And through a loan the planner writes into, as `plan --publish --wire pieces` does.
    let mut loan = publisher.loan();
    humotion_sdk::PieceBuffer::allocate(&mut loan, 300).unwrap().copy_from_slice(sent.pieces());
    assert_eq!(loan.seal(&INFO, 2.0).unwrap().send().unwrap(), 2);
    for sequence in [1, 2] {
        let got = subscriber.next(Some(Duration::from_secs(5))).unwrap().unwrap();
        assert_eq!((got.header().sequence, got.header().planner(), got.missed()), (sequence, "fpc", 0));
        assert_eq!((got.header().piece_count, got.header().end_time_s), (300, 2.0));
        let received = got.pieces().unwrap();
        assert_eq!(received.pieces(), sent.pieces());
        let (mut a, mut b) = (Sample::default(), Sample::default());
        for t in [0.0, 0.77, 1.999, 2.0] {
            received.at(t, &mut a);
            view.at(t, &mut b);
            assert_eq!(a, b);
            assert!((a.position[5] - 6.0 * (t * t * t - t)).abs() < 1e-12, "{t}: {a:?}");
        }
    }
    // A subscriber for dense samples cannot open the pieces service, and says what it carries.
    let error = TrajectorySubscriber::open(&name).unwrap_err().to_string();
    assert!(
        error.contains("humotion::PiecesHeader/v1") && error.contains("humotion::WirePiece/v1"),
        "{error}"
    );
}

#[test]
fn pieces_that_do_not_form_a_trajectory_are_refused_before_sending_and_on_receipt() {
    let name = service("bad_pieces");
    let mut publisher = PiecesPublisher::open(&name).unwrap();
    let mut bad = pieces(4).pieces().to_vec();
    bad[2].start = bad[1].start;
    let mut loan = publisher.loan();
    humotion_sdk::PieceBuffer::allocate(&mut loan, 4).unwrap().copy_from_slice(&bad);
    let error = loan.seal(&INFO, 2.0).unwrap_err().to_string();
    assert!(error.contains(&name) && error.contains("piece 1 starts at 0.5 s"), "{error}");
    // Raw bytes: a flipped bit anywhere, a wrong count, a wrong end.
    let good = pieces(4);
    let bytes = encode_pieces(7, 1, &INFO, &good.view().unwrap());
    let (header, payload) = bytes.split_at(size_of::<PiecesHeader>());
    let (decoded_header, decoded) = decode_pieces(header, payload).unwrap();
    assert_eq!((decoded_header.piece_count, decoded.as_slice()), (4, good.pieces()));
    for byte in (0..bytes.len()).step_by(7).filter(|b| !(104..112).contains(b)) {
        let mut flipped = bytes.clone();
        flipped[byte] ^= 0x10;
        let (header, payload) = flipped.split_at(size_of::<PiecesHeader>());
        assert!(decode_pieces(header, payload).is_err(), "byte {byte}");
    }
    assert!(decode_pieces(header, &payload[..200]).unwrap_err().contains("4 pieces"));
    assert!(decode_pieces(header, &payload[..199]).unwrap_err().contains("200-byte pieces"));
}
