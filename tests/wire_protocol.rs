//! docs/wire-protocol.md against the Rust types: every layout table's sizes and offsets, the
//! service settings, the event ids, the magic numbers and the checksum test vector. A
//! document a foreign client is written from must not drift from the code.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::mem::{offset_of, size_of};

use humotion_tests::workspace_root;
use humotion_transport::arm_state::{
    ARM_STATE_MAGIC, ARM_STATE_VERSION, ArmStateHeader, ArmStateLayout, ArmStateStatus, ArmStateSummary,
    ArmStateValue, MAX_DISTANCES, MAX_JOINTS, NAMES_LEN,
};
use humotion_transport::{
    FORMAT_VERSION, MAGIC, MAX_PUBLISHERS, MAX_SUBSCRIBERS, SUBSCRIBER_QUEUE, TrajectoryHeader, WireSample,
};

fn document() -> String {
    std::fs::read_to_string(workspace_root().join("docs/wire-protocol.md")).unwrap()
}

/// The rows (offset, type, field) of the table under the heading `### NAME (N bytes)`, and N.
fn layout(doc: &str, name: &str) -> (usize, Vec<(usize, String, String)>) {
    let heading = doc
        .lines()
        .position(|l| l.starts_with(&format!("### {name} (")))
        .unwrap_or_else(|| panic!("no ### {name}"));
    let lines: Vec<&str> = doc.lines().collect();
    let size: usize = lines[heading].split('(').nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    let rows = lines[heading + 1..]
        .iter()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            (cells[1].parse().unwrap(), cells[2].to_owned(), cells[3].to_owned())
        })
        .collect();
    (size, rows)
}

/// tests/c/wire_layout.c built by the system C compiler (C11, warnings as errors) into the
/// scratch directory `scratch`; returns the executable.
fn c_reader(scratch: &str) -> std::path::PathBuf {
    let root = workspace_root();
    let out = humotion_tests::scratch_dir(scratch).join("wire_layout");
    let status = std::process::Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("framework/transport/include"))
        .arg("-o")
        .arg(&out)
        .arg(root.join("tests/c/wire_layout.c"))
        .status()
        .expect("a C compiler (cc) builds the header's test");
    assert!(status.success());
    out
}

/// The indented hex block after the line containing `marker`, joined.
fn documented_hex(doc: &str, marker: &str) -> String {
    doc.lines()
        .skip_while(|l| !l.contains(marker))
        .skip(1)
        .filter(|l| l.starts_with("    "))
        .take_while(|l| l.trim().chars().all(|c| c.is_ascii_hexdigit()))
        .map(str::trim)
        .collect()
}

/// Bytes of a documented type: `u32`, `f64[6]`, `u8[32]`.
fn bytes_of(kind: &str) -> usize {
    let (base, count) = match kind.split_once('[') {
        Some((base, rest)) => (base, rest.trim_end_matches(']').parse().unwrap()),
        None => (kind, 1),
    };
    count
        * match base {
            "u8" => 1,
            "u32" => 4,
            "u64" | "f64" => 8,
            other => panic!("unknown type {other}"),
        }
}

macro_rules! check_layout {
    ($doc:expr, $type:ty, $name:literal, [$($field:ident),+ $(,)?]) => {{
        let (size, rows) = layout($doc, $name);
        assert_eq!(size, size_of::<$type>(), "{} size", $name);
        let fields: Vec<(&str, usize)> = vec![$((stringify!($field), offset_of!($type, $field))),+];
        assert_eq!(rows.len(), fields.len(), "{}: the table has every field, no more", $name);
        let mut end = 0;
        for ((offset, kind, field), (name, actual)) in rows.iter().zip(&fields) {
            assert_eq!((field.as_str(), *offset), (*name, *actual), "{}.{field}", $name);
            assert_eq!(*offset, end, "{}.{field}: no gap before it", $name);
            end = offset + bytes_of(kind);
        }
        assert_eq!(end, size, "{}: the fields fill it", $name);
    }};
}

