//! `rigmap map` as a user runs it: the real binary, its table, JSON, SVG, explanations, the
//! pinned config it writes, and its errors.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::*;

fn rigmap(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(args)
        .output()
        .expect("run rigmap")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scratch(name: &str) -> tempfile::TempDir {
    common::scratch("cli", name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn table_for_the_dog() {
    let o = rigmap(&["map", s(&armature("dog.toml"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.starts_with("kinect-v1 → dog (17 bones, 15 mapped)"),
        "{out}"
    );
    assert!(
        out.lines().any(|l| l.starts_with("front_leg.L ")
            && l.contains("upper_arm.L")
            && l.contains("arm.L")),
        "{out}"
    );
    assert!(out.contains("unmapped:"), "{out}");
    assert!(
        out.lines()
            .any(|l| l.trim_start().starts_with("head ") && l.contains("exclusive_limbs")),
        "{out}"
    );
}

#[test]
fn json_document_has_the_documented_keys() {
    let o = rigmap(&["map", "--json", s(&armature("dog.toml"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("valid JSON");
    assert_eq!(v["settings"]["iterations"], 11);
    assert_eq!(v["profile"], "kinect-v1");
    let mapping = v["mapping"].as_array().unwrap();
    assert_eq!(mapping.len(), 15);
    for p in mapping {
        for key in [
            "armature_bone",
            "human_bone",
            "human_group",
            "score",
            "spread",
        ] {
            assert!(p.get(key).is_some(), "{key} in {p}");
        }
        let g = p["human_group"].as_str().unwrap();
        assert!(
            ["body", "arm.L", "arm.R", "leg.L", "leg.R"].contains(&g),
            "{g}"
        );
    }
    let front = mapping
        .iter()
        .find(|p| p["armature_bone"] == "front_leg.L")
        .unwrap();
    assert_eq!(front["human_bone"], "upper_arm.L");
    assert_eq!(front["human_group"], "arm.L");
    assert_eq!(front["spread"], false);
    let bones = v["armature_bones"].as_array().unwrap();
    assert_eq!(bones.len(), 17);
    let tail = bones.iter().find(|b| b["name"] == "tail").unwrap();
    assert_eq!(tail["parent"], "spine");
    assert_eq!(tail["side"], serde_json::Value::Null);
    assert_eq!(
        bones
            .iter()
            .find(|b| b["name"] == "back_leg.R.001")
            .unwrap()["side"],
        "R"
    );
    let humans = v["human_bones"].as_array().unwrap();
    assert_eq!(humans.len(), 19);
    assert!(
        humans
            .iter()
            .any(|h| h["name"] == "thigh.L" && h["parent"] == "pelvis.L" && h["group"] == "leg.L")
    );
    for key in [
        "similarity",
        "constraints",
        "chain",
        "hang",
        "names",
        "symmetry",
        "preferences",
        "final",
    ] {
        let m = &v["matrices"][key];
        assert_eq!(m["rows"].as_array().unwrap().len(), 17, "{key}");
        assert_eq!(m["cols"].as_array().unwrap().len(), 19, "{key}");
        let values = m["values"].as_array().unwrap();
        assert_eq!(values.len(), 17);
        assert!(values.iter().all(|r| r.as_array().unwrap().len() == 19));
    }
    // The pelvis halves are rigid: forbidden, hence null, in constraints and final.
    let pelvis = v["matrices"]["final"]["cols"]
        .as_array()
        .unwrap()
        .iter()
        .position(|c| c == "pelvis.L")
        .unwrap();
    assert!(v["matrices"]["final"]["values"][0][pelvis].is_null());
    assert!(v["matrices"]["symmetry"]["values"][0][pelvis].is_number());
    let unmapped = v["unmapped"].as_array().unwrap();
    assert!(
        unmapped
            .iter()
            .any(|u| u["armature_bone"] == "head" && u["reason"] == "unsided")
    );
}

#[test]
fn explain_names_the_runner_up() {
    let o = rigmap(&["map", "--explain", "front_leg.L", s(&armature("dog.toml"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("front_leg.L: side L"), "{out}");
    assert!(out.contains("→ upper_arm.L (arm.L)"), "{out}");
    assert!(out.contains("runner-up:"), "{out}");
    assert!(out.contains("× symmetry 2"), "{out}");
    let o = rigmap(&["map", "--explain", "tail", s(&armature("dog.toml"))]);
    assert!(stdout(&o).contains("unmapped:"), "{}", stdout(&o));
    let o = rigmap(&["map", "--explain", "wing", s(&armature("dog.toml"))]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--explain \"wing\": no such bone"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn svg_draws_both_skeletons_with_every_name() {
    let tmp = scratch("svg");
    let dir = tmp.path();
    let file = dir.join("dog.svg");
    let o = rigmap(&["map", "--svg", s(&file), s(&armature("dog.toml"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(&file).unwrap();
    assert!(svg.starts_with("<svg"));
    for name in [
        "front_leg.L.002",
        "back_leg.R",
        "tail",
        "upper_arm.L",
        "pelvis.R",
        "neck",
    ] {
        assert!(svg.contains(&format!(">{name}<")), "{name}");
    }
    // 17 armature bones + 19 human bones, each a line.
    assert_eq!(svg.matches("<line x1").count(), 17 + 19 + 1);
}

#[test]
fn skeleton_option_switches_profiles() {
    let o = rigmap(&["map", "--skeleton", "nite", s(&armature("dog.toml"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).starts_with("nite → dog"), "{}", stdout(&o));
    let o = rigmap(&["map", "--skeleton", "kinect3", s(&armature("dog.toml"))]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("unknown skeleton profile \"kinect3\""),
        "{}",
        stderr(&o)
    );
}

#[test]
fn write_pins_the_mapping_and_keeps_comments() {
    let tmp = scratch("write");
    let dir = tmp.path();
    let config = dir.join("puppet.toml");
    std::fs::copy(armature("dog.toml"), dir.join("dog.toml")).unwrap();
    std::fs::write(
        &config,
        "# My dog puppet.\n[skeleton]\nprofile = \"kinect-v1\"  # the Kinect 1\n\n[armature]\nfile = \"dog.toml\"\n\n[mapping]\n# keep it\niterations = 11\n",
    )
    .unwrap();
    let o = rigmap(&["map", "--write", s(&config), s(&config)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&config).unwrap();
    assert!(
        text.starts_with("# My dog puppet.\n[skeleton]\nprofile = \"kinect-v1\"  # the Kinect 1\n"),
        "{text}"
    );
    assert!(text.contains("# keep it\niterations = 11"), "{text}");
    assert!(text.contains("[mapping.pin]"), "{text}");
    assert!(text.contains("\"front_leg.L\" = \"upper_arm.L\""), "{text}");
    assert!(text.contains("head = \"\""), "{text}");

    // Pinned pairs override the scorer: edit one pin and map again.
    let edited = text
        .replace("head = \"\"", "head = \"shoulder.L\"")
        .replace(
            "\"front_leg.L.002\" = \"hand.L\"",
            "\"front_leg.L.002\" = \"\"",
        );
    std::fs::write(&config, edited).unwrap();
    let o = rigmap(&["map", "--json", s(&config)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let pair = |bone: &str| {
        v["mapping"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["armature_bone"] == bone)
            .cloned()
    };
    assert_eq!(pair("head").unwrap()["human_bone"], "shoulder.L");
    assert_eq!(pair("head").unwrap()["pinned"], true);
    assert!(pair("front_leg.L.002").is_none());
    assert!(
        v["unmapped"]
            .as_array()
            .unwrap()
            .iter()
            .any(|u| u["armature_bone"] == "front_leg.L.002" && u["reason"] == "pinned")
    );

    // Writing a new config from an armature file creates one that points at it.
    let fresh = dir.join("sub/new.toml");
    std::fs::create_dir_all(fresh.parent().unwrap()).unwrap();
    let o = rigmap(&["map", "--write", s(&fresh), s(&dir.join("dog.toml"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&fresh).unwrap();
    assert!(text.contains("file = \"../dog.toml\""), "{text}");
    let o = rigmap(&["map", s(&fresh)]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn errors_name_the_file_and_exit_non_zero() {
    let o = rigmap(&["map", "/nonexistent/dog.toml"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("/nonexistent/dog.toml: cannot read"),
        "{}",
        stderr(&o)
    );

    let tmp = scratch("errors");
    let dir = tmp.path();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[armature]\n[[armature.bone]]\nname = \"a\"\ntail = [0, 1, 0]\n[[armature.bone]]\nname = \"b\"\nparent = \"c\"\ntail = [0, 2, 0]\n").unwrap();
    let o = rigmap(&["map", s(&bad)]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("bad.toml:6: bone \"b\": parent \"c\" is not a bone"),
        "{}",
        stderr(&o)
    );

    let o = rigmap(&["map", s(&fixture("gltf/no_skin.gltf"))]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("no_skin.gltf: the glTF file has no skin"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn retarget_prints_one_json_line_per_frame() {
    let o = rigmap(&[
        "retarget",
        "--motion",
        s(&third_party("bvh/cmu_131_01_start_walk_stop.bvh")),
        "--armature",
        s(&armature("dog.toml")),
        "--jsonl",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 994);
    let mut last_t = -1.0;
    for l in [lines[0], lines[500], lines[993]] {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        let t = v["t"].as_f64().unwrap();
        assert!(t > last_t);
        last_t = t;
        let bones = v["bones"].as_object().unwrap();
        assert_eq!(bones.len(), 17, "every armature bone, driven or not");
        for (name, b) in bones {
            let q: Vec<f64> = b["rotation"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert_eq!(q.len(), 4, "{name}");
            assert!(
                (q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-5,
                "{name}: {q:?}"
            );
            for key in ["euler_deg", "head", "tail"] {
                assert_eq!(b[key].as_array().unwrap().len(), 3, "{name} {key}");
            }
        }
        // Undriven bones stay at rest.
        assert_eq!(
            bones["tail"]["rotation"],
            serde_json::json!([1.0, 0.0, 0.0, 0.0])
        );
    }
    // The lines agree with the library.
    let v: serde_json::Value = serde_json::from_str(lines[500]).unwrap();
    assert!((v["t"].as_f64().unwrap() - 500.0 * 0.0083333).abs() < 1e-3);
}

#[test]
fn output_cut_short_by_its_reader_ends_the_command_quietly() {
    // `rigmap map dog.toml | head -0`: the reader is gone before rigmap writes; rigmap must
    // stop as any Unix tool does, without a panic's backtrace.
    let mut child = Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args(["map", s(&armature("dog.toml"))])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run rigmap");
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(quiet_end(&o.status), "{:?}: {}", o.status, stderr(&o));
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
}

/// How a command whose reader went away may end: done, or stopped by SIGPIPE as `cat` or
/// `grep` are (a shell reports 141).
fn quiet_end(status: &std::process::ExitStatus) -> bool {
    use std::os::unix::process::ExitStatusExt;
    status.success() || status.signal() == Some(libc::SIGPIPE)
}

#[test]
fn retarget_summary_and_errors() {
    let o = rigmap(&[
        "retarget",
        "--motion",
        s(&third_party("kinect-v2/Ges01_wavehand.csv")),
        "--armature",
        s(&third_party("gltf/CesiumMan.glb")),
        "--mode",
        "match",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.starts_with("154 frames of"), "{out}");
    assert!(
        out.contains("(kinect-v2) → CesiumMan in match mode"),
        "{out}"
    );
    assert!(
        out.lines()
            .any(|l| l.starts_with("Skeleton_arm_joint_R ") && l.contains("upper_arm.R")),
        "{out}"
    );
    assert!(
        out.contains("all driven bones: direction vs performer median"),
        "{out}"
    );

    let o = rigmap(&[
        "retarget",
        "--motion",
        s(&third_party("bvh/cmu_131_01_start_walk_stop.bvh")),
        "--armature",
        s(&armature("dog.toml")),
        "--skeleton",
        "nite",
    ]);
    // A BVH clip (kinect-v1 frames) plays as NiTE's frames.
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("(nite) → dog"), "{}", stdout(&o));

    let o = rigmap(&[
        "retarget",
        "--motion",
        "/nonexistent.bvh",
        "--armature",
        s(&armature("dog.toml")),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("/nonexistent.bvh: cannot read the motion"),
        "{}",
        stderr(&o)
    );

    let tmp = scratch("retarget-config");
    let dir = tmp.path();
    let cfg = dir.join("r.toml");
    std::fs::write(
        &cfg,
        "[armature]\nfile = \"x.toml\"\n[retarget]\nmode = \"mirror\"\n",
    )
    .unwrap();
    let o = rigmap(&[
        "retarget",
        "--motion",
        s(&third_party("bvh/cmu_131_01_start_walk_stop.bvh")),
        "--armature",
        s(&armature("dog.toml")),
        "--config",
        s(&cfg),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o)
            .contains("r.toml:4: retarget.mode = \"mirror\": expected \"transfer\" or \"match\""),
        "{}",
        stderr(&o)
    );
}

/// The errors a newcomer meets first say what to write, about what they wrote.
#[test]
fn a_newcomers_mistakes_get_errors_that_say_what_to_do() {
    let tmp = scratch("newcomer");
    let dir = tmp.path();
    // Single brackets where the table is a list.
    let cfg = dir.join("single.toml");
    std::fs::write(
        &cfg,
        format!(
            "[armature]\nfile = {:?}\n\n[output.osc]\ndestinations = [\"127.0.0.1:9000\"]\n",
            s(&armature("lamp.toml"))
        ),
    )
    .unwrap();
    let o = rigmap(&["check", "--config", s(&cfg)]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains(
            "single.toml:4: [output.osc] is a list of tables, one per entry: write [[output.osc]]"
        ),
        "{}",
        stderr(&o)
    );
    let arm = dir.join("puppet.toml");
    std::fs::write(
        &arm,
        "[armature]\n[armature.bone]\nname = \"a\"\ntail = [0, 0, 1]\n",
    )
    .unwrap();
    let o = rigmap(&["map", s(&arm)]);
    assert!(
        stderr(&o).contains("puppet.toml:2: [armature.bone] is a list of tables"),
        "{}",
        stderr(&o)
    );
    // A bad --set value is the --set's fault, not a line of a file the user never saw.
    let o = rigmap(&["check", "--set", "safety.hold_ms=-5"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--set safety.hold_ms=-5: safety.hold_ms = -5: must be between"),
        "{}",
        stderr(&o)
    );
    let o = rigmap(&["check", "--set", "safety.hold_ms=soon"]);
    assert!(
        stderr(&o).contains("--set safety.hold_ms=soon:") && !stderr(&o).contains("built-in"),
        "{}",
        stderr(&o)
    );
    // retarget takes the config's armature.
    let cfg = dir.join("with_armature.toml");
    std::fs::write(
        &cfg,
        format!("[armature]\nfile = {:?}\n", s(&armature("dog.toml"))),
    )
    .unwrap();
    let o = rigmap(&[
        "retarget",
        "--motion",
        s(&third_party("bvh/cmu_131_01_start_walk_stop.bvh")),
        "--config",
        s(&cfg),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("→ dog in transfer mode"),
        "{}",
        stdout(&o)
    );
    let o = rigmap(&[
        "retarget",
        "--motion",
        s(&third_party("bvh/cmu_131_01_start_walk_stop.bvh")),
    ]);
    assert!(
        stderr(&o).contains("give --armature FILE, or --config FILE"),
        "{}",
        stderr(&o)
    );
    // A reader that goes away: a quiet end, as `head` expects.
    let mut child = Command::new(env!("CARGO_BIN_EXE_rigmap"))
        .args([
            "retarget",
            "--jsonl",
            "--motion",
            s(&third_party("bvh/cmu_131_01_start_walk_stop.bvh")),
            "--armature",
            s(&armature("dog.toml")),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    {
        use std::io::BufRead;
        let mut first = String::new();
        std::io::BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        assert!(first.starts_with("{\"t\":"), "{first}");
        // The pipe closes here.
    }
    let o = child.wait_with_output().unwrap();
    assert!(quiet_end(&o.status), "{:?}: {}", o.status, stderr(&o));
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
}

/// What people expect of a Unix tool: completions bash can use, a man page groff renders, and
/// `rigmap ports` saying which port is which.
#[test]
fn completions_man_page_and_ports() {
    let o = rigmap(&["completions", "bash"]);
    assert!(o.status.success());
    let tmp = scratch("unix");
    let dir = tmp.path();
    let script = dir.join("rigmap.bash");
    std::fs::write(&script, &o.stdout).unwrap();
    if let Some(bash) = peer("bash", "apt-get install bash") {
        let o = Command::new(bash)
            .arg("-c")
            .arg(format!(
                "source {}; COMP_WORDS=(rigmap po); COMP_CWORD=1; _rigmap rigmap po rigmap; echo \"${{COMPREPLY[@]}}\"",
                script.display()
            ))
            .output()
            .unwrap();
        assert_eq!(stdout(&o).trim(), "ports", "{}", stderr(&o));
    }
    let o = rigmap(&["manpage"]);
    assert!(o.status.success());
    let page = dir.join("rigmap.1");
    std::fs::write(&page, &o.stdout).unwrap();
    if let Some(groff) = peer("groff", "apt-get install groff-base") {
        let o = Command::new(groff)
            .args(["-k", "-man", "-Tutf8", "-ww"])
            .arg(&page)
            .output()
            .unwrap();
        let text = stdout(&o);
        assert!(
            o.status.success() && stderr(&o).is_empty(),
            "{}",
            stderr(&o)
        );
        for sub in ["run", "check", "doctor", "map", "ports", "servo"] {
            assert!(
                text.contains(&format!("rigmap-{sub}(1)")) || text.contains(sub),
                "{sub}: {text}"
            );
        }
    }
    // A Maestro's two ports and an FTDI adapter, laid out as Linux's sysfs has them.
    let sys = dir.join("sys");
    let usb = sys.join("devices/usb1");
    let device = |name: &str, vendor: &str, product: &str| {
        let d = usb.join(name);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("idVendor"), vendor).unwrap();
        std::fs::write(d.join("idProduct"), product).unwrap();
    };
    device("1-1", "1ffb\n", "008a\n");
    std::fs::write(usb.join("1-1/serial"), "00123456\n").unwrap();
    device("1-2", "0403\n", "6001\n");
    let class = sys.join("class/tty");
    for (tty, iface, n) in [
        ("ttyACM0", "1-1/1-1:1.0", "00"),
        ("ttyACM1", "1-1/1-1:1.2", "02"),
        ("ttyUSB0", "1-2/1-2:1.0", "00"),
    ] {
        let d = usb.join(iface);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("bInterfaceNumber"), n).unwrap();
        std::fs::create_dir_all(class.join(tty)).unwrap();
        std::os::unix::fs::symlink(&d, class.join(tty).join("device")).unwrap();
    }
    let by_id = dir.join("by-id");
    std::fs::create_dir_all(&by_id).unwrap();
    std::os::unix::fs::symlink(
        "../../ttyACM0",
        by_id.join("usb-Pololu_Mini_Maestro_00123456-if00"),
    )
    .unwrap();
    let o = rigmap(&["ports", "--sysfs-tty", s(&class), "--by-id", s(&by_id)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("/dev/ttyACM0  usb 1ffb:008a serial 00123456 interface 00"),
        "{out}"
    );
    assert!(
        out.contains("Pololu Mini Maestro 12, command port: controller = \"maestro\""),
        "{out}"
    );
    assert!(
        out.contains(&format!(
            "port = {:?}",
            by_id
                .join("usb-Pololu_Mini_Maestro_00123456-if00")
                .display()
                .to_string()
        )),
        "{out}"
    );
    assert!(out.contains("its TTL port"), "{out}");
    assert!(
        out.contains("ssc32") && out.contains("usb = \"0403:6001\""),
        "{out}"
    );
}

#[test]
fn check_says_at_what_resolution_rigmaps_tracker_works() {
    let tmp = scratch("tracker-resolution");
    let dir = tmp.path();
    let lamp = s(&armature("lamp.toml")).to_string();
    let desk = root().join("tests/data/depth/fakenect_desk");
    for (source, says) in [
        (
            "kind = \"kinect\"\ndriver = \"freenect\"".to_string(),
            "tracker = \"rigmap\", tracker_resolution = \"full\"",
        ),
        (
            "kind = \"kinect\"\ndriver = \"freenect\"\ntracker_resolution = \"half\"".to_string(),
            "tracker = \"rigmap\", tracker_resolution = \"half\"",
        ),
        (
            format!(
                "kind = \"replay\"\nfile = {:?}\ntracker_resolution = \"half\"",
                s(&desk)
            ),
            "loop = true, tracker = \"rigmap\", tracker_resolution = \"half\", follow = \"first\"",
        ),
    ] {
        let cfg = dir.join("rigmap.toml");
        std::fs::write(
            &cfg,
            format!("[armature]\nfile = {lamp:?}\n[source]\n{source}\n"),
        )
        .unwrap();
        let o = rigmap(&["check", "--config", s(&cfg)]);
        assert!(o.status.success(), "{source}: {}", stderr(&o));
        assert!(stdout(&o).contains(says), "{source}: {}", stdout(&o));
    }
}
