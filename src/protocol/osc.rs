//! Decoding OSC datagrams from the network, bounded before anything recurses.
//!
//! rosc decodes a bundle by recursing into its elements, so a single datagram of a few
//! thousand nested `#bundle`s (46 KB fits easily in one UDP packet) overflows the stack of
//! whichever thread decodes it. Every OSC listener in rigmap (the OSC source, the control
//! socket) therefore decodes through [`decode`], which first walks the bundle structure
//! iteratively, with no recursion and no allocation, and refuses a datagram that nests deeper
//! than [`MAX_DEPTH`] bundles or holds more than [`MAX_ELEMENTS`] elements, or whose element
//! sizes do not add up. Only a datagram that passes goes to rosc, whose recursion is then
//! bounded by [`MAX_DEPTH`].
//!
//! # Format (OSC 1.0)
//!
//! A packet is a message (its first byte `/`) or a bundle: the 8 bytes `#bundle\0`, an 8-byte
//! time tag, then elements, each a big-endian `i32` size (a multiple of 4) followed by that
//! many bytes holding a message or a bundle.

use rosc::OscPacket;

/// Bundles nested deeper than this are refused. Trackers send one bundle per frame, with at
/// most one level of nesting (a bundle of per-user bundles).
pub const MAX_DEPTH: usize = 8;

/// Elements (messages and bundles, at every level) in one datagram. OSCeleton sends 15 joint
/// messages per user; a datagram of 1,024 is already a flood.
pub const MAX_ELEMENTS: usize = 1024;

const BUNDLE_TAG: &[u8; 8] = b"#bundle\0";
const BUNDLE_HEADER: usize = 16;

/// Why a datagram was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    #[error("bundles nested deeper than {MAX_DEPTH}")]
    TooDeep,
    #[error("more than {MAX_ELEMENTS} elements")]
    TooManyElements,
    #[error("malformed OSC: {0}")]
    Malformed(&'static str),
    #[error("malformed OSC: {0}")]
    Decode(String),
}

/// Checks the structure of `bytes` without recursing, then decodes it.
pub fn decode(bytes: &[u8]) -> Result<OscPacket, WireError> {
    check_structure(bytes)?;
    match rosc::decoder::decode_udp(bytes) {
        Ok((_, packet)) => Ok(packet),
        Err(e) => Err(WireError::Decode(format!("{e:?}"))),
    }
}

