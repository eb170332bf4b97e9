//! rigmap's depth recordings (`.rdepth`): depth frames, timestamped, losslessly compressed,
//! with the sensor and its intrinsics in the header and, for synthetic takes, the ground truth
//! beside every frame.
//!
//! # Format (version 1)
//!
//! All integers little-endian.
//!
//! ```text
//! "RMDEPTH1"                      8 bytes
//! header length                   u32
//! header                          JSON: {"version": 1, "info": DepthInfo, "truth": bool}
//! records, until the end:
//!   "FRAM"                        4 bytes
//!   payload length                u32
//!   CRC-32 of the payload         u32
//!   payload:
//!     time                        u64, microseconds on the recording's clock
//!     depth length, depth         u32, zstd of the depth planes (below)
//!     labels length, labels       u32 (0: none), zstd of one byte per pixel: 0 nobody, k user k
//!     truth length, truth         u32 (0: none), JSON Truth
//! ```
//!
//! The depth planes: each pixel's difference from the one before it (row by row, wrapping,
//! zigzag-coded to 16 bits), the low bytes of all pixels, then the high bytes. Neighbouring
//! depths are close, so the high plane is nearly all zeros and zstd packs both well.
//!
//! Every record is written whole and flushed, so a recording cut off by a crash or a pulled
//! plug replays up to its last whole frame: the reader stops at the first record that is short
//! or fails its CRC, and says so once.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read as _, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::paced::Frames;
use super::{DepthError, DepthFrame, DepthInfo};
use crate::report;

const MAGIC: &[u8; 8] = b"RMDEPTH1";
const RECORD: &[u8; 4] = b"FRAM";
const VERSION: u32 = 1;
/// No record is larger than this (a 4096×4096 frame compresses far below it).
const MAX_PAYLOAD: u32 = 256 << 20;
const MAX_PIXELS: usize = 4096 * 4096;
/// zstd's fastest levels keep up with 30 Hz on a small ARM board.
const LEVEL: i32 = 1;

/// Where every joint of every person in a synthetic frame truly is.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Truth {
    pub users: Vec<TruthUser>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TruthUser {
    /// The user's label in the frame's label plane.
    pub id: u8,
    /// Per profile (`"nite"`, `"kinect-v1"`), per joint: sensor space, millimetres.
    pub joints: BTreeMap<String, BTreeMap<String, [f64; 3]>>,
}

#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Header {
    version: u32,
    info: DepthInfo,
    truth: bool,
}

/// Differences from the previous pixel, zigzag-coded, split into a low and a high plane.
fn encode(depth: &[u16], planes: &mut Vec<u8>) {
    let n = depth.len();
    planes.clear();
    planes.resize(2 * n, 0);
    let (low, high) = planes.split_at_mut(n);
    let mut prev = 0u16;
    for (i, &d) in depth.iter().enumerate() {
        let r = d.wrapping_sub(prev) as i16;
        let z = ((r << 1) ^ (r >> 15)) as u16;
        low[i] = z as u8;
        high[i] = (z >> 8) as u8;
        prev = d;
    }
}

fn decode(planes: &[u8], depth: &mut [u16]) {
    let n = depth.len();
    let (low, high) = planes.split_at(n);
    let mut prev = 0u16;
    for i in 0..n {
        let z = u16::from(low[i]) | u16::from(high[i]) << 8;
        let r = ((z >> 1) as i16) ^ -((z & 1) as i16);
        prev = prev.wrapping_add(r as u16);
        depth[i] = prev;
    }
}

/// Writes a recording, frame by frame.
pub struct Writer {
    out: BufWriter<File>,
    path: PathBuf,
    pixels: usize,
    compressor: zstd::bulk::Compressor<'static>,
    planes: Vec<u8>,
    packed: Vec<u8>,
    packed_labels: Vec<u8>,
    payload: Vec<u8>,
    frames: u64,
    bytes: u64,
}

