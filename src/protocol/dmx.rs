//! DMX512 over Ethernet, byte for byte: Art-Net's ArtDmx packet (Art-Net 4, Artistic Licence)
//! and sACN's data packet (ANSI E1.31-2018: root, framing and DMP layers).
//!
//! Both carry one universe of up to 512 slots. Art-Net addresses a universe by its 15-bit
//! Port-Address (net 0–127, sub-net 0–15, universe 0–15: `net << 8 | subnet << 4 | universe`),
//! sACN by a universe number 1–63999.

/// Art-Net's UDP port.
pub const ARTNET_PORT: u16 = 6454;
/// sACN's UDP port.
pub const SACN_PORT: u16 = 5568;
/// The highest Art-Net Port-Address.
pub const ARTNET_MAX_UNIVERSE: u16 = 0x7FFF;
/// sACN's universes.
pub const SACN_UNIVERSES: std::ops::RangeInclusive<u16> = 1..=63999;
/// Slots in a universe.
pub const SLOTS: usize = 512;
/// An sACN data packet with a full universe, bytes.
pub const SACN_PACKET_BYTES: usize = 126 + SLOTS;
/// An ArtDmx packet with a full universe, bytes.
pub const ARTDMX_PACKET_BYTES: usize = 18 + SLOTS;

/// sACN's option bit: the source stops sending this universe (E1.31 6.2.6).
pub const STREAM_TERMINATED: u8 = 0x40;

/// An ArtDmx packet (OpCode 0x5000) into `out`: "Art-Net\0", the OpCode (little-endian), the
/// protocol version 14 (big-endian), the sequence (1–255; 0 disables reordering at the
/// receiver), the physical port, SubUni and Net (the Port-Address, low byte first), the length
/// (big-endian, even, 2–512), then the slots. `data` longer than 512 slots is cut, an odd length
/// padded with a zero.
pub fn artdmx(out: &mut Vec<u8>, sequence: u8, port_address: u16, data: &[u8]) {
    let data = &data[..data.len().min(SLOTS)];
    let len = (data.len() + data.len() % 2).max(2);
    out.clear();
    out.extend_from_slice(b"Art-Net\0");
    out.extend_from_slice(&0x5000u16.to_le_bytes());
    out.extend_from_slice(&14u16.to_be_bytes());
    out.push(sequence);
    out.push(0);
    out.push((port_address & 0xFF) as u8);
    out.push(((port_address >> 8) & 0x7F) as u8);
    out.extend_from_slice(&(len as u16).to_be_bytes());
    out.extend_from_slice(data);
    out.resize(18 + len, 0);
}

/// What identifies an sACN source on the wire.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SacnSource {
    /// The component identifier, a UUID that stays the same for the same source.
    pub cid: [u8; 16],
    /// Up to 63 bytes of UTF-8 (longer names are cut at a character boundary).
    pub name: String,
    /// 0–200; receivers take the highest priority source (100 by default).
    pub priority: u8,
}

/// Sets a 12-bit PDU length with the flags 0x7 (E1.31 5.4, 6.2, 7.2).
fn flags_and_length(out: &mut [u8], at: usize) {
    let len = (out.len() - at) as u16;
    out[at..at + 2].copy_from_slice(&(0x7000 | (len & 0x0FFF)).to_be_bytes());
}

/// An E1.31 data packet into `out`. Root layer: preamble size 0x0010, post-amble size 0,
/// "ASC-E1.17\0\0\0", flags and length, vector VECTOR_ROOT_E131_DATA (4), the CID. Framing
/// layer: flags and length, vector VECTOR_E131_DATA_PACKET (2), the source name (64 bytes,
/// zero-padded), priority, synchronization address (0: none), sequence, options, universe. DMP
/// layer: flags and length, vector VECTOR_DMP_SET_PROPERTY (2), address and data type 0xA1,
/// first property address 0, address increment 1, property value count (slots + 1), the
/// START code 0, then the slots.
pub fn e131(
    out: &mut Vec<u8>,
    source: &SacnSource,
    sequence: u8,
    options: u8,
    universe: u16,
    data: &[u8],
) {
    let data = &data[..data.len().min(SLOTS)];
    out.clear();
    // Root layer.
    out.extend_from_slice(&0x0010u16.to_be_bytes());
    out.extend_from_slice(&0u16.to_be_bytes());
    out.extend_from_slice(b"ASC-E1.17\0\0\0");
    out.extend_from_slice(&[0, 0]);
    out.extend_from_slice(&4u32.to_be_bytes());
    out.extend_from_slice(&source.cid);
    // Framing layer.
    out.extend_from_slice(&[0, 0]);
    out.extend_from_slice(&2u32.to_be_bytes());
    let mut name = [0u8; 64];
    let mut cut = source.name.len().min(63);
    while !source.name.is_char_boundary(cut) {
        cut -= 1;
    }
    name[..cut].copy_from_slice(&source.name.as_bytes()[..cut]);
    out.extend_from_slice(&name);
    out.push(source.priority.min(200));
    out.extend_from_slice(&0u16.to_be_bytes());
    out.push(sequence);
    out.push(options);
    out.extend_from_slice(&universe.to_be_bytes());
    // DMP layer.
    out.extend_from_slice(&[0, 0]);
    out.push(0x02);
    out.push(0xA1);
    out.extend_from_slice(&0u16.to_be_bytes());
    out.extend_from_slice(&1u16.to_be_bytes());
    out.extend_from_slice(&(data.len() as u16 + 1).to_be_bytes());
    out.push(0);
    out.extend_from_slice(data);
    flags_and_length(out, 16);
    flags_and_length(out, 38);
    flags_and_length(out, 115);
}

