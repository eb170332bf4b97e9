//! The frame loop allocates nothing in steady state: a counting global allocator watches the
//! thread that steps the retargeter through real motion, on a puppet (transfer mode, with
//! options, limits, a spread run and both filters) and on a human rig (match mode), and every
//! kind of output (OSC, servo, VMC, DMX); and the open tracker, depth frame to skeletons.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::*;
use rigmap::config::{Config, Overrides};
use rigmap::mapping;
use rigmap::retarget::{Mode, Plan, Retargeter};
use rigmap::source::{bvh, kinect_csv};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
    /// This thread's allocations are also counted in WATCHED_ALLOCATIONS, which other threads
    /// can read.
    static WATCHED: Cell<bool> = const { Cell::new(false) };
}

static WATCHED_ALLOCATIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

fn count() {
    // `try_with`: the thread's own counter may be gone while the thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
    if WATCHED.try_with(Cell::get).unwrap_or(false) {
        WATCHED_ALLOCATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn config(text: &str) -> Config {
    Config::from_str(
        text,
        std::path::Path::new("alloc.toml"),
        &Overrides::default(),
    )
    .unwrap()
}

#[test]
fn stepping_the_retargeter_allocates_nothing() {
    let dog = armature("dog.toml");
    let puppet = config(&format!(
        "[armature]\nfile = \"{}\"\n[mapping]\nspread = true\n[retarget]\nmode = \"transfer\"\n[retarget.filter]\nrotations = true\n[retarget.bone.\"front_leg.L\"]\naxes = \"x,-z,y\"\nscale = 0.8\noffset_deg = [5.0, 0.0, 0.0]\n",
        dog.display()
    ));
    let human = config(&format!(
        "[armature]\nfile = \"{}\"\n[retarget]\nmode = \"match\"\n",
        third_party("gltf/CesiumMan.glb").display()
    ));
    let walk = bvh::read(
        &third_party("bvh/cmu_131_01_start_walk_stop.bvh"),
        bvh::Units::Auto,
    )
    .unwrap();
    let wave = kinect_csv::read(&third_party("kinect-v2/Ges01_wavehand.csv")).unwrap();
    for (c, motion) in [(&puppet, &walk), (&human, &walk), (&puppet, &wave)] {
        let m = mapping::map(
            &c.armature,
            motion.profile.skeleton(),
            &c.mapping,
            &c.choices,
        );
        let mut r = Retargeter::new(Plan::new(&c.armature, &m, &c.retarget, &c.bone_options));
        assert!(matches!(c.retarget.mode, Mode::Transfer | Mode::Match));
        for frame in motion.frames.iter().take(10) {
            r.step(frame);
        }
        let before = allocations();
        let mut checksum = 0.0;
        for frame in &motion.frames[10..] {
            let pose = r.step(frame);
            checksum += pose.bones[0].rotation.w;
        }
        let after = allocations();
        assert!(checksum.is_finite());
        assert_eq!(
            after - before,
            0,
            "{} frames of {} allocated",
            motion.frames.len() - 10,
            motion.path.display()
        );
    }
    // The counter does count: building a plan allocates.
    let before = allocations();
    let m = mapping::map(
        &puppet.armature,
        walk.profile.skeleton(),
        &puppet.mapping,
        &puppet.choices,
    );
    let _plan = Plan::new(&puppet.armature, &m, &puppet.retarget, &puppet.bone_options);
    assert!(allocations() > before);
}

#[test]
fn the_frame_loop_with_its_outputs_allocates_nothing() {
    use rigmap::output::{self, Output, OutputFrame};
    use rigmap::pipeline::Pipeline;
    use rigmap::safety::Intent;
    use serialport::SerialPort;

    // An OSC sink (never read: the datagrams just queue or drop) and a Maestro on a pty.
    let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = sink.local_addr().unwrap().port();
    let (mut board, _slave) = serialport::TTYPort::pair().unwrap();
    board
        .set_timeout(std::time::Duration::from_millis(10))
        .unwrap();
    let reader = std::thread::spawn(move || {
        // Drain the controller's side so writes never block.
        let mut buf = [0u8; 1024];
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        while std::time::Instant::now() < deadline {
            match std::io::Read::read(&mut board, &mut buf) {
                Ok(0) => break,
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(_) => break,
            }
        }
    });
    let c = config(&format!(
        "[armature]\nfile = \"{}\"\n[[output.osc]]\ndestinations = [\"127.0.0.1:{port}\"]\nrate_hz = 0\nrotation = \"both\"\npassthrough = true\n\
         [[output.osc.param]]\naddress = \"/opacity\"\nbone = \"head\"\naxis = \"twist\"\n\
         [[output.servo]]\ncontroller = \"maestro\"\nmodel = \"mini-maestro-12\"\nport = {:?}\n\
         [[output.servo.channel]]\nchannel = 0\nbone = \"head\"\nspeed_deg_s = 120.0\n\
         [[output.servo.channel]]\nchannel = 1\nbone = \"front_leg.L\"\naxis = \"twist\"\n\
         [[output.servo.channel]]\nchannel = 2\nbone = \"tail\"\n\
         [[output.vmc]]\ntarget = \"127.0.0.1:{port}\"\nrate_hz = 240\nroot_position = true\n\
         [[output.dmx]]\nprotocol = \"sacn\"\ntarget = \"127.0.0.1:{port}\"\n\
         [[output.dmx.channel]]\nchannel = 1\nbone = \"head\"\nresolution = 16\n\
         [[output.dmx.channel]]\nchannel = 3\nbone = \"tail\"\n",
        armature("dog.toml").display(),
        _slave.name().unwrap()
    ));
    let walk = bvh::read(
        &third_party("bvh/cmu_131_01_start_walk_stop.bvh"),
        bvh::Units::Auto,
    )
    .unwrap();
    let mut p = Pipeline::new(&c);
    let mut outputs = output::open(&c.outputs, &c.armature, &p.driven).unwrap();
    let mut step = |frame, outputs: &mut Vec<output::AnyOutput>| {
        let pose = p.retargeter.step(frame);
        for o in outputs.iter_mut() {
            o.send(&OutputFrame {
                pose,
                human: Some(frame),
                dt_s: 1.0 / 120.0,
                intent: Intent::Follow,
                pulses_off: false,
            });
        }
    };
    for frame in walk.frames.iter().take(30) {
        step(frame, &mut outputs);
    }
    let before = allocations();
    for frame in &walk.frames[30..600] {
        step(frame, &mut outputs);
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "570 frames through OSC, servo, VMC and DMX outputs allocated"
    );
    let vmc = status_line(&outputs[2]);
    assert!(vmc.starts_with("vmc ") && !vmc.contains(" 0 sent"), "{vmc}");
    let dmx = status_line(&outputs[3]);
    assert!(dmx.contains("sending") && !dmx.contains(" 0 sent"), "{dmx}");
    // And they did their work.
    let osc = status_line(&outputs[0]);
    // 600 frames, each two rotation bundles (split at 1472 bytes) and a passthrough bundle.
    assert!(
        osc.contains(&format!("127.0.0.1:{port} 1800 sent 0 failed")),
        "{osc}"
    );
    // The servo writer keeps its own period: an optimised loop may outrun its first write.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
    let mut servo = status_line(&outputs[1]);
    while servo.contains(" 0 frames") && std::time::Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(20));
        servo = status_line(&outputs[1]);
    }
    assert!(
        servo.contains(": connected,") && !servo.contains(" 0 frames"),
        "{servo}"
    );
    for o in &mut outputs {
        o.finish();
    }
    drop(outputs);
    drop(_slave);
    let _ = reader.join();
}