impl Writer {
    /// Creates `path` (replacing it) for frames of `info`; `truth` says whether frames will
    /// carry ground truth.
    pub fn create(path: &Path, info: &DepthInfo, truth: bool) -> Result<Writer, DepthError> {
        let file = File::create(path).map_err(DepthError::io(path))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        let header = serde_json::to_vec(&Header {
            version: VERSION,
            info: info.clone(),
            truth,
        })
        .expect("a header serialises");
        let io = DepthError::io;
        out.write_all(MAGIC).map_err(io(path))?;
        out.write_all(&(header.len() as u32).to_le_bytes())
            .map_err(io(path))?;
        out.write_all(&header).map_err(io(path))?;
        out.flush().map_err(io(path))?;
        let pixels = usize::from(info.width) * usize::from(info.height);
        let compressor = zstd::bulk::Compressor::new(LEVEL).map_err(io(path))?;
        let bound = zstd::zstd_safe::compress_bound(2 * pixels);
        Ok(Writer {
            out,
            path: path.to_path_buf(),
            pixels,
            compressor,
            planes: Vec::with_capacity(2 * pixels),
            packed: Vec::with_capacity(bound),
            packed_labels: Vec::with_capacity(zstd::zstd_safe::compress_bound(pixels)),
            payload: Vec::with_capacity(bound + 64),
            frames: 0,
            bytes: (MAGIC.len() + 4 + header.len()) as u64,
        })
    }

    /// Appends one frame, with the label plane and truth of a synthetic take, and flushes it
    /// to the file.
    pub fn write(
        &mut self,
        frame: &DepthFrame,
        labels: Option<&[u8]>,
        truth: Option<&Truth>,
    ) -> Result<(), DepthError> {
        if frame.depth_mm.len() != self.pixels {
            return Err(DepthError::format(
                &self.path,
                format!(
                    "frame {} is {}×{}, but the recording holds {} pixels a frame",
                    frame.seq, frame.width, frame.height, self.pixels
                ),
            ));
        }
        let io = DepthError::io;
        encode(&frame.depth_mm, &mut self.planes);
        self.packed.clear();
        self.compressor
            .compress_to_buffer(&self.planes[..], &mut self.packed)
            .map_err(io(&self.path))?;
        self.packed_labels.clear();
        if let Some(l) = labels {
            self.compressor
                .compress_to_buffer(l, &mut self.packed_labels)
                .map_err(io(&self.path))?;
        }
        let p = &mut self.payload;
        p.clear();
        let time_us = (frame.time_s.max(0.0) * 1e6).round() as u64;
        p.extend_from_slice(&time_us.to_le_bytes());
        p.extend_from_slice(&(self.packed.len() as u32).to_le_bytes());
        p.extend_from_slice(&self.packed);
        p.extend_from_slice(&(self.packed_labels.len() as u32).to_le_bytes());
        p.extend_from_slice(&self.packed_labels);
        match truth {
            Some(t) => {
                let json = serde_json::to_vec(t).expect("truth serialises");
                p.extend_from_slice(&(json.len() as u32).to_le_bytes());
                p.extend_from_slice(&json);
            }
            None => p.extend_from_slice(&0u32.to_le_bytes()),
        }
        let crc = crc32fast::hash(p);
        self.out.write_all(RECORD).map_err(io(&self.path))?;
        self.out
            .write_all(&(p.len() as u32).to_le_bytes())
            .map_err(io(&self.path))?;
        self.out
            .write_all(&crc.to_le_bytes())
            .map_err(io(&self.path))?;
        self.out.write_all(p).map_err(io(&self.path))?;
        self.out.flush().map_err(io(&self.path))?;
        self.frames += 1;
        self.bytes += 12 + p.len() as u64;
        Ok(())
    }

    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Bytes written so far.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// Flushes and syncs the file; the bytes written.
    pub fn finish(mut self) -> Result<u64, DepthError> {
        self.out.flush().map_err(DepthError::io(&self.path))?;
        self.out
            .get_ref()
            .sync_all()
            .map_err(DepthError::io(&self.path))?;
        Ok(self.bytes)
    }
}

/// Reads a recording, frame by frame.
pub struct Reader {
    input: BufReader<File>,
    path: PathBuf,
    info: DepthInfo,
    has_truth: bool,
    first_record: u64,
    decompressor: zstd::bulk::Decompressor<'static>,
    payload: Vec<u8>,
    planes: Vec<u8>,
    labels: Vec<u8>,
    truth: Option<Truth>,
    frames_read: u64,
    /// This pass reached a cut-off record.
    truncated: bool,
    /// The cut has been reported (once, however often the recording loops).
    reported: bool,
}

