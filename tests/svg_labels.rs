//! `rigmap map --svg`: every name legible, and never on another name or on a bone. The layout
//! is checked geometrically on the paper's characters, third-party glTF rigs and crowded
//! synthetic creatures; then the pictures are rendered by two renderers (cairosvg, librsvg)
//! and each label is looked for where the layout put it (tests/peers/svg_render.py).

mod common;

use std::path::Path;
use std::process::Command;

use common::*;
use rigmap::armature::{Armature, synthetic};
use rigmap::mapping::svg::{self, BONE_RADIUS, Layout};
use rigmap::mapping::{Choices, Mapping, MappingSettings, map};
use rigmap::skeleton::Profile;

fn mapped(arm: &Armature) -> Mapping {
    map(
        arm,
        Profile::KinectV1.skeleton(),
        &MappingSettings::default(),
        &Choices::default(),
    )
}

fn rigs() -> Vec<(String, Armature)> {
    let mut rigs: Vec<(String, Armature)> = ["dog.toml", "fish.toml", "lamp.toml"]
        .iter()
        .map(|f| (f.to_string(), Armature::load(&armature(f), None).unwrap()))
        .collect();
    for f in ["gltf/RiggedFigure.glb", "gltf/CesiumMan.glb"] {
        let path = third_party(f);
        rigs.push((f.to_string(), Armature::load(&path, None).unwrap()));
    }
    for n in [60, 300] {
        rigs.push((format!("creature-{n}"), synthetic::creature(n, 11)));
    }
    rigs
}

/// No label on another, none within a bone's drawn width of any bone, each inside its panel.
fn assert_clear(name: &str, lay: &Layout) {
    for (k, a) in lay.labels.iter().enumerate() {
        let panel = &lay.panels[a.panel];
        assert_eq!(a.panel, usize::from(lay.labelled[k] >= 19), "{name}");
        let r = a.rect;
        assert!(
            r.x0 >= panel.x0 && r.x1 <= panel.x1 && r.y0 >= panel.y0 && r.y1 <= panel.y1,
            "{name}: {:?} leaves its panel: {r:?}",
            a.text
        );
        for b in &lay.labels[k + 1..] {
            assert!(
                !a.rect.intersects(&b.rect),
                "{name}: {:?} and {:?} overlap",
                a.text,
                b.text
            );
        }
        for (j, s) in lay.bones.iter().enumerate() {
            let d = a.rect.distance_to_segment(s.from, s.to);
            assert!(
                d > BONE_RADIUS,
                "{name}: {:?} is {d:.1} px from bone {j}",
                a.text
            );
        }
    }
}

#[test]
fn labels_never_overlap_a_label_or_a_bone() {
    for (name, arm) in rigs() {
        let m = mapped(&arm);
        let lay = svg::layout(&m);
        assert_eq!(lay.bones.len(), 19 + arm.bones.len(), "{name}");
        assert_clear(&name, &lay);
        // Rigs a person draws by hand have room for every name.
        if arm.bones.len() <= 60 && !name.starts_with("creature") {
            assert_eq!(lay.labels.len(), lay.bones.len(), "{name}: names left out");
        } else {
            // A crowded armature: the performer is still named in full, and as many of the
            // armature's bones as have room.
            let human = lay.labelled.iter().filter(|&&k| k < 19).count();
            assert_eq!(human, 19, "{name}");
            assert!(
                lay.labels.len() > 19 + 10,
                "{name}: {} named",
                lay.labels.len()
            );
        }
        let picture = svg::to_svg(&m, &name);
        for l in &lay.labels {
            let text = l.text.replace('&', "&amp;").replace('<', "&lt;");
            assert!(
                picture.contains(&format!(">{text}</text>")),
                "{name}: {text}"
            );
        }
    }
}

#[test]
fn labels_are_legible_where_the_layout_put_them_in_two_renderers() {
    let Some(rsvg) = peer("rsvg-convert", "apt-get install librsvg2-bin") else {
        return;
    };
    let Some(python) = python_with(
        "cairosvg, PIL",
        "apt-get install python3-cairosvg python3-pil",
    ) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("rigmap-svg-labels-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, arm) in rigs().into_iter().filter(|(n, _)| n != "creature-300") {
        let m = mapped(&arm);
        let lay = svg::layout(&m);
        let stem = name.replace('/', "_");
        let picture = dir.join(format!("{stem}.svg"));
        std::fs::write(&picture, svg::to_svg(&m, &name)).unwrap();
        let boxes: Vec<serde_json::Value> = lay
            .labels
            .iter()
            .map(|l| {
                serde_json::json!({"text": l.text, "x0": l.rect.x0, "y0": l.rect.y0,
                                   "x1": l.rect.x1, "y1": l.rect.y1})
            })
            .collect();
        let boxes_file = dir.join(format!("{stem}.json"));
        std::fs::write(&boxes_file, serde_json::to_string(&boxes).unwrap()).unwrap();
        let o = Command::new(&python)
            .arg(root().join("tests/peers/svg_render.py"))
            .args([&picture, &boxes_file, Path::new(&rsvg)])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}:\n{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
    }
    std::fs::remove_dir_all(dir).ok();
}