#[test]
fn the_service_loop_allocates_nothing_in_steady_state() {
    use rigmap::config::ConfigFrom;
    use rigmap::service::{self, Signals};
    use serialport::SerialPort;
    use std::sync::atomic::Ordering;
    use std::time::Duration;

    let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = sink.local_addr().unwrap().port();
    let control = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let http = free_port();
    let (mut board, slave) = serialport::TTYPort::pair().unwrap();
    board.set_timeout(Duration::from_millis(10)).unwrap();
    let drain = std::thread::spawn(move || {
        // Drain the controller's side until the port closes.
        let mut buf = [0u8; 1024];
        loop {
            match std::io::Read::read(&mut board, &mut buf) {
                Ok(0) => break,
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(_) => break,
            }
        }
    });
    let dir = std::env::temp_dir().join(format!("rigmap-alloc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("rigmap.toml");
    std::fs::write(
        &config,
        format!(
            "[armature]\nfile = {:?}\n[service]\nstatus_every_s = 0\ncontrol = \"127.0.0.1:{control}\"\nhttp = \"127.0.0.1:{http}\"\n\
             [[output.osc]]\ndestinations = [\"127.0.0.1:{port}\"]\nrate_hz = 0\nrotation = \"both\"\npassthrough = true\n\
             [[output.servo]]\ncontroller = \"ssc32\"\nport = {:?}\n\
             [[output.servo.channel]]\nchannel = 0\nbone = \"shade\"\n[[output.servo.channel]]\nchannel = 1\nbone = \"base\"\naxis = \"twist\"\n",
            root().join("config/armatures/lamp.toml").display().to_string(),
            slave.name().unwrap()
        ),
    )
    .unwrap();
    let signals = Signals::default();
    let service = {
        let signals = signals.clone();
        std::thread::spawn(move || {
            WATCHED.with(|w| w.set(true));
            service::run(&ConfigFrom::File(config), &Default::default(), &signals)
        })
    };
    // Boot, the first user, the first frames, a live page open: then steady state, over 3 s
    // of the demo, with the live view publishing the state ten times a second.
    std::thread::sleep(Duration::from_secs(2));
    let page = std::thread::spawn(move || {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(("127.0.0.1", http)).unwrap();
        write!(s, "GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
        s.set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        let (mut events, mut buf) = (0, [0u8; 65536]);
        let until = std::time::Instant::now() + Duration::from_secs(5);
        while std::time::Instant::now() < until {
            if let Ok(n) = s.read(&mut buf) {
                events += buf[..n].windows(6).filter(|w| w == b"data: ").count();
            }
        }
        events
    });
    std::thread::sleep(Duration::from_secs(1));
    let before = WATCHED_ALLOCATIONS.load(Ordering::Relaxed);
    std::thread::sleep(Duration::from_secs(3));
    let after = WATCHED_ALLOCATIONS.load(Ordering::Relaxed);
    let events = page.join().unwrap();
    assert!(events >= 30, "the live page got {events} states");
    signals.stop.store(true, Ordering::Relaxed);
    service.join().unwrap().unwrap();
    assert!(before > 0, "the counter counts (boot allocates)");
    assert_eq!(
        after - before,
        0,
        "the service loop allocated in 3 s of steady state (with the live view open)"
    );
    drop(slave);
    let _ = drain.join();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_open_tracker_allocates_nothing_in_steady_state() {
    use rigmap::depth::DepthFrame;
    use rigmap::depth::paced::Frames;
    use rigmap::depth::rdepth::Reader;
    use rigmap::synth::{Person, SynthSettings, synth};
    use rigmap::track::Tracker as _;

    // Two people, one waving, one walking, at 640x480 as a Kinect gives them, tracked at half
    // that size (`tracker_resolution = "half"`): the halving, the floor, the segmentation with its joins and splits,
    // the ids, the extrema and the outline all run.
    let tmp = scratch("alloc", "tracker");
    let dir = tmp.path();
    let take = dir.join("two.rdepth");
    let person = |motion: &str| Person {
        body: root().join("tests/data/gltf/CesiumMan.glb"),
        motion: root().join("tests/data/bvh").join(motion),
    };
    let settings = SynthSettings {
        person: person("animdrawings_fair1_wave_hello.bvh"),
        second: Some(person("cmu_131_01_start_walk_stop.bvh")),
        width: 640,
        height: 480,
        max_frames: Some(20),
        ..SynthSettings::default()
    };
    synth(&settings, &take).unwrap();
    let mut reader = Reader::open(&take).unwrap();
    let info = reader.info().clone();
    let mut frames = Vec::new();
    let mut f = DepthFrame::new(info.width, info.height);
    while reader.next_frame(&mut f).unwrap() {
        frames.push(f.clone());
    }
    let mut tracker = rigmap::track::halve::Halved::new(rigmap::track::by_name("rigmap").unwrap());
    let mut users = Vec::with_capacity(8);
    // The first pass sizes every buffer; the second, on the same frames, is steady state.
    let mut seen = 0;
    let sizing = allocations();
    for frame in &frames {
        tracker.track(&info, frame, &mut users);
        seen += users.len();
    }
    assert!(
        seen >= 2 * frames.len() - 2,
        "{seen} users in {} frames",
        frames.len()
    );
    assert!(allocations() > sizing, "the first frame sizes the buffers");
    let before = allocations();
    let mut tracked = 0;
    for frame in &frames {
        tracker.track(&info, frame, &mut users);
        tracked += users.len();
    }
    let made = allocations() - before;
    assert_eq!(
        made,
        0,
        "{made} allocations tracking {} frames",
        frames.len()
    );
    assert_eq!(tracked, seen);
}
