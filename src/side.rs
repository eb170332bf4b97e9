//! Sides of bones: the performer's own left and right, and how rigmap reads a side from a
//! bone name.
//!
//! The paper reads Blender's `.L`/`.R` suffixes. Real rigs spell sides in many more ways, so
//! [`side_from_name`] accepts every convention rigs use: `.L`/`.R`, `_L`/`_R`,
//! `-L`/`-R`, lower-case `.l`/`.r`, `Left`/`Right` (or `left`/`right`) anywhere in the name
//! (`b_LeftUpperArm_09`, `mixamorig:LeftArm`), `L_`/`R_` and `L.`/`R.` prefixes, and any of
//! these followed by numbers (`ear.L.001`, `f_palm.01.L`, `leg_joint_L_1`). `.T`, `.B`, `.Top`,
//! `.Bot` and `.C` mark top, bottom and centre, not sides. This module keeps no state.

use serde::Serialize;

/// A side of the body, from the performer's (or the character's) own point of view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Side {
    #[serde(rename = "L")]
    Left,
    #[serde(rename = "R")]
    Right,
}

impl Side {
    /// The other side.
    pub fn mirror(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// `L` or `R`, as Blender writes it.
    pub fn letter(self) -> &'static str {
        match self {
            Side::Left => "L",
            Side::Right => "R",
        }
    }
}

/// Characters that separate the words of a bone name.
fn is_separator(c: char) -> bool {
    matches!(c, '.' | '_' | '-' | ' ' | ':' | '|')
}

/// The side a bone name declares, if any.
///
/// A side is either a whole word `Left`/`Right` (any case, also glued to the next word in
/// CamelCase, as in `LeftUpperArm`), or a single letter `L`/`R`/`l`/`r` standing as a word of
/// its own: between separators, at the start followed by a separator, or at the end. Only
/// digits and separators may follow a side letter at the end of a name (`ear.L.001`). Where a
/// name holds several candidates, the last one wins (`L_arm.R` is unusual, but Blender's
/// suffix is the convention users most often rely on).
pub fn side_from_name(name: &str) -> Option<Side> {
    let words = words(name);
    let mut found = None;
    for (i, word) in words.iter().enumerate() {
        let w = word.text;
        let side = match w {
            "L" | "l" => Some(Side::Left),
            "R" | "r" => Some(Side::Right),
            _ => word_side(w),
        };
        let Some(side) = side else { continue };
        if w.len() == 1 {
            // A single letter counts as a side only as the first word (a prefix such as
            // `L_hand`) or as a suffix followed by nothing but numbers (`hand.L`,
            // `ear.L.001`, `leg_joint_L_1`). In the middle of a name a lone letter is as
            // likely an abbreviation as a side.
            let prefix = i == 0 && words.len() > 1;
            let suffix = words[i + 1..]
                .iter()
                .all(|w| w.text.chars().all(|c| c.is_ascii_digit()));
            if !(prefix || suffix) {
                continue;
            }
        }
        found = Some(side);
    }
    found
}

/// `Left`/`Right` (any case) at the start of a word, followed by nothing or by an upper-case
/// letter or a digit (CamelCase: `LeftArm`, `RightHand2`).
fn word_side(w: &str) -> Option<Side> {
    for (key, side) in [("left", Side::Left), ("right", Side::Right)] {
        // On bytes: a name may start with any character, and only an ASCII match makes
        // `key.len()` a character boundary.
        if w.len() >= key.len() && w.as_bytes()[..key.len()].eq_ignore_ascii_case(key.as_bytes()) {
            let rest = &w[key.len()..];
            match rest.chars().next() {
                None => return Some(side),
                Some(c) if c.is_ascii_uppercase() || c.is_ascii_digit() => return Some(side),
                // `Leftover`, `righteous`: not a side.
                Some(_) => {}
            }
        }
    }
    None
}

struct Word<'a> {
    text: &'a str,
}

