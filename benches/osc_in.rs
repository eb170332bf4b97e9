//! OSC input cost per frame: decoding one OSCeleton bundle of fifteen joints and assembling
//! the frame (the work of the receiving thread per tracked frame), and the same for a
//! KinectV2-OSC bundle of 25 joints.

use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use rigmap::source::osc_in::{Assembler, Format, OscSettings, OscStats};
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};

fn bundle(messages: Vec<OscMessage>) -> Vec<u8> {
    rosc::encoder::encode(&OscPacket::Bundle(OscBundle {
        timetag: OscTime {
            seconds: 0,
            fractional: 1,
        },
        content: messages.into_iter().map(OscPacket::Message).collect(),
    }))
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let joints = [
        "head",
        "neck",
        "torso",
        "l_shoulder",
        "l_elbow",
        "l_hand",
        "r_shoulder",
        "r_elbow",
        "r_hand",
        "l_hip",
        "l_knee",
        "l_foot",
        "r_hip",
        "r_knee",
        "r_foot",
    ];
    let osceleton = bundle(
        joints
            .iter()
            .enumerate()
            .map(|(k, j)| OscMessage {
                addr: "/joint".into(),
                args: vec![
                    OscType::String((*j).into()),
                    OscType::Int(1),
                    OscType::Float(0.5),
                    OscType::Float(0.3 + 0.02 * k as f32),
                    OscType::Float(1.5),
                ],
            })
            .collect(),
    );
    let v2 = bundle(
        rigmap::source::kinect_csv::CSV_ORDER
            .iter()
            .map(|j| OscMessage {
                addr: format!("/bodies/72057594037929235/joints/{j}"),
                args: vec![
                    OscType::Float(0.1),
                    OscType::Float(0.2),
                    OscType::Float(2.0),
                    OscType::String("Tracked".into()),
                ],
            })
            .collect(),
    );
    let mut group = c.benchmark_group("osc_in");
    for (name, format, bytes) in [
        (
            "osceleton_15",
            Format::OsCeleton {
                coordinates: rigmap::protocol::osceleton::Coordinates::Normalized,
            },
            &osceleton,
        ),
        ("kinectv2_25", Format::KinectV2, &v2),
    ] {
        let mut a = Assembler::new(
            OscSettings {
                format,
                ..OscSettings::default()
            },
            Arc::new(OscStats::default()),
        );
        let mut t = 0.0;
        let mut frames = 0u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                t += 1.0 / 30.0;
                a.packet(bytes, t, &mut |_| frames += 1);
            })
        });
        assert!(frames > 0);
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
