//! The second message type: a trajectory as its exact cubic pieces
//! ([`humotion_sdk::Piece`]), for consumers that sample at their own rate. Layout and
//! checks in `docs/wire-protocol.md` ("Pieces message").

use humotion_sdk::{Piece, PieceBuffer, Pieces, PlanError};
use iceoryx2::prelude::ZeroCopySend;

use crate::wire::{Problem, WireHeader, checksum_of, message_bytes, planner_name, read_message};
use crate::{Loan, Prepared, Publisher, Received, Subscriber, TrajectoryInfo, TransportError};

/// `magic` of a pieces message: the bytes `H`, `M`, `T`, `P` in memory.
pub const PIECES_MAGIC: u32 = u32::from_le_bytes(*b"HMTP");

/// The pieces format this build writes and reads (also in the iceoryx2 type names).
pub const PIECES_FORMAT_VERSION: u32 = 1;

/// The header of every pieces message.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("humotion::PiecesHeader/v1")]
pub struct PiecesHeader {
    /// [`PIECES_MAGIC`].
    pub magic: u32,
    /// [`PIECES_FORMAT_VERSION`].
    pub format_version: u32,
    /// Random per publisher; a different value means the publisher restarted.
    pub publisher_id: u64,
    /// 1, 2, … per publisher.
    pub sequence: u64,
    /// Planner name, UTF-8, NUL-padded.
    pub planner: [u8; 32],
    /// 3 or 6.
    pub dof_count: u32,
    /// Bit i set: DoF i (x, y, z, roll, pitch, yaw) is planned.
    pub dof_mask: u32,
    /// Number of pieces (= the slice length, at least 1).
    pub piece_count: u64,
    /// Where the last piece ends (s): the trajectory is defined from the first piece's
    /// start to here.
    pub end_time_s: f64,
    /// The sample period the request asked for (s): a consumer's default rate, and the
    /// times `humotion listen --out` writes.
    pub sample_period_s: f64,
    /// [`crate::TrajectoryStatus`] as u32.
    pub status: u32,
    /// 0.
    pub reserved: u32,
    /// [`pieces_checksum`] with this field and `send_time_ns` 0.
    pub checksum: u64,
    /// Wall-clock time at send (ns since the Unix epoch, CLOCK_REALTIME). Set after the
    /// checksum.
    pub send_time_ns: u64,
}

impl PiecesHeader {
    /// The planner name.
    pub fn planner(&self) -> &str {
        let end = self.planner.iter().position(|&b| b == 0).unwrap_or(self.planner.len());
        std::str::from_utf8(&self.planner[..end]).unwrap_or("<not UTF-8>")
    }
}

/// One piece on the wire: the SDK's [`Piece`] layout, as shared-memory payload.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("humotion::WirePiece/v1")]
pub struct WirePiece {
    /// Start time (s).
    pub start: f64,
    /// `coefficients[j][d]`: the coefficient of `s^j` of DoF d, `s = t − start`.
    pub coefficients: [[f64; 6]; 4],
}

const _: () = {
    assert!(size_of::<WirePiece>() == size_of::<Piece>() && size_of::<WirePiece>() == 200);
    assert!(align_of::<WirePiece>() == align_of::<Piece>());
    assert!(std::mem::offset_of!(WirePiece, start) == std::mem::offset_of!(Piece, start));
    assert!(std::mem::offset_of!(WirePiece, coefficients) == std::mem::offset_of!(Piece, coefficients));
    assert!(size_of::<PiecesHeader>() == 112);
    assert!(std::mem::offset_of!(PiecesHeader, checksum) == 96);
};

fn as_sdk_pieces(pieces: &[WirePiece]) -> &[Piece] {
    // SAFETY: both are repr(C) with the same fields, sizes, alignments and offsets (checked at
    // compile time above), and every bit pattern is a valid f64.
    unsafe { std::slice::from_raw_parts(pieces.as_ptr().cast::<Piece>(), pieces.len()) }
}