#[test]
fn the_layout_tables_match_the_types() {
    let doc = document();
    check_layout!(
        &doc,
        TrajectoryHeader,
        "TrajectoryHeader",
        [
            magic,
            format_version,
            publisher_id,
            sequence,
            planner,
            dof_count,
            dof_mask,
            sample_count,
            sample_period_s,
            start_time_s,
            status,
            reserved,
            checksum,
            send_time_ns,
        ]
    );
    check_layout!(&doc, WireSample, "WireSample", [t, position, velocity, acceleration]);
    check_layout!(
        &doc,
        ArmStateHeader,
        "ArmStateHeader",
        [
            magic,
            format_version,
            sequence,
            trajectory_sequence,
            step_count,
            joint_count,
            capsule_count,
            obstacle_count,
            row_len,
            period,
            status,
            collided,
            final_position_error,
            tracking_rms,
            min_clearance,
            names,
        ]
    );
    check_layout!(&doc, ArmStateValue, "ArmStateValue", [value]);
    {
        use humotion_transport::obstacles::*;
        check_layout!(
            &doc,
            ObstacleStatesHeader,
            "ObstacleStatesHeader",
            [magic, format_version, sequence, obstacle_count, stamp_s]
        );
        check_layout!(&doc, ObstacleState, "ObstacleState", [offset, velocity]);
        assert!(doc.contains(&format!("## Obstacle-state message (format version {OBSTACLES_VERSION})")));
        assert!(doc.contains(
            &format!("`{:#010X}`: the bytes `H`,`M`,`O`,`S`", OBSTACLES_MAGIC).replace("0X", "0x")
        ));
        assert!(doc.contains(&format!("(at most {MAX_OBSTACLE_STATES})")));
        // The type names a real service of this message carries are the documented ones.
        let service = format!("humotion/tests/{}/obstacle-types", std::process::id());
        let _publisher = ObstaclePublisher::open(&service).unwrap();
        let (header, state) = humotion_transport::service_types(&service).unwrap();
        assert!(
            doc.contains(&format!("`{header}`")) && doc.contains(&format!("`[{state}]`")),
            "{header} {state}"
        );
    }
    assert!(doc.contains(&format!("| J, at most {MAX_JOINTS} |")));
    assert!(doc.contains(&format!("(C × O at most {MAX_DISTANCES})")));
    assert!(doc.contains(&format!("| u8[{NAMES_LEN}] | names |")));
    assert!(doc.contains(&format!("## Arm-state message (format version {ARM_STATE_VERSION})")));
    assert!(doc.contains(&format!("| 4 | u32 | format_version | {ARM_STATE_VERSION} |")));
}

#[test]
fn settings_ids_magic_and_version_match_the_code() {
    let doc = document();
    for row in [
        format!("| subscriber max buffer size | {SUBSCRIBER_QUEUE} |"),
        format!("| max publishers | {MAX_PUBLISHERS} |"),
        format!("| max subscribers | {MAX_SUBSCRIBERS} |"),
        format!("| event: max notifiers / listeners | {MAX_PUBLISHERS} / {MAX_SUBSCRIBERS} |"),
        format!("`0x{MAGIC:08X}`"),
        format!("`0x{ARM_STATE_MAGIC:08X}`"),
        format!("# humotion's wire protocol (format version {FORMAT_VERSION})"),
        format!("`humotion::TrajectoryHeader/v{FORMAT_VERSION}`, size {}", size_of::<TrajectoryHeader>()),
        format!(
            "`humotion::WireSample/v{FORMAT_VERSION}`, dynamic (slice), size {}",
            size_of::<WireSample>()
        ),
        format!(
            "`humotion::ArmStateValue/v{ARM_STATE_VERSION}`, dynamic (slice), size {}",
            size_of::<ArmStateValue>()
        ),
        format!("`humotion::ArmStateHeader/v{ARM_STATE_VERSION}`, size {}", size_of::<ArmStateHeader>()),
    ] {
        assert!(doc.contains(&row), "docs/wire-protocol.md lacks `{row}`");
    }
    assert!(doc.contains("| 1 | publisher |") && doc.contains("| 2 | subscriber | hello"));
}

#[test]
fn the_checksum_test_vector_is_what_the_encoder_writes() {
    let doc = document();
    let (_, message) = humotion_tests::wire_test_vector();
    let checksum = u64::from_le_bytes(message[96..104].try_into().unwrap());
    assert!(
        doc.contains(&format!("checksum **{checksum:#018x}**")),
        "the documented checksum is {checksum:#018x}"
    );
    let hex: String = message[..size_of::<TrajectoryHeader>()].iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(documented_hex(&doc, "its header in hex"), hex);
    assert!(doc.contains(&format!("{}-byte message", message.len())));
}

