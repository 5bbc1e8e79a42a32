//! Face shapes: the mouth, jaw and (optionally) nose landmarks of one 25 fps video frame.
//!
//! Points use iBUG-68 numbering. A [`FaceShape`] holds the 27 points the model animates: the
//! mouth 48-67 (outer lip 48-59, inner lip 60-67) followed by the jaw around the chin 5-11.
//! Coordinates: x to the right, y down, unit = distance between the outer eye corners.

pub mod avatar;

use serde::{Deserialize, Serialize};

/// Face frames per second (PAL video, as in the paper).
pub const FACE_FPS: u32 = 25;
/// Duration of one face frame in milliseconds.
pub const FACE_FRAME_MS: u32 = 40;
/// iBUG numbers of the animated points, in storage order.
pub const SHAPE_POINT_IDS: [u8; SHAPE_POINTS] = [
    48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 5, 6, 7, 8, 9,
    10, 11,
];
/// Number of animated points.
pub const SHAPE_POINTS: usize = 27;
/// Number of coordinates in a shape (x, y per point).
pub const SHAPE_DIMS: usize = 2 * SHAPE_POINTS;

/// One face shape: 27 landmarks as interleaved (x, y) pairs in [`SHAPE_POINT_IDS`] order.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceShape {
    /// Interleaved coordinates `x48, y48, x49, y49, ..., x11, y11`.
    #[serde(with = "serde_big_array")]
    pub xy: [f32; SHAPE_DIMS],
}

impl Default for FaceShape {
    fn default() -> Self {
        Self {
            xy: [0.0; SHAPE_DIMS],
        }
    }
}

/// Storage slot of an iBUG point in a [`FaceShape`], if the shape holds it.
pub fn slot_of(ibug: u8) -> Option<usize> {
    SHAPE_POINT_IDS.iter().position(|&id| id == ibug)
}

impl FaceShape {
    /// The (x, y) of an iBUG point, if the shape holds it.
    pub fn point(&self, ibug: u8) -> Option<(f32, f32)> {
        slot_of(ibug).map(|s| (self.xy[2 * s], self.xy[2 * s + 1]))
    }

    fn coord(&self, ibug: u8, axis: usize) -> f32 {
        // Only called with ids from SHAPE_POINT_IDS, so the slot always exists.
        let slot = slot_of(ibug).unwrap_or(0);
        self.xy[2 * slot + axis]
    }

    /// Inner lip opening at the midline, `y66 - y62` (negative when the lips press together).
    pub fn lip_height(&self) -> f32 {
        self.coord(66, 1) - self.coord(62, 1)
    }

    /// Mouth width between the outer corners, `x54 - x48`.
    pub fn lip_width(&self) -> f32 {
        self.coord(54, 0) - self.coord(48, 0)
    }

    /// Squared Euclidean distance between two shapes over all coordinates.
    pub fn distance_sq(&self, other: &FaceShape) -> f32 {
        self.xy
            .iter()
            .zip(other.xy.iter())
            .map(|(a, b)| (a - b) * (a - b))
            .sum()
    }

    /// Moves every point by (dx, dy).
    pub fn translate(&mut self, dx: f32, dy: f32) {
        for p in self.xy.chunks_exact_mut(2) {
            p[0] += dx;
            p[1] += dy;
        }
    }

    /// Weighted blend `self * (1 - t) + other * t`.
    pub fn lerp(&self, other: &FaceShape, t: f32) -> FaceShape {
        let mut out = *self;
        for (o, b) in out.xy.iter_mut().zip(other.xy.iter()) {
            *o += (b - *o) * t;
        }
        out
    }

    /// True when every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.xy.iter().all(|v| v.is_finite())
    }
}

/// serde support for the 54-element array (serde derives arrays only up to 32).
mod serde_big_array {
    use super::SHAPE_DIMS;
    use serde::de::{Error, SeqAccess, Visitor};
    use serde::ser::SerializeTuple;
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[f32; SHAPE_DIMS], s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(SHAPE_DIMS)?;
        for x in v {
            t.serialize_element(x)?;
        }
        t.end()
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f32; SHAPE_DIMS], D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = [f32; SHAPE_DIMS];
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "{SHAPE_DIMS} coordinates")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut out = [0.0f32; SHAPE_DIMS];
                for (i, o) in out.iter_mut().enumerate() {
                    *o = seq
                        .next_element()?
                        .ok_or_else(|| A::Error::invalid_length(i, &self))?;
                }
                Ok(out)
            }
        }
        d.deserialize_tuple(SHAPE_DIMS, V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lip_measures_use_ibug_points() {
        let mut s = FaceShape::default();
        let i62 = slot_of(62).expect("animated point");
        let i66 = slot_of(66).expect("animated point");
        s.xy[2 * i62 + 1] = 0.10;
        s.xy[2 * i66 + 1] = 0.25;
        let i48 = slot_of(48).expect("animated point");
        let i54 = slot_of(54).expect("animated point");
        s.xy[2 * i48] = -0.2;
        s.xy[2 * i54] = 0.3;
        assert!((s.lip_height() - 0.15).abs() < 1e-6);
        assert!((s.lip_width() - 0.5).abs() < 1e-6);
    }

    #[test]
    fn postcard_round_trip() {
        let mut s = FaceShape::default();
        for (i, v) in s.xy.iter_mut().enumerate() {
            *v = i as f32 * 0.5;
        }
        let bytes = postcard::to_allocvec(&s).expect("serialises");
        let back: FaceShape = postcard::from_bytes(&bytes).expect("deserialises");
        assert_eq!(s, back);
    }
}