/// The multicast group of an sACN universe: 239.255.hi.lo.
pub fn sacn_multicast(universe: u16) -> std::net::Ipv4Addr {
    let [hi, lo] = universe.to_be_bytes();
    std::net::Ipv4Addr::new(239, 255, hi, lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn artdmx_is_laid_out_as_art_net_4_says() {
        let mut out = Vec::new();
        let mut data = [0u8; 512];
        data[0] = 0x11;
        data[511] = 0x22;
        // Net 1, sub-net 2, universe 3.
        artdmx(&mut out, 7, (1 << 8) | (2 << 4) | 3, &data);
        assert_eq!(out.len(), ARTDMX_PACKET_BYTES);
        assert_eq!(&out[..8], b"Art-Net\0");
        assert_eq!(&out[8..10], &[0x00, 0x50]);
        assert_eq!(&out[10..12], &[0, 14]);
        assert_eq!(out[12], 7);
        assert_eq!(out[13], 0);
        assert_eq!(out[14], 0x23);
        assert_eq!(out[15], 1);
        assert_eq!(&out[16..18], &[0x02, 0x00]);
        assert_eq!((out[18], out[529]), (0x11, 0x22));
        // An odd length is padded to even.
        artdmx(&mut out, 1, 0, &[5, 6, 7]);
        assert_eq!(&out[16..18], &[0, 4]);
        assert_eq!(&out[18..], &[5, 6, 7, 0]);
    }

    #[test]
    fn e131_layers_are_where_the_standard_puts_them() {
        let mut out = Vec::new();
        let source = SacnSource {
            cid: [0xAB; 16],
            name: "rigmap dog".into(),
            priority: 120,
        };
        let mut data = [0u8; 512];
        data[0] = 0x80;
        data[511] = 0xFF;
        e131(&mut out, &source, 9, 0, 0x1234, &data);
        assert_eq!(out.len(), SACN_PACKET_BYTES);
        assert_eq!(&out[0..4], &[0x00, 0x10, 0x00, 0x00]);
        assert_eq!(&out[4..16], b"ASC-E1.17\0\0\0");
        // Root: 638 − 16 = 622 = 0x26E; framing 638 − 38 = 600 = 0x258; DMP 638 − 115 = 523.
        assert_eq!(&out[16..18], &[0x72, 0x6E]);
        assert_eq!(&out[18..22], &[0, 0, 0, 4]);
        assert_eq!(&out[22..38], &[0xAB; 16]);
        assert_eq!(&out[38..40], &[0x72, 0x58]);
        assert_eq!(&out[40..44], &[0, 0, 0, 2]);
        assert_eq!(&out[44..54], b"rigmap dog");
        assert!(out[54..108].iter().all(|&b| b == 0));
        assert_eq!(out[108], 120);
        assert_eq!(&out[109..111], &[0, 0]);
        assert_eq!((out[111], out[112]), (9, 0));
        assert_eq!(&out[113..115], &[0x12, 0x34]);
        assert_eq!(&out[115..117], &[0x72, 0x0B]);
        assert_eq!(&out[117..125], &[0x02, 0xA1, 0, 0, 0, 1, 0x02, 0x01]);
        assert_eq!(out[125], 0);
        assert_eq!((out[126], out[637]), (0x80, 0xFF));
        assert_eq!(sacn_multicast(0x1234).octets(), [239, 255, 0x12, 0x34]);
    }

    #[test]
    fn a_long_source_name_is_cut_at_a_character() {
        let mut out = Vec::new();
        let source = SacnSource {
            cid: [0; 16],
            name: "é".repeat(40),
            priority: 250,
        };
        e131(&mut out, &source, 0, STREAM_TERMINATED, 1, &[]);
        let name = &out[44..108];
        let end = name.iter().position(|&b| b == 0).unwrap();
        assert_eq!(end, 62);
        assert!(std::str::from_utf8(&name[..end]).is_ok());
        assert_eq!(out[108], 200, "priority is at most 200");
        assert_eq!(out[112], STREAM_TERMINATED);
        assert_eq!(out.len(), 126);
    }
}