/// Splits a name at separators, and also before the `Left`/`Right` inside CamelCase names
/// (`b_LeftUpperArm_09` → `b`, `LeftUpperArm`, `09`; `mixamorig:LeftArm` → `mixamorig`,
/// `LeftArm`).
fn words(name: &str) -> Vec<Word<'_>> {
    let mut out = Vec::new();
    for part in name.split(is_separator).filter(|p| !p.is_empty()) {
        // Find CamelCase `Left`/`Right` that does not start the part: `UpperLeftArm`.
        let mut start = 0;
        let bytes = part.as_bytes();
        let mut i = 1;
        while i < bytes.len() {
            // Byte offsets: `Left`/`Right` are ASCII, so they can only start where a character
            // does, and the comparison is on bytes (a name may hold any UTF-8).
            let rest = &bytes[i..];
            let camel = (rest.starts_with(b"Left") || rest.starts_with(b"Right"))
                && bytes[i - 1].is_ascii_lowercase();
            if camel {
                out.push(Word {
                    text: &part[start..i],
                });
                start = i;
            }
            i += 1;
        }
        out.push(Word {
            text: &part[start..],
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn side(name: &str) -> Option<&'static str> {
        side_from_name(name).map(Side::letter)
    }

    #[test]
    fn names_in_any_script_never_split_inside_a_character() {
        for name in [
            "\u{feff}arm",
            "a\u{feff}rm",
            "bras_gauche_é",
            "ЛевоеLeftArm",
            "脚Right",
        ] {
            let _ = side_from_name(name);
        }
        assert_eq!(side_from_name("épauleLeftArm"), Some(Side::Left));
    }

    #[test]
    fn blender_suffixes() {
        assert_eq!(side("upper_arm.L"), Some("L"));
        assert_eq!(side("upper_arm.R"), Some("R"));
        assert_eq!(side("hand.l"), Some("L"));
        assert_eq!(side("hand.r"), Some("R"));
        assert_eq!(side("thigh_L"), Some("L"));
        assert_eq!(side("thigh-R"), Some("R"));
    }

    #[test]
    fn suffixes_followed_by_numbers() {
        assert_eq!(side("ear.L.001"), Some("L"));
        assert_eq!(side("f_palm.01.L"), Some("L"));
        assert_eq!(side("leg_joint_R_1"), Some("R"));
        assert_eq!(side("Skeleton_arm_joint_L__4_"), Some("L"));
        assert_eq!(side("Skeleton_arm_joint_R"), Some("R"));
        assert_eq!(side("front_leg.R.002"), Some("R"));
    }

    #[test]
    fn prefixes() {
        assert_eq!(side("L_hand"), Some("L"));
        assert_eq!(side("R_foot"), Some("R"));
        assert_eq!(side("L.clavicle"), Some("L"));
    }

    #[test]
    fn words_anywhere() {
        assert_eq!(side("b_LeftUpperArm_09"), Some("L"));
        assert_eq!(side("mixamorig:LeftArm"), Some("L"));
        assert_eq!(side("mixamorig:RightHandIndex1"), Some("R"));
        assert_eq!(side("UpperRightWing"), Some("R"));
        assert_eq!(side("left_eye"), Some("L"));
        assert_eq!(side("Right"), Some("R"));
        assert_eq!(side("LeftArm2"), Some("L"));
    }

    #[test]
    fn not_sides() {
        for name in [
            "spine",
            "spine.001",
            "lip.T",
            "lip.B",
            "lid.Top",
            "lid.Bot",
            "nose.C",
            "Leftover",
            "righteous",
            "Lamp",
            "Root",
            "torso_joint_3",
            "tail.001",
            "a_l_b",
        ] {
            assert_eq!(side(name), None, "{name}");
        }
    }

    #[test]
    fn centre_marks_combined_with_sides() {
        // Rigify face bones: `lip.T.L` is the left half of the top lip.
        assert_eq!(side("lip.T.L"), Some("L"));
        assert_eq!(side("lid.B.R.002"), Some("R"));
    }

    #[test]
    fn mirror() {
        assert_eq!(Side::Left.mirror(), Side::Right);
        assert_eq!(Side::Right.mirror(), Side::Left);
    }
}