/// Walks the nesting of bundles in `bytes` with an explicit stack of bundle ends.
pub fn check_structure(bytes: &[u8]) -> Result<(), WireError> {
    if !bytes.starts_with(BUNDLE_TAG) {
        return match bytes.first() {
            Some(b'/') => Ok(()),
            Some(_) => Err(WireError::Malformed("neither a message nor a bundle")),
            None => Err(WireError::Malformed("empty datagram")),
        };
    }
    if bytes.len() < BUNDLE_HEADER {
        return Err(WireError::Malformed("bundle shorter than its header"));
    }
    // ends[..depth]: where each open bundle's elements end, outermost first.
    let mut ends = [0usize; MAX_DEPTH];
    ends[0] = bytes.len();
    let mut depth = 1;
    let mut pos = BUNDLE_HEADER;
    let mut elements = 0;
    loop {
        while depth > 0 && pos == ends[depth - 1] {
            depth -= 1;
        }
        if depth == 0 {
            return Ok(());
        }
        let end = ends[depth - 1];
        if end - pos < 4 {
            return Err(WireError::Malformed("bundle element without its size"));
        }
        let size = i32::from_be_bytes([bytes[pos], bytes[pos + 1], bytes[pos + 2], bytes[pos + 3]]);
        let start = pos + 4;
        let size = usize::try_from(size)
            .ok()
            .filter(|&s| s > 0 && s % 4 == 0 && s <= end - start)
            .ok_or(WireError::Malformed("bundle element size out of range"))?;
        elements += 1;
        if elements > MAX_ELEMENTS {
            return Err(WireError::TooManyElements);
        }
        let element = &bytes[start..start + size];
        pos = start + size;
        if element.starts_with(BUNDLE_TAG) {
            if depth == MAX_DEPTH {
                return Err(WireError::TooDeep);
            }
            if size < BUNDLE_HEADER {
                return Err(WireError::Malformed("bundle shorter than its header"));
            }
            // The nested bundle's elements run to its own end; the parent resumes there.
            ends[depth] = pos;
            depth += 1;
            pos = start + BUNDLE_HEADER;
        } else if element[0] != b'/' {
            return Err(WireError::Malformed(
                "element neither a message nor a bundle",
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rosc::{OscBundle, OscMessage, OscTime, OscType};

    fn msg() -> OscPacket {
        OscPacket::Message(OscMessage {
            addr: "/joint".into(),
            args: vec![OscType::Int(1)],
        })
    }

    fn nest(levels: usize) -> OscPacket {
        let mut p = msg();
        for _ in 0..levels {
            p = OscPacket::Bundle(OscBundle {
                timetag: OscTime {
                    seconds: 0,
                    fractional: 1,
                },
                content: vec![p, msg()],
            });
        }
        p
    }

    /// Nested `#bundle`s written by hand, as an attacker would: no encoder recursion either.
    fn hostile(levels: usize) -> Vec<u8> {
        let mut out = Vec::with_capacity(levels * 20);
        for level in 0..levels {
            out.extend_from_slice(BUNDLE_TAG);
            out.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0, 1]);
            if level + 1 < levels {
                let rest = (levels - level - 1) * 20 - 4;
                out.extend_from_slice(&(rest as i32).to_be_bytes());
            }
        }
        out
    }

    #[test]
    fn well_formed_packets_decode_as_rosc_decodes_them() {
        for levels in 0..MAX_DEPTH {
            let p = nest(levels);
            let bytes = rosc::encoder::encode(&p).unwrap();
            assert_eq!(decode(&bytes).unwrap(), p, "{levels} levels");
        }
    }

    #[test]
    fn deep_nesting_is_refused_before_rosc_recurses() {
        let bytes = rosc::encoder::encode(&nest(MAX_DEPTH + 1)).unwrap();
        assert_eq!(decode(&bytes), Err(WireError::TooDeep));
        // 2,300 levels in 46 KB: the datagram that overflowed the receiving thread's stack.
        let bytes = hostile(2300);
        assert!(bytes.len() < 65_507);
        assert_eq!(decode(&bytes), Err(WireError::TooDeep));
        // Run on a thread with a small stack, as a listener thread might have.
        let ok = std::thread::Builder::new()
            .stack_size(64 * 1024)
            .spawn(move || decode(&hostile(3000)).is_err())
            .unwrap()
            .join()
            .unwrap();
        assert!(ok);
    }

    #[test]
    fn floods_of_elements_are_refused() {
        let flood = OscPacket::Bundle(OscBundle {
            timetag: OscTime {
                seconds: 0,
                fractional: 1,
            },
            content: vec![msg(); MAX_ELEMENTS + 1],
        });
        let bytes = rosc::encoder::encode(&flood).unwrap();
        assert_eq!(decode(&bytes), Err(WireError::TooManyElements));
    }

    #[test]
    fn sizes_that_do_not_add_up_are_malformed() {
        let good = rosc::encoder::encode(&nest(2)).unwrap();
        for cut in 0..good.len() {
            // A cut at an element boundary leaves a shorter, valid bundle; any other is refused.
            if let Ok(p) = decode(&good[..cut]) {
                assert_eq!(
                    rosc::encoder::encode(&p).unwrap(),
                    &good[..cut],
                    "cut at {cut}"
                );
            }
        }
        assert!(decode(&good[..good.len() - 4]).is_err());
        let mut bad = good.clone();
        bad[16..20].copy_from_slice(&(-4i32).to_be_bytes());
        assert!(matches!(decode(&bad), Err(WireError::Malformed(_))));
        let mut bad = good.clone();
        bad[16..20].copy_from_slice(&i32::MAX.to_be_bytes());
        assert!(matches!(decode(&bad), Err(WireError::Malformed(_))));
        assert!(decode(b"").is_err());
        assert!(decode(b"xyz\0").is_err());
    }
}