impl Reader {
    pub fn open(path: &Path) -> Result<Reader, DepthError> {
        let file = File::open(path).map_err(DepthError::io(path))?;
        let mut input = BufReader::with_capacity(1 << 20, file);
        let mut magic = [0u8; 8];
        let bad = |why: &str| DepthError::format(path, why);
        input
            .read_exact(&mut magic)
            .map_err(|_| bad("too short for a rigmap depth recording"))?;
        if &magic != MAGIC {
            return Err(bad(
                "not a rigmap depth recording (no RMDEPTH1 at its start)",
            ));
        }
        let mut len = [0u8; 4];
        input
            .read_exact(&mut len)
            .map_err(|_| bad("the header is cut off"))?;
        let len = u32::from_le_bytes(len);
        if len > 1 << 20 {
            return Err(bad(&format!("a header of {len} bytes")));
        }
        let mut header = vec![0u8; len as usize];
        input
            .read_exact(&mut header)
            .map_err(|_| bad("the header is cut off"))?;
        let header: Header = serde_json::from_slice(&header)
            .map_err(|e| DepthError::format(path, format!("header: {e}")))?;
        if header.version != VERSION {
            return Err(bad(&format!(
                "version {} (this rigmap reads version {VERSION})",
                header.version
            )));
        }
        let pixels = usize::from(header.info.width) * usize::from(header.info.height);
        if pixels == 0 || pixels > MAX_PIXELS {
            return Err(bad(&format!(
                "frames of {}×{} pixels",
                header.info.width, header.info.height
            )));
        }
        let decompressor = zstd::bulk::Decompressor::new().map_err(DepthError::io(path))?;
        Ok(Reader {
            input,
            path: path.to_path_buf(),
            info: header.info,
            has_truth: header.truth,
            first_record: (MAGIC.len() + 4) as u64 + u64::from(len),
            decompressor,
            payload: Vec::new(),
            planes: vec![0; 2 * pixels],
            labels: Vec::with_capacity(pixels),
            truth: None,
            frames_read: 0,
            truncated: false,
            reported: false,
        })
    }

    /// Whether frames carry ground truth (a synthetic take).
    pub fn has_truth(&self) -> bool {
        self.has_truth
    }

    /// The label plane of the last frame read (empty when it had none).
    pub fn labels(&self) -> &[u8] {
        &self.labels
    }

    /// The ground truth of the last frame read.
    pub fn truth(&self) -> Option<&Truth> {
        self.truth.as_ref()
    }

    /// Whether the recording ended in a cut-off record.
    pub fn truncated(&self) -> bool {
        self.truncated
    }

    fn cut_off(&mut self, why: &str) -> Result<bool, DepthError> {
        self.truncated = true;
        if !self.reported {
            self.reported = true;
            report::warn(format_args!(
                "{}: ends after frame {} ({why}): the recording was cut off",
                self.path.display(),
                self.frames_read
            ));
        }
        Ok(false)
    }

    /// Reads `n` bytes into the payload buffer; `false` when the file ends first.
    fn read_payload(&mut self, n: usize) -> Result<bool, DepthError> {
        self.payload.resize(n, 0);
        match self.input.read_exact(&mut self.payload) {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => Ok(false),
            Err(e) => Err(DepthError::io(&self.path)(e)),
        }
    }
}

/// A little-endian u32 at `at`, if the slice holds it.
fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// A length-prefixed section at `at`: the bytes and where the next begins.
fn section(b: &[u8], at: usize) -> Option<(&[u8], usize)> {
    let n = u32_at(b, at)? as usize;
    let body = b.get(at + 4..at + 4 + n)?;
    Some((body, at + 4 + n))
}

impl Frames for Reader {
    fn info(&self) -> &DepthInfo {
        &self.info
    }

