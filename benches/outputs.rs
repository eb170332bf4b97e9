//! Per-frame cost of the outputs: encoding 32 servo channels for each controller (every channel
//! changed, the worst case) and stepping their slew limiters, and sending a 50-bone OSC frame
//! (quaternions and Euler angles, split into datagrams of 1472 bytes, over loopback).

use std::path::Path;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rigmap::armature::synthetic::creature;
use rigmap::mapping::{Choices, MappingSettings, map};
use rigmap::output::osc::{OscOutput, OscOutputSettings, Rotations};
use rigmap::output::servo::channel::{Channel, ChannelSpec, Limits};
use rigmap::output::servo::protocol::{Controller, MaestroModel};
use rigmap::output::{Output, OutputFrame};
use rigmap::retarget::Axis;
use rigmap::retarget::{Plan, RetargetSettings, Retargeter};
use rigmap::safety::Intent;
use rigmap::source::bvh;

fn bench(c: &mut Criterion) {
    let walk = bvh::read(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/bvh/cmu_131_01_start_walk_stop.bvh"),
        bvh::Units::Auto,
    )
    .expect("the CMU walk in tests/data");
    let arm = creature(50, 2);
    let m = map(
        &arm,
        walk.profile.skeleton(),
        &MappingSettings {
            spread: true,
            ..MappingSettings::default()
        },
        &Choices::default(),
    );
    let mut r = Retargeter::new(Plan::new(&arm, &m, &RetargetSettings::default(), &[]));
    let poses: Vec<_> = walk
        .frames
        .iter()
        .take(240)
        .map(|f| r.step(f).clone())
        .collect();
    let driven: Vec<bool> = (0..arm.bones.len())
        .map(|i| m.pair_of(i).is_some())
        .collect();

    let mut group = c.benchmark_group("servo");
    let specs = |n: u8| -> Vec<ChannelSpec> {
        (0..n)
            .map(|ch| ChannelSpec {
                channel: ch,
                bone: usize::from(ch) % arm.bones.len(),
                bone_name: String::new(),
                axis: [Axis::X, Axis::Y, Axis::Z, Axis::Twist][usize::from(ch) % 4],
                angle_deg: [-90.0, 90.0],
                pulse_us: [1000.0, 2000.0],
                invert: false,
                trim_us: 0.0,
                neutral_us: 1500.0,
                limits: Limits::new(900.0, 2100.0).unwrap(),
                speed_deg_s: Some(360.0),
                accel_deg_s2: Some(3000.0),
                kinetic: false,
            })
            .collect()
    };
    for (name, controller, n) in [
        ("ssc32", Controller::Ssc32, 32),
        (
            "maestro",
            Controller::Maestro {
                model: MaestroModel::Mini24,
                device: None,
            },
            24,
        ),
        ("firmata", Controller::Firmata, 32),
    ] {
        let specs = specs(n);
        let mut channels: Vec<Channel> = specs.iter().cloned().map(Channel::new).collect();
        let mut pulses: Vec<_> = channels.iter().map(Channel::pulse).collect();
        let changed = vec![true; specs.len()];
        let mut out = Vec::with_capacity(1024);
        let mut k = 0;
        group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
            b.iter(|| {
                k = (k + 1) % poses.len();
                for (c, p) in channels.iter_mut().zip(pulses.iter_mut()) {
                    *p = c.step(
                        poses[k].bones.get(c.spec.bone),
                        Intent::Follow,
                        1.0 / 50.0,
                        30.0,
                    );
                }
                out.clear();
                controller.targets(&specs, &pulses, &changed, Some(20), &mut out);
                out.len()
            })
        });
    }
    group.finish();

    let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let settings = OscOutputSettings {
        destinations: vec![sink.local_addr().unwrap()],
        rotations: Rotations {
            quaternion: true,
            euler: true,
        },
        bones: Some((0..50).collect()),
        ..OscOutputSettings::default()
    };
    let mut osc = OscOutput::open(&settings, &arm, &driven).unwrap();
    let mut group = c.benchmark_group("osc");
    let mut k = 0;
    group.bench_function("50_bones", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            osc.send(&OutputFrame {
                pose: &poses[k],
                human: Some(&walk.frames[k]),
                dt_s: 1.0 / 120.0,
                intent: Intent::Follow,
                pulses_off: false,
            });
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