/// framework/transport/include/humotion_wire.h, compiled by the system C compiler (and as
/// C++): every size and offset it gives is the Rust type's, and its checksum function
/// accepts the protocol's test vector.
#[test]
fn the_c_header_agrees_with_the_rust_types_and_the_test_vector() {
    let root = workspace_root();
    let include = root.join("framework/transport/include");
    let out = c_reader("wire-c-header");
    let cxx = std::process::Command::new("c++")
        .args(["-x", "c++", "-std=c++17", "-fsyntax-only", "-Wall", "-Werror", "-I"])
        .arg(&include)
        .arg(root.join("tests/c/wire_layout.c"))
        .status()
        .expect("a C++ compiler (c++) checks the header");
    assert!(cxx.success(), "the header compiles as C++");
    let output = std::process::Command::new(&out)
        .arg(root.join("tests/fuzz/corpus/wire/five_samples.bin"))
        .output()
        .unwrap();
    assert!(output.status.success());
    let text = String::from_utf8(output.stdout).unwrap();
    let value = |key: &str| -> usize {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{key} ")))
            .unwrap_or_else(|| panic!("{key} not printed in {text}"))
            .parse()
            .unwrap()
    };
    macro_rules! same {
        ($type:ty, $c:literal, [$($field:ident),+ $(,)?]) => {{
            assert_eq!(value($c.trim_start_matches("Humotion")), size_of::<$type>(), "{} size", $c);
            $(assert_eq!(value(&format!("{}.{}", $c, stringify!($field))), offset_of!($type, $field), "{}.{}", $c, stringify!($field));)+
        }};
    }
    same!(
        TrajectoryHeader,
        "HumotionTrajectoryHeader",
        [
            magic,
            format_version,
            publisher_id,
            sequence,
            planner,
            dof_count,
            dof_mask,
            sample_count,
            sample_period_s,
            start_time_s,
            status,
            reserved,
            checksum,
            send_time_ns,
        ]
    );
    same!(WireSample, "HumotionWireSample", [t, position, velocity, acceleration]);
    same!(
        ArmStateHeader,
        "HumotionArmStateHeader",
        [
            magic,
            format_version,
            sequence,
            trajectory_sequence,
            step_count,
            joint_count,
            capsule_count,
            obstacle_count,
            row_len,
            period,
            status,
            collided,
            final_position_error,
            tracking_rms,
            min_clearance,
            names,
        ]
    );
    same!(ArmStateValue, "HumotionArmStateValue", [value]);
    let constants = format!(
        "constants {FORMAT_VERSION} {MAGIC} {ARM_STATE_MAGIC} {ARM_STATE_VERSION} 2 {SUBSCRIBER_QUEUE} {MAX_PUBLISHERS} {MAX_SUBSCRIBERS} {MAX_JOINTS} {MAX_DISTANCES} {NAMES_LEN}"
    );
    assert!(text.contains(&constants), "{constants} not in {text}");
    assert!(text.contains("checksum ok b5a3f678c6f3f762"), "{text}");
    // A C reader walks the names table and finds the rows where the header says they are.
    let names = ["shoulder", "elbow"];
    let layout = ArmStateLayout::new(names, ["forearm", "hand"], 3).unwrap();
    let summary = ArmStateSummary {
        trajectory_sequence: 4,
        period: 1e-3,
        status: ArmStateStatus::Ok,
        collided: false,
        final_position_error: 1e-6,
        tracking_rms: 2e-6,
        min_clearance: 0.05,
    };
    let steps = 3;
    let header = layout.header(&summary, steps);
    let values: Vec<f64> = (0..steps as usize * layout.row_len()).map(|i| i as f64 / 7.0).collect();
    // SAFETY: ArmStateHeader is repr(C) plain data without padding (the layout test above).
    let header_bytes =
        unsafe { std::slice::from_raw_parts((&raw const header).cast::<u8>(), size_of::<ArmStateHeader>()) };
    let mut message = header_bytes.to_vec();
    message.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    let path = out.with_file_name("arm_state.bin");
    std::fs::write(&path, &message).unwrap();
    let output = std::process::Command::new(&out)
        .arg(root.join("tests/fuzz/corpus/wire/five_samples.bin"))
        .arg(&path)
        .output()
        .unwrap();
    assert!(output.status.success(), "the C reader accepts the message: {output:?}");
    let text = String::from_utf8(output.stdout).unwrap();
    assert!(text.contains("names shoulder elbow forearm hand\n"), "{text}");
    let last: Vec<f64> = text
        .lines()
        .find_map(|l| l.strip_prefix("last row "))
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(last, values[(steps as usize - 1) * layout.row_len()..]);
}

