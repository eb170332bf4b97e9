//! A property-based fuzz harness over the OSC decoder and frame assembly: arbitrary bytes,
//! and well-formed packets with arbitrary addresses, arguments and nesting, never panic, never
//! hold more than MAX_USERS users, and never put a non-finite number into a frame.

use std::sync::Arc;

use proptest::prelude::*;
use rigmap::source::Event;
use rigmap::source::osc_in::{Assembler, Follow, Format, MAX_USERS, OscSettings, OscStats};
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};

fn arg() -> impl Strategy<Value = OscType> {
    prop_oneof![
        any::<i32>().prop_map(OscType::Int),
        any::<f32>().prop_map(OscType::Float),
        any::<f64>().prop_map(OscType::Double),
        any::<i64>().prop_map(OscType::Long),
        "[a-z_]{0,12}".prop_map(OscType::String),
        prop::sample::select(vec![
            "head", "l_hand", "torso", "r_foot", "Tracked", "Inferred"
        ])
        .prop_map(|s| OscType::String(s.into())),
        any::<bool>().prop_map(OscType::Bool),
        Just(OscType::Nil),
        prop::collection::vec(any::<u8>(), 0..16).prop_map(OscType::Blob),
    ]
}

fn address() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("/joint".to_string()),
        Just("/new_user".to_string()),
        Just("/new_skel".to_string()),
        Just("/lost_user".to_string()),
        Just("/NI_mate_sync".to_string()),
        Just("/Left_Hand".to_string()),
        "/bodies/[0-9]{1,20}/joints/[A-Za-z]{0,12}",
        "/[a-z/_]{0,20}",
    ]
}

fn message() -> impl Strategy<Value = OscPacket> {
    (address(), prop::collection::vec(arg(), 0..7))
        .prop_map(|(addr, args)| OscPacket::Message(OscMessage { addr, args }))
}

fn packet() -> impl Strategy<Value = OscPacket> {
    message().prop_recursive(4, 32, 8, |inner| {
        prop::collection::vec(inner, 0..8).prop_map(|content| {
            OscPacket::Bundle(OscBundle {
                timetag: OscTime {
                    seconds: 0,
                    fractional: 1,
                },
                content,
            })
        })
    })
}

fn format() -> impl Strategy<Value = Format> {
    prop_oneof![
        Just(Format::OsCeleton {
            coordinates: rigmap::protocol::osceleton::Coordinates::Normalized,
        }),
        Just(Format::OsCeleton {
            coordinates: rigmap::protocol::osceleton::Coordinates::Millimetres,
        }),
        Just(Format::NiMate {
            metres_per_unit: 1.0
        }),
        Just(Format::KinectV2),
        Just(Format::Vmc),
    ]
}

fn check(format: Format, follow: Follow, inputs: Vec<Vec<u8>>) -> Result<(), TestCaseError> {
    let stats = Arc::new(OscStats::default());
    let mut a = Assembler::new(
        OscSettings {
            format,
            follow,
            mirror: true,
            ..OscSettings::default()
        },
        stats.clone(),
    );
    let mut bad = None;
    for (k, bytes) in inputs.iter().enumerate() {
        a.packet(bytes, k as f64 * 0.01, &mut |e| {
            if let Event::Frame(f) = e
                && f.joints
                    .iter()
                    .any(|j| !j.position.coords.iter().all(|v| v.is_finite()))
            {
                bad = Some(f);
            }
        });
        prop_assert!(a.users().count() <= MAX_USERS);
    }
    prop_assert!(bad.is_none(), "non-finite frame {bad:?}");
    prop_assert_eq!(OscStats::get(&stats.packets), inputs.len() as u64);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes(format in format(), inputs in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..256), 1..8)) {
        check(format, Follow::First, inputs)?;
    }

    #[test]
    fn well_formed_packets_with_anything_in_them(format in format(), nearest in any::<bool>(), packets in prop::collection::vec(packet(), 1..12)) {
        let inputs = packets.iter().filter_map(|p| rosc::encoder::encode(p).ok()).collect();
        check(format, if nearest { Follow::Nearest } else { Follow::First }, inputs)?;
    }

    #[test]
    fn well_formed_packets_cut_and_flipped(format in format(), p in packet(), cut in any::<prop::sample::Index>(), flip in any::<prop::sample::Index>()) {
        let Ok(bytes) = rosc::encoder::encode(&p) else { return Ok(()) };
        let mut flipped = bytes.clone();
        if !flipped.is_empty() {
            let i = flip.index(flipped.len());
            flipped[i] ^= 0xff;
        }
        let cut = cut.index(bytes.len() + 1);
        check(format, Follow::First, vec![bytes[..cut].to_vec(), flipped])?;
    }
}