fn as_sdk_pieces_mut(pieces: &mut [WirePiece]) -> &mut [Piece] {
    // SAFETY: as in `as_sdk_pieces`; the borrow is exclusive.
    unsafe { std::slice::from_raw_parts_mut(pieces.as_mut_ptr().cast::<Piece>(), pieces.len()) }
}

/// The integrity check of a pieces message: the trajectory message's (see the crate
/// documentation) over the header's 14 words and 25 words per piece.
pub fn pieces_checksum(header: &PiecesHeader, pieces: &[WirePiece]) -> u64 {
    let mut header = *header;
    header.checksum = 0;
    header.send_time_ns = 0;
    // SAFETY: repr(C) plain data without padding (112 = 14 words, 200 = 25 words).
    unsafe { checksum_of(&header, pieces) }
}

impl WireHeader for PiecesHeader {
    type Item = WirePiece;
    const KIND: &'static str = "pieces";
    const ITEMS: &'static str = "pieces";
    const FORMAT_VERSION: u32 = PIECES_FORMAT_VERSION;

    fn publisher_id(&self) -> u64 {
        self.publisher_id
    }

    fn sequence(&self) -> u64 {
        self.sequence
    }

    fn set_send_time(&mut self, ns: u64) {
        self.send_time_ns = ns;
    }

    fn validate(&self, pieces: &[WirePiece], verify: bool) -> Result<(), Problem> {
        if self.magic != PIECES_MAGIC {
            return Err(Problem::Corrupt(format!(
                "magic {:#010x}, expected {PIECES_MAGIC:#010x}",
                self.magic
            )));
        }
        if self.format_version != PIECES_FORMAT_VERSION {
            return Err(Problem::Version(self.format_version));
        }
        if self.piece_count != pieces.len() as u64 || pieces.is_empty() {
            return Err(Problem::Corrupt(format!(
                "header says {} pieces, the message holds {} (at least 1)",
                self.piece_count,
                pieces.len()
            )));
        }
        if self.dof_count != 3 && self.dof_count != 6 {
            return Err(Problem::Corrupt(format!("dof_count {}", self.dof_count)));
        }
        if !verify {
            return Ok(());
        }
        let computed = pieces_checksum(self, pieces);
        if computed != self.checksum {
            return Err(Problem::Corrupt(format!(
                "checksum {:#018x}, computed {computed:#018x}",
                self.checksum
            )));
        }
        // Whatever the checksum says, what goes on is a trajectory that can be evaluated.
        Pieces::new(self.dof_count as usize, as_sdk_pieces(pieces), self.end_time_s)
            .map(|_| ())
            .map_err(|e| Problem::Corrupt(e.0))
    }
}

fn pieces_header(
    publisher_id: u64,
    sequence: u64,
    info: &TrajectoryInfo<'_>,
    pieces: &[WirePiece],
    end_time_s: f64,
) -> PiecesHeader {
    let mut header = PiecesHeader {
        magic: PIECES_MAGIC,
        format_version: PIECES_FORMAT_VERSION,
        publisher_id,
        sequence,
        planner: planner_name(info.planner),
        dof_count: info.dof_count as u32,
        dof_mask: (1u32 << info.dof_count.min(31)) - 1,
        piece_count: pieces.len() as u64,
        end_time_s,
        sample_period_s: info.sample_period,
        status: info.status as u32,
        reserved: 0,
        checksum: 0,
        send_time_ns: 0,
    };
    header.checksum = pieces_checksum(&header, pieces);
    header
}

/// Publishes trajectories as cubic pieces.
pub type PiecesPublisher = Publisher<PiecesHeader>;
/// A loan of shared memory for a trajectory's pieces.
pub type PiecesLoan<'a> = Loan<'a, PiecesHeader>;
/// A trajectory's pieces, sealed and ready to send.
pub type PreparedPieces<'a> = Prepared<'a, PiecesHeader>;
/// A received trajectory of cubic pieces.
pub type ReceivedPieces = Received<PiecesHeader>;
/// Receives trajectories of cubic pieces.
pub type PiecesSubscriber = Subscriber<PiecesHeader>;