    fn next_frame(&mut self, frame: &mut DepthFrame) -> Result<bool, DepthError> {
        if self.truncated {
            return Ok(false);
        }
        let mut head = [0u8; 12];
        let mut got = 0;
        while got < head.len() {
            match self.input.read(&mut head[got..]) {
                Ok(0) => break,
                Ok(k) => got += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(DepthError::io(&self.path)(e)),
            }
        }
        if got == 0 {
            return Ok(false);
        }
        if got < head.len() {
            return self.cut_off("a record header is short");
        }
        if &head[..4] != RECORD {
            return self.cut_off("a record does not start with FRAM");
        }
        let len = u32::from_le_bytes(head[4..8].try_into().expect("4 bytes"));
        let crc = u32::from_le_bytes(head[8..12].try_into().expect("4 bytes"));
        if len > MAX_PAYLOAD {
            return self.cut_off("a record's length is impossible");
        }
        if !self.read_payload(len as usize)? {
            return self.cut_off("the last record is short");
        }
        if crc32fast::hash(&self.payload) != crc {
            return self.cut_off("a record fails its CRC");
        }
        let bad = |why: &str| {
            DepthError::format(&self.path, format!("frame {}: {why}", self.frames_read))
        };
        let p = &self.payload;
        let time_us = u64::from_le_bytes(
            p.get(..8)
                .ok_or_else(|| bad("no time"))?
                .try_into()
                .expect("8 bytes"),
        );
        let (depth, at) = section(p, 8).ok_or_else(|| bad("the depth is cut off"))?;
        let (labels, at) = section(p, at).ok_or_else(|| bad("the labels are cut off"))?;
        let (truth, _) = section(p, at).ok_or_else(|| bad("the truth is cut off"))?;
        frame.resize(self.info.width, self.info.height);
        let n = frame.depth_mm.len();
        self.planes.resize(2 * n, 0);
        let unpacked = self
            .decompressor
            .decompress_to_buffer(depth, &mut self.planes[..])
            .map_err(|e| bad(&format!("depth: {e}")))?;
        if unpacked != 2 * n {
            return Err(bad(&format!(
                "{unpacked} bytes of depth, expected {}",
                2 * n
            )));
        }
        decode(&self.planes, &mut frame.depth_mm);
        self.labels.clear();
        if !labels.is_empty() {
            self.labels.resize(n, 0);
            let k = self
                .decompressor
                .decompress_to_buffer(labels, &mut self.labels[..])
                .map_err(|e| bad(&format!("labels: {e}")))?;
            if k != n {
                return Err(bad(&format!("{k} labels, expected {n}")));
            }
        }
        self.truth = if truth.is_empty() {
            None
        } else {
            Some(serde_json::from_slice(truth).map_err(|e| bad(&format!("truth: {e}")))?)
        };
        frame.time_s = time_us as f64 * 1e-6;
        frame.seq = self.frames_read;
        self.frames_read += 1;
        Ok(true)
    }

