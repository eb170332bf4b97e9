//! Per-bone options (`[retarget.bone."NAME"]`), applied to a driven bone's local rotation after
//! the transfer, in this order:
//!
//! 1. `axes = "x,-z,y"`: which input axis each output axis takes, with sign, as a rotation
//!    vector (output X turns as the input's X, output Y as minus the input's Z, output Z as
//!    the input's Y). For a puppet whose bones are rolled differently from the performer's.
//! 2. `scale = 1.0`: the rotation's angle times this.
//! 3. `offset_deg = [x, y, z]`: added to the Euler angles (a trim).
//! 4. `remap_deg = { x = [from, to] }`: the performer's range on that axis (as `rigmap
//!    retarget` reports it) mapped linearly onto the bone's `limits_deg` on the axis, clamped:
//!    the paper's "kinetic mapping", how far and not only which bone. Needs limits on the axis.
//! 5. `clamp = true` (the default): locked axes held at 0 and limited axes kept within their
//!    limits.
//!
//! Steps 3–5 work on Euler angles in the bone's order (`euler`, default `XYZ`, Blender's).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::armature::{AxisMotion, Motion};
use crate::rotation::euler::{EulerOrder, from_euler_deg, to_euler_deg};

/// Validated options for one bone.
#[derive(Debug, Clone, PartialEq)]
pub struct BoneOptions {
    /// Signed permutation: output rotation vector = `axes × input`.
    pub axes: Matrix3<f64>,
    pub scale: f64,
    pub offset_deg: [f64; 3],
    pub remap_deg: [Option<(f64, f64)>; 3],
    pub clamp: bool,
    pub euler: EulerOrder,
}

impl Default for BoneOptions {
    fn default() -> BoneOptions {
        BoneOptions {
            axes: Matrix3::identity(),
            scale: 1.0,
            offset_deg: [0.0; 3],
            remap_deg: [None; 3],
            clamp: true,
            euler: EulerOrder::Xyz,
        }
    }
}

/// Why an axes spec (`"x,-z,y"`) is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AxesError {
    #[error("expected three axes such as \"x,-z,y\"")]
    NotThree,
    #[error("{0:?} is not an axis (x, y, z, each with an optional -)")]
    NotAnAxis(String),
    #[error("axis {0} is used twice")]
    Twice(String),
}

/// Parses `"x,-z,y"` into a signed permutation matrix.
pub fn parse_axes(spec: &str) -> Result<Matrix3<f64>, AxesError> {
    let parts: Vec<&str> = spec.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(AxesError::NotThree);
    }
    let mut m = Matrix3::zeros();
    let mut used = [false; 3];
    for (row, p) in parts.iter().enumerate() {
        let (sign, axis) = match p.strip_prefix('-') {
            Some(a) => (-1.0, a),
            None => (1.0, p.strip_prefix('+').unwrap_or(p)),
        };
        let col = match axis.to_ascii_lowercase().as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return Err(AxesError::NotAnAxis(p.to_string())),
        };
        if used[col] {
            return Err(AxesError::Twice(axis.to_string()));
        }
        used[col] = true;
        m[(row, col)] = sign;
    }
    Ok(m)
}

/// Maps `v` from `[from.0, from.1]` onto `[to.0, to.1]`, clamped: monotonic, and never
/// outside the target range.
pub fn remap(v: f64, from: (f64, f64), to: (f64, f64)) -> f64 {
    let (a, b) = from;
    let t = if (b - a).abs() > 1e-12 {
        ((v - a) / (b - a)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let t = if t.is_finite() { t } else { 0.5 };
    to.0 + t * (to.1 - to.0)
}

impl BoneOptions {
    /// Whether the options leave a rotation as it is, so the Euler round trip can be skipped.
    fn euler_work(&self, motion: &Motion) -> bool {
        self.offset_deg != [0.0; 3]
            || self.remap_deg.iter().any(Option::is_some)
            || (self.clamp
                && motion
                    .rotation
                    .iter()
                    .any(|a| !matches!(a, AxisMotion::Free)))
    }

    /// Applies the options to a local rotation.
    pub fn apply(&self, q: UnitQuaternion<f64>, motion: &Motion) -> UnitQuaternion<f64> {
        let mut q = q;
        if self.axes != Matrix3::identity() || self.scale != 1.0 {
            let r: Vector3<f64> = q.scaled_axis();
            q = UnitQuaternion::from_scaled_axis(self.axes * r * self.scale);
        }
        if !self.euler_work(motion) {
            return q;
        }
        let mut e = to_euler_deg(&q, self.euler);
        for (k, angle) in e.iter_mut().enumerate() {
            *angle += self.offset_deg[k];
            match motion.rotation[k] {
                AxisMotion::Limited { min_deg, max_deg } => {
                    if let Some(from) = self.remap_deg[k] {
                        *angle = remap(*angle, from, (min_deg, max_deg));
                    }
                    if self.clamp {
                        *angle = angle.clamp(min_deg, max_deg);
                    }
                }
                AxisMotion::Locked if self.clamp => *angle = 0.0,
                _ => {}
            }
        }
        from_euler_deg(e, self.euler)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_to_signed_permutations() {
        let m = parse_axes("x,-z,y").unwrap();
        assert_eq!(
            m * Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(1.0, -3.0, 2.0)
        );
        assert!(parse_axes("x,x,y").is_err());
        assert!(parse_axes("x,y").is_err());
        assert!(parse_axes("x,y,w").is_err());
    }

    #[test]
    fn remap_is_monotonic_and_bounded() {
        let from = (-30.0, 120.0);
        let to = (-45.0, 45.0);
        let mut last = f64::NEG_INFINITY;
        for i in -400..=400 {
            let v = remap(i as f64, from, to);
            assert!((to.0..=to.1).contains(&v));
            assert!(v >= last);
            last = v;
        }
        // Reversed ranges map the other way round, still inside.
        assert_eq!(remap(120.0, from, (45.0, -45.0)), -45.0);
        assert!((-45.0..=45.0).contains(&remap(f64::NAN, from, to)));
    }

    #[test]
    fn limits_and_locks_hold() {
        let motion = Motion {
            rotation: [
                AxisMotion::Limited {
                    min_deg: -10.0,
                    max_deg: 30.0,
                },
                AxisMotion::Locked,
                AxisMotion::Free,
            ],
            translate: false,
            inferred: false,
        };
        let o = BoneOptions::default();
        let q = from_euler_deg([80.0, 40.0, 20.0], EulerOrder::Xyz);
        let e = to_euler_deg(&o.apply(q, &motion), EulerOrder::Xyz);
        assert!((e[0] - 30.0).abs() < 1e-9 && e[1].abs() < 1e-9, "{e:?}");
        // Without limits or options, the rotation passes unchanged.
        let free = Motion::free();
        assert!(o.apply(q, &free).angle_to(&q) < 1e-12);
    }

    #[test]
    fn scale_and_swaps_act_on_the_rotation_vector() {
        let o = BoneOptions {
            axes: parse_axes("y,x,z").unwrap(),
            scale: 0.5,
            ..BoneOptions::default()
        };
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(1.0, 0.0, 0.0));
        let out = o.apply(q, &Motion::free());
        assert!((out.scaled_axis() - Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-12);
    }
}