impl PiecesPublisher {
    /// Publishes one trajectory's pieces (written once, straight into shared memory) and
    /// wakes every subscriber. Returns its sequence number.
    pub fn publish(&mut self, info: &TrajectoryInfo<'_>, pieces: &Pieces<'_>) -> Result<u64, TransportError> {
        let service = self.endpoint.name.clone();
        let mut loan = self.loan();
        if let Err(e) =
            loan.allocate(pieces.pieces().len()).map(|slots| slots.copy_from_slice(pieces.pieces()))
        {
            return Err(loan
                .take_error()
                .unwrap_or(TransportError::Invalid { service, message: e.to_string() }));
        }
        loan.seal(info, pieces.span().1)?.send()
    }
}

impl<'a> PiecesLoan<'a> {
    /// The pieces written so far (empty before the planner allocated).
    pub fn pieces(&self) -> &[Piece] {
        as_sdk_pieces(self.items())
    }

    /// Seals the written pieces, a trajectory ending at `end_time_s`, for sending: they
    /// are checked as a subscriber checks them ([`Pieces::new`]).
    pub fn seal(
        self,
        info: &TrajectoryInfo<'_>,
        end_time_s: f64,
    ) -> Result<PreparedPieces<'a>, TransportError> {
        self.seal_with(info, |id, sequence, pieces| {
            Pieces::new(info.dof_count, as_sdk_pieces(pieces), end_time_s).map_err(|e| e.0)?;
            Ok(pieces_header(id, sequence, info, pieces, end_time_s))
        })
    }
}

impl PieceBuffer for PiecesLoan<'_> {
    fn allocate(&mut self, count: usize) -> Result<&mut [Piece], PlanError> {
        self.allocate_items(count).map(as_sdk_pieces_mut)
    }
}

impl ReceivedPieces {
    /// The pieces, in place in shared memory.
    pub fn wire_pieces(&self) -> &[WirePiece] {
        self.sample.payload()
    }

    /// The trajectory, evaluated in place ([`Pieces::at`], [`Pieces::sample_into`]). The
    /// pieces were checked on receipt unless the subscriber turned verification off; the
    /// header checks, which always run, leave at least one piece of 3 or 6 DoFs, so this is
    /// `None` only for a message that did not come through a subscriber's checks.
    pub fn pieces(&self) -> Option<Pieces<'_>> {
        let header = self.header();
        Pieces::trusted(header.dof_count as usize, as_sdk_pieces(self.sample.payload()), header.end_time_s)
    }
}

/// Encodes a pieces message as raw bytes (the header, then the pieces), as a capture or a
/// test vector holds it; [`decode_pieces`] reads it back. The send time is left 0.
pub fn encode_pieces(
    publisher_id: u64,
    sequence: u64,
    info: &TrajectoryInfo<'_>,
    pieces: &Pieces<'_>,
) -> Vec<u8> {
    let wire: Vec<WirePiece> =
        pieces.pieces().iter().map(|p| WirePiece { start: p.start, coefficients: p.coefficients }).collect();
    let header = pieces_header(publisher_id, sequence, info, &wire, pieces.span().1);
    message_bytes(&header, &wire)
}

/// Decodes a pieces message from raw bytes, checked as a subscriber checks it. Any bytes
/// give a result or an error, never a panic.
pub fn decode_pieces(header: &[u8], payload: &[u8]) -> Result<(PiecesHeader, Vec<Piece>), String> {
    let (header, pieces) = read_message::<PiecesHeader>(header, payload, "pieces")?;
    Ok((header, as_sdk_pieces(&pieces).to_vec()))
}