    fn rewind(&mut self) -> Result<(), DepthError> {
        self.input
            .seek(SeekFrom::Start(self.first_record))
            .map_err(DepthError::io(&self.path))?;
        self.frames_read = 0;
        // A cut-off recording loops over its whole frames.
        self.truncated = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::depth::Intrinsics;

    fn info() -> DepthInfo {
        DepthInfo {
            sensor: "test".into(),
            width: 64,
            height: 48,
            intrinsics: Intrinsics::kinect_v1(64, 48),
            mirrored: false,
            rate_hz: 30.0,
        }
    }

    fn frame(k: u64) -> DepthFrame {
        let mut f = DepthFrame::new(64, 48);
        for (i, d) in f.depth_mm.iter_mut().enumerate() {
            // A slope, a hole, and the largest and smallest values, to exercise wrapping.
            *d = match i % 97 {
                0 => 0,
                1 => u16::MAX,
                _ => 800 + (i as u16 % 64) * 7 + k as u16,
            };
        }
        f.time_s = k as f64 / 30.0;
        f.seq = k;
        f
    }

    #[test]
    fn the_planes_code_every_value_back() {
        let depth: Vec<u16> = vec![0, 65535, 1, 65534, 3000, 2999, 0, 0, 32768, 32767];
        let mut planes = Vec::new();
        encode(&depth, &mut planes);
        let mut back = vec![7u16; depth.len()];
        decode(&planes, &mut back);
        assert_eq!(back, depth);
    }

    #[test]
    fn frames_labels_and_truth_come_back_exactly() {
        let tmp = tempdir();
        let dir = tmp.path();
        let path = dir.join("take.rdepth");
        let mut w = Writer::create(&path, &info(), true).unwrap();
        let labels: Vec<u8> = (0..64 * 48).map(|i| u8::from(i % 5 == 0)).collect();
        let mut truth = Truth::default();
        truth.users.push(TruthUser {
            id: 1,
            joints: BTreeMap::from([(
                "nite".to_string(),
                BTreeMap::from([("head".to_string(), [1.0, 2.0, 3000.0])]),
            )]),
        });
        for k in 0..3 {
            w.write(&frame(k), Some(&labels), Some(&truth)).unwrap();
        }
        assert_eq!(w.frames(), 3);
        let bytes = w.finish().unwrap();
        assert_eq!(bytes, std::fs::metadata(&path).unwrap().len());
        let mut r = Reader::open(&path).unwrap();
        assert_eq!(r.info(), &info());
        assert!(r.has_truth());
        let mut f = DepthFrame::new(1, 1);
        for k in 0..3 {
            assert!(r.next_frame(&mut f).unwrap());
            let want = frame(k);
            assert_eq!(f.depth_mm, want.depth_mm);
            assert!((f.time_s - want.time_s).abs() < 1e-6);
            assert_eq!(r.labels(), &labels[..]);
            assert_eq!(r.truth(), Some(&truth));
        }
        assert!(!r.next_frame(&mut f).unwrap());
        assert!(!r.truncated());
        r.rewind().unwrap();
        assert!(r.next_frame(&mut f).unwrap());
        assert_eq!(f.seq, 0);
    }

    #[test]
    fn a_cut_off_recording_plays_to_its_last_whole_frame() {
        let tmp = tempdir();
        let dir = tmp.path();
        let path = dir.join("cut.rdepth");
        let mut w = Writer::create(&path, &info(), false).unwrap();
        for k in 0..4 {
            w.write(&frame(k), None, None).unwrap();
        }
        let full = w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let mut whole = 0;
        for cut in [full as usize - 1, full as usize - 200, full as usize / 2] {
            std::fs::write(&path, &bytes[..cut]).unwrap();
            let mut r = Reader::open(&path).unwrap();
            let mut f = DepthFrame::new(1, 1);
            let mut n = 0;
            while r.next_frame(&mut f).unwrap() {
                assert_eq!(f.depth_mm, frame(n).depth_mm);
                n += 1;
            }
            assert!(r.truncated(), "cut at {cut}");
            assert!(n < 4);
            whole = whole.max(n);
        }
        assert_eq!(whole, 3, "one byte short loses only the last frame");
        // A flipped bit inside a record ends the replay there, too.
        let mut flipped = bytes.clone();
        let last = flipped.len() - 10;
        flipped[last] ^= 0x10;
        std::fs::write(&path, &flipped).unwrap();
        let mut r = Reader::open(&path).unwrap();
        let mut f = DepthFrame::new(1, 1);
        let mut n = 0;
        while r.next_frame(&mut f).unwrap() {
            n += 1;
        }
        assert_eq!(n, 3);
    }

    #[test]
    fn what_is_not_a_recording_is_named() {
        let tmp = tempdir();
        let dir = tmp.path();
        let path = dir.join("x.rdepth");
        std::fs::write(&path, b"P5 640 480 65535\n").unwrap();
        let e = Reader::open(&path).err().unwrap().to_string();
        assert!(e.contains("x.rdepth: not a rigmap depth recording"), "{e}");
        std::fs::write(&path, b"RMDEPTH1\x05\x00\x00\x00{\"a\":").unwrap();
        let e = Reader::open(&path).err().unwrap().to_string();
        assert!(e.contains("header"), "{e}");
    }

    fn tempdir() -> tempfile::TempDir {
        tempfile::Builder::new()
            .prefix("rigmap-rdepth-")
            .tempdir()
            .unwrap()
    }
}