/// The pieces message: its layout tables, type names and magic in the document, its test
/// vector (documented checksum and header, and the corpus file), and the C header's structs,
/// checksum and evaluation against the Rust types and `Pieces::at`.
#[test]
fn the_pieces_message_is_documented_and_read_alike_in_c() {
    use humotion_transport::{PIECES_FORMAT_VERSION, PIECES_MAGIC, PiecesHeader, WirePiece};
    let doc = document();
    check_layout!(
        &doc,
        PiecesHeader,
        "PiecesHeader",
        [
            magic,
            format_version,
            publisher_id,
            sequence,
            planner,
            dof_count,
            dof_mask,
            piece_count,
            end_time_s,
            sample_period_s,
            status,
            reserved,
            checksum,
            send_time_ns,
        ]
    );
    check_layout!(&doc, WirePiece, "WirePiece", [start, coefficients]);
    for row in [
        format!("## Pieces message (format version {PIECES_FORMAT_VERSION})"),
        format!("`0x{PIECES_MAGIC:08X}`"),
        format!("`humotion::PiecesHeader/v{PIECES_FORMAT_VERSION}`, size {}", size_of::<PiecesHeader>()),
        format!(
            "`humotion::WirePiece/v{PIECES_FORMAT_VERSION}`, dynamic (slice), size {}",
            size_of::<WirePiece>()
        ),
    ] {
        assert!(doc.contains(&row), "docs/wire-protocol.md lacks `{row}`");
    }
    let root = workspace_root();
    let (pieces, message) = humotion_tests::pieces_test_vector();
    let corpus = root.join("tests/fuzz/corpus/wire_pieces/two_pieces.bin");
    if std::env::var_os("HUMOTION_BLESS").is_some() {
        std::fs::write(&corpus, &message).unwrap();
    }
    assert_eq!(std::fs::read(&corpus).unwrap(), message, "{} is the encoder's test vector", corpus.display());
    let checksum = u64::from_le_bytes(message[96..104].try_into().unwrap());
    assert!(
        doc.contains(&format!("checksum **{checksum:#018x}**")),
        "the pieces checksum is {checksum:#018x}"
    );
    let hex: String = message[..size_of::<PiecesHeader>()].iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(documented_hex(&doc, "pieces header in hex"), hex);
    assert!(doc.contains(&format!("{}-byte pieces message", message.len())));

    // The C reader: layout, checksum, and the value at 0.75 s.
    let out = c_reader("wire-c-pieces");
    let arm_state = out.with_file_name("arm_state.bin");
    let layout = ArmStateLayout::new(["j"], ["c"], 1).unwrap();
    let summary = ArmStateSummary {
        trajectory_sequence: 1,
        period: 1e-3,
        status: ArmStateStatus::Ok,
        collided: false,
        final_position_error: 0.0,
        tracking_rms: 0.0,
        min_clearance: 1.0,
    };
    let header = layout.header(&summary, 1);
    // SAFETY: ArmStateHeader is repr(C) plain data without padding.
    let bytes =
        unsafe { std::slice::from_raw_parts((&raw const header).cast::<u8>(), size_of::<ArmStateHeader>()) };
    let mut arm_message = bytes.to_vec();
    arm_message.extend(std::iter::repeat_n(0u8, 8 * layout.row_len()));
    std::fs::write(&arm_state, &arm_message).unwrap();
    let output = std::process::Command::new(&out)
        .arg(root.join("tests/fuzz/corpus/wire/five_samples.bin"))
        .arg(&arm_state)
        .arg(&corpus)
        .arg("0.75")
        .output()
        .unwrap();
    assert!(output.status.success(), "{output:?}");
    let text = String::from_utf8(output.stdout).unwrap();
    let value = |key: &str| -> usize {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{key} ")))
            .unwrap_or_else(|| panic!("{key} not printed in {text}"))
            .parse()
            .unwrap()
    };
    assert_eq!(value("PiecesHeader"), size_of::<PiecesHeader>());
    assert_eq!(value("WirePiece"), size_of::<WirePiece>());
    for (field, offset) in [
        ("piece_count", offset_of!(PiecesHeader, piece_count)),
        ("end_time_s", offset_of!(PiecesHeader, end_time_s)),
        ("sample_period_s", offset_of!(PiecesHeader, sample_period_s)),
        ("checksum", offset_of!(PiecesHeader, checksum)),
        ("send_time_ns", offset_of!(PiecesHeader, send_time_ns)),
    ] {
        assert_eq!(value(&format!("HumotionPiecesHeader.{field}")), offset, "{field}");
    }
    assert_eq!(value("HumotionWirePiece.coefficients"), offset_of!(WirePiece, coefficients));
    assert!(text.contains(&format!("pieces constants {PIECES_MAGIC} {PIECES_FORMAT_VERSION}\n")), "{text}");
    assert!(text.contains(&format!("pieces checksum ok {checksum:016x}")), "{text}");
    let at: Vec<f64> = text
        .lines()
        .find_map(|l| l.strip_prefix("at "))
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    let mut sample = humotion_sdk::Sample::default();
    pieces.view().unwrap().at(0.75, &mut sample);
    let expected: Vec<f64> =
        (0..3).flat_map(|d| [sample.position[d], sample.velocity[d], sample.acceleration[d]]).collect();
    assert_eq!(at, expected);
    // x = t − t³ at 0.75 s, from the second piece.
    assert!((at[0] - (0.75 - 0.75f64.powi(3))).abs() < 1e-15, "{at:?}");
}
