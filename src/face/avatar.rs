//! Avatar weights derived from one face shape: the 15 Oculus/Meta visemes, the ARKit blend
//! shapes a 2D mouth and jaw determine, and the five VRM 1.0 mouth expressions.
//!
//! Nothing here is a second engine: every weight is a function of the synthesised shape. The
//! shape is reduced to five measures of its geometry (lip opening, jaw drop, mouth width and the
//! two lips' visible thicknesses). Each measure is taken relative to the model's neutral face (its
//! silence shape), less what the lip opening predicts for it (a line fitted to the model's
//! shapes), and divided by how far the model's own face shapes move from it in that direction
//! (the 95th percentile of their deviations), so 0 is "as at rest" and 1 is "as far as
//! this speaker's model goes" whatever the corpus, camera distance or face size. The blend shapes
//! read those normalised measures directly; the visemes compare them with a prototype per viseme;
//! the VRM expressions fold the visemes. `docs/avatars.md` has the tables.

use super::FaceShape;

/// The Oculus/Meta viseme names, in output order.
pub const VISEMES: [&str; 15] = [
    "sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "I", "O", "U",
];

/// The ARKit blend shapes the mouth and jaw of a 2D shape determine, in output order. The
/// Left/Right pair carries the same value (the mapping is symmetric). Smile, lower-lip-down and
/// upper-lip-up are not among them: they need the corners' and lips' height against a fixed
/// point of the face, which the shape lacks (docs/avatars.md).
pub const BLENDSHAPES: [&str; 8] = [
    "jawOpen",
    "mouthClose",
    "mouthFunnel",
    "mouthPucker",
    "mouthStretchLeft",
    "mouthStretchRight",
    "mouthRollLower",
    "mouthRollUpper",
];

/// The VRM 1.0 mouth (lip-sync) expression names, in output order.
pub const VRM_EXPRESSIONS: [&str; 5] = ["aa", "ih", "ou", "ee", "oh"];

/// Numbers in [`AvatarWeights::to_flat`]: visemes, then blend shapes, then VRM expressions.
pub const AVATAR_WEIGHTS: usize = VISEMES.len() + BLENDSHAPES.len() + VRM_EXPRESSIONS.len();

/// The model shape at this percentile of a measure's deviation from neutral maps to weight 1.
const RANGE_PERCENTILE: f32 = 0.95;

/// A direction in which fewer than this fraction of the model's shapes move away from neutral by
/// more than a tenth of the lip-opening range is one the model does not animate: its weight
/// stays 0 instead of amplifying noise.
const MIN_MOVING_FRACTION: f32 = 0.05;

/// Activity (largest normalised measure, see [`AvatarRig::visemes`]) at which `sil` reaches 0.
const FULL_ACTIVITY: f32 = 0.25;

/// Width of the viseme kernel in normalised measure units.
const VISEME_SIGMA: f32 = 0.2;

/// The geometric measures of a shape, in eye-corner units (y down).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Measure {
    /// Inner lip opening at the midline, y66 - y62.
    Opening,
    /// Chin (8) below the top of the upper lip (mean of 50-52).
    Jaw,
    /// Mouth width between the outer corners, x54 - x48.
    Width,
    /// Visible lower-lip thickness, y57 - y66.
    LowerLip,
    /// Visible upper-lip thickness, y62 - (top of the upper lip).
    UpperLip,
}

const MEASURES: usize = 5;

fn measures(s: &FaceShape) -> [f32; MEASURES] {
    // Every id below is in SHAPE_POINT_IDS, so the lookups never miss.
    let x = |id: u8| s.point(id).map_or(0.0, |p| p.0);
    let y = |id: u8| s.point(id).map_or(0.0, |p| p.1);
    let upper_top = (y(50) + y(51) + y(52)) / 3.0;
    let mut m = [0.0; MEASURES];
    m[Measure::Opening as usize] = y(66) - y(62);
    m[Measure::Jaw as usize] = y(8) - upper_top;
    m[Measure::Width as usize] = x(54) - x(48);
    m[Measure::LowerLip as usize] = y(57) - y(66);
    m[Measure::UpperLip as usize] = y(62) - upper_top;
    m
}

/// Weights of one face for the three avatar conventions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AvatarWeights {
    /// [`VISEMES`] order; each in 0..1, summing to 1.
    pub visemes: [f32; 15],
    /// [`BLENDSHAPES`] order; each in 0..1.
    pub blendshapes: [f32; 8],
    /// [`VRM_EXPRESSIONS`] order; each in 0..1, summing to at most 1.
    pub vrm: [f32; 5],
}

impl AvatarWeights {
    /// All weights in one array: visemes, blend shapes, VRM expressions.
    pub fn to_flat(&self) -> [f32; AVATAR_WEIGHTS] {
        let mut out = [0.0; AVATAR_WEIGHTS];
        let (v, rest) = out.split_at_mut(VISEMES.len());
        let (b, r) = rest.split_at_mut(BLENDSHAPES.len());
        v.copy_from_slice(&self.visemes);
        b.copy_from_slice(&self.blendshapes);
        r.copy_from_slice(&self.vrm);
        out
    }
}

/// Normalised measures of a face (each 0..1): what the blend shapes and visemes read.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Articulation {
    open: f32,
    jaw: f32,
    narrow: f32,
    wide: f32,
    lower_roll: f32,
    upper_roll: f32,
}

/// A speech viseme's look in (opening, width = wide - narrow, lower-lip roll, lip press).
struct Prototype {
    open: f32,
    width: f32,
    roll: f32,
    press: f32,
    /// What the viseme shows on a VRM face: weights of aa, ih, ou, ee, oh.
    vrm: [f32; 5],
}

const fn proto(open: f32, width: f32, roll: f32, press: f32, vrm: [f32; 5]) -> Prototype {
    Prototype {
        open,
        width,
        roll,
        press,
        vrm,
    }
}

/// Prototypes of PP .. U ([`VISEMES`] without `sil`), documented in docs/avatars.md. The VRM
/// fold of a consonant is the vowel expression its mouth resembles, at its opening relative to
/// that vowel's.
const PROTOTYPES: [Prototype; 14] = [
    proto(0.0, 0.0, 0.2, 1.0, [0.0, 0.0, 0.0, 0.0, 0.0]), // PP: lips pressed, jaw a little down
    proto(0.1, 0.0, 1.0, 0.0, [0.0, 0.1, 0.0, 0.0, 0.0]), // FF: lower lip tucked under the teeth
    proto(0.25, 0.0, 0.4, 0.0, [0.25, 0.0, 0.0, 0.0, 0.0]), // TH: slightly open, lower lip thin
    proto(0.3, 0.1, 0.0, 0.0, [0.2, 0.1, 0.0, 0.0, 0.0]), // DD: slightly open
    proto(0.45, 0.0, 0.0, 0.0, [0.45, 0.0, 0.0, 0.0, 0.0]), // kk: half open
    proto(0.25, -0.5, 0.0, 0.0, [0.0, 0.0, 0.5, 0.0, 0.0]), // CH: lips forward, small opening
    proto(0.12, 0.35, 0.0, 0.0, [0.0, 0.4, 0.0, 0.0, 0.0]), // SS: teeth together, lips spread
    proto(0.2, 0.0, 0.0, 0.2, [0.2, 0.0, 0.0, 0.0, 0.0]), // nn: slightly open
    proto(0.3, -0.35, 0.0, 0.0, [0.0, 0.0, 0.3, 0.0, 0.2]), // RR: slightly rounded
    proto(1.0, 0.1, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0, 0.0]), // aa: wide open
    proto(0.6, 0.5, 0.0, 0.0, [0.0, 0.0, 0.0, 1.0, 0.0]), // E: mid open, spread
    proto(0.35, 0.8, 0.0, 0.0, [0.0, 1.0, 0.0, 0.0, 0.0]), // I: slightly open, wide
    proto(0.7, -0.6, 0.0, 0.0, [0.0, 0.0, 0.0, 0.0, 1.0]), // O: open and rounded
    proto(0.2, -1.0, 0.0, 0.0, [0.0, 0.0, 1.0, 0.0, 0.0]), // U: rounded, nearly closed
];

/// The neutral face and the ranges of one model, which turn a shape into avatar weights.
#[derive(Clone, Debug, PartialEq)]
pub struct AvatarRig {
    neutral: [f32; MEASURES],
    /// Per measure: how much it changes per unit of lip opening across the model's shapes (0 for
    /// the opening and the jaw themselves), so the others read what the opening does not explain.
    slope: [f32; MEASURES],
    /// Per measure: the deviation above neutral that maps to 1 (0: the model never moves so).
    rise: [f32; MEASURES],
    /// Per measure: the deviation below neutral that maps to 1 (0: the model never moves so).
    fall: [f32; MEASURES],
}

fn percentile(values: &mut [f32], p: f32) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f32::total_cmp);
    values[((values.len() - 1) as f32 * p).round() as usize]
}

impl AvatarRig {
    /// A rig from the model's neutral (closed, silent) face and its face shapes (states and
    /// sequence frames). Non-finite shapes are skipped.
    pub fn new<'a>(neutral: &FaceShape, shapes: impl IntoIterator<Item = &'a FaceShape>) -> Self {
        let neutral = measures(neutral);
        let raw: Vec<[f32; MEASURES]> = shapes
            .into_iter()
            .filter(|s| s.is_finite())
            .map(measures)
            .collect();
        let slope = opening_slopes(&neutral, &raw);
        // Every shape as its deviations from neutral (less what the opening explains).
        let deviations: Vec<[f32; MEASURES]> =
            raw.iter().map(|m| residual(m, &neutral, &slope)).collect();
        let mut rise = [0.0; MEASURES];
        let mut fall = [0.0; MEASURES];
        let mut above = Vec::with_capacity(deviations.len());
        let mut below = Vec::with_capacity(deviations.len());
        for i in 0..MEASURES {
            above.clear();
            below.clear();
            for d in &deviations {
                above.push(d[i].max(0.0));
                below.push((-d[i]).max(0.0));
            }
            rise[i] = percentile(&mut above, RANGE_PERCENTILE);
            fall[i] = percentile(&mut below, RANGE_PERCENTILE);
        }
        // A direction counts only if enough shapes move in it by a tenth of the lip opening's
        // range, the largest movement a speaking mouth makes.
        let noise = 0.1 * rise[Measure::Opening as usize];
        for i in 0..MEASURES {
            for (range, sign) in [(&mut rise[i], 1.0f32), (&mut fall[i], -1.0)] {
                let moving = deviations.iter().filter(|d| sign * d[i] > noise).count();
                if deviations.is_empty()
                    || (moving as f32) < MIN_MOVING_FRACTION * deviations.len() as f32
                    || !range.is_finite()
                {
                    *range = 0.0;
                }
            }
        }
        if !neutral.iter().chain(&slope).all(|v| v.is_finite()) {
            rise = [0.0; MEASURES];
            fall = [0.0; MEASURES];
        }
        Self {
            neutral,
            slope,
            rise,
            fall,
        }
    }

    /// `m` as deviations from neutral, less what the opening explains.
    fn up(&self, m: &[f32; MEASURES], which: Measure) -> f32 {
        let i = which as usize;
        unit(m[i], self.rise[i])
    }

    fn down(&self, m: &[f32; MEASURES], which: Measure) -> f32 {
        let i = which as usize;
        unit(-m[i], self.fall[i])
    }

    fn articulation(&self, shape: &FaceShape) -> Articulation {
        let m = residual(&measures(shape), &self.neutral, &self.slope);
        Articulation {
            open: self.up(&m, Measure::Opening),
            jaw: self.up(&m, Measure::Jaw),
            narrow: self.down(&m, Measure::Width),
            wide: self.up(&m, Measure::Width),
            lower_roll: self.down(&m, Measure::LowerLip),
            upper_roll: self.down(&m, Measure::UpperLip),
        }
    }

    /// The avatar weights of one shape. Allocates nothing.
    pub fn weights(&self, shape: &FaceShape) -> AvatarWeights {
        let a = self.articulation(shape);
        let blendshapes = blendshapes(&a);
        let visemes = visemes(&a, blendshapes[1]);
        AvatarWeights {
            visemes,
            blendshapes,
            vrm: vrm(&visemes),
        }
    }

    /// The avatar weights of a decoded face: as [`weights`](Self::weights), except that a face
    /// the decoder heard as silence is the `sil` viseme with the VRM mouth at rest. Visemes and
    /// VRM expressions are speech sounds; the blend shapes keep following the shape, as the 2D
    /// face does (the refiner moves it in pauses and before words).
    pub fn face_weights(&self, shape: &FaceShape, silent: bool) -> AvatarWeights {
        let mut w = self.weights(shape);
        if silent {
            w.visemes = [0.0; 15];
            w.visemes[0] = 1.0;
            w.vrm = [0.0; 5];
        }
        w
    }
}

/// Least-squares slope, through the neutral face, of each measure against the lip opening over
/// the model's shapes. Opening the jaw also narrows the mouth, lowers the corners and stretches
/// the lips; the slopes let those measures count only what the opening does not explain.
fn opening_slopes(neutral: &[f32; MEASURES], shapes: &[[f32; MEASURES]]) -> [f32; MEASURES] {
    let open = Measure::Opening as usize;
    let mut xx = 0.0f64;
    let mut xy = [0.0f64; MEASURES];
    for m in shapes {
        let dx = f64::from(m[open] - neutral[open]);
        xx += dx * dx;
        for (acc, (v, n)) in xy.iter_mut().zip(m.iter().zip(neutral)) {
            *acc += dx * f64::from(v - n);
        }
    }
    let mut slope = [0.0f32; MEASURES];
    if xx > 0.0 {
        for (s, acc) in slope.iter_mut().zip(&xy) {
            *s = (acc / xx) as f32;
        }
    }
    slope[open] = 0.0;
    slope[Measure::Jaw as usize] = 0.0;
    slope
}

/// Deviations of `m` from neutral, less `slope` times the opening's deviation.
fn residual(
    m: &[f32; MEASURES],
    neutral: &[f32; MEASURES],
    slope: &[f32; MEASURES],
) -> [f32; MEASURES] {
    let d_open = m[Measure::Opening as usize] - neutral[Measure::Opening as usize];
    let mut out = [0.0f32; MEASURES];
    for (((o, v), n), s) in out.iter_mut().zip(m).zip(neutral).zip(slope) {
        *o = (v - n) - s * d_open;
    }
    out
}

/// `deviation / range` clamped to 0..1; 0 when the model has no range in that direction or the
/// shape is not finite.
fn unit(deviation: f32, range: f32) -> f32 {
    if range > 0.0 && deviation.is_finite() {
        // + 0.0 turns -0.0 into 0.0, which files print without a sign.
        (deviation / range).clamp(0.0, 1.0) + 0.0
    } else {
        0.0
    }
}

fn blendshapes(a: &Articulation) -> [f32; 8] {
    // ARKit's mouthClose closes the lips against an open jaw: jawOpen - mouthClose is the lip
    // gap an avatar shows, which should be this face's opening. The jaw opens at least as far
    // as the lips do.
    let jaw = a.jaw.max(a.open);
    let close = jaw - a.open;
    // A thin lip is rolled in only when the lips are (nearly) together; an open mouth thins
    // them by stretching.
    let closed = 1.0 - a.open;
    [
        jaw,
        close,
        a.narrow * a.open,
        a.narrow * closed,
        a.wide,
        a.wide,
        a.lower_roll * closed,
        a.upper_roll * closed,
    ]
}

/// `sil` is 1 - activity, where activity is the largest normalised measure over
/// [`FULL_ACTIVITY`]; the rest is shared among the speech visemes by a Gaussian kernel on the
/// distance to their prototypes, so the weights sum to 1.
fn visemes(a: &Articulation, press: f32) -> [f32; 15] {
    let width = a.wide - a.narrow;
    let roll = a.lower_roll * (1.0 - a.open);
    let activity = (a.open.max(width.abs()).max(roll).max(press) / FULL_ACTIVITY).min(1.0);
    let mut d2 = [0.0f32; 14];
    for (d, p) in d2.iter_mut().zip(&PROTOTYPES) {
        *d = (a.open - p.open).powi(2)
            + (width - p.width).powi(2)
            + (roll - p.roll).powi(2)
            + (press - p.press).powi(2);
    }
    // Relative to the nearest prototype, so the kernel never underflows to all zeros.
    let nearest = d2.iter().copied().fold(f32::INFINITY, f32::min);
    let mut k = [0.0f32; 14];
    let mut total = 0.0;
    for (ki, d) in k.iter_mut().zip(&d2) {
        *ki = libm::expf(-(d - nearest) / (2.0 * VISEME_SIGMA * VISEME_SIGMA));
        total += *ki;
    }
    let mut out = [0.0f32; 15];
    out[0] = 1.0 - activity;
    for (o, ki) in out[1..].iter_mut().zip(&k) {
        *o = activity * ki / total;
    }
    out
}

fn vrm(visemes: &[f32; 15]) -> [f32; 5] {
    let mut out = [0.0f32; 5];
    for (w, p) in visemes[1..].iter().zip(&PROTOTYPES) {
        for (o, f) in out.iter_mut().zip(&p.vrm) {
            *o += w * f;
        }
    }
    out.map(|v| v.clamp(0.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::slot_of;

    /// A closed mouth (GRID speaker 1 at rest, as web/face-shapes.js).
    fn neutral() -> FaceShape {
        let xy = [
            -0.238, 0.897, -0.17, 0.858, -0.029, 0.808, 0.056, 0.819, 0.137, 0.799, 0.278, 0.832,
            0.347, 0.865, 0.282, 0.926, 0.154, 0.999, 0.071, 1.01, -0.015, 1.009, -0.159, 0.951,
            -0.205, 0.885, -0.065, 0.884, 0.059, 0.889, 0.178, 0.871, 0.311, 0.857, 0.193, 0.881,
            0.063, 0.897, -0.072, 0.896, -0.482, 1.095, -0.369, 1.198, -0.173, 1.324, 0.082, 1.367,
            0.321, 1.296, 0.481, 1.151, 0.568, 1.039,
        ];
        FaceShape { xy }
    }

    /// `base` with the jaw dropped by `amount`: lower lip and chin in full, corners by half.
    fn open(base: &FaceShape, amount: f32) -> FaceShape {
        let moves: [(u8, f32); 19] = [
            (55, 1.0),
            (56, 1.0),
            (57, 1.0),
            (58, 1.0),
            (59, 1.0),
            (65, 1.0),
            (66, 1.0),
            (67, 1.0),
            (48, 0.5),
            (54, 0.5),
            (60, 0.5),
            (64, 0.5),
            (5, 0.33),
            (6, 0.66),
            (7, 0.9),
            (8, 1.0),
            (9, 0.9),
            (10, 0.66),
            (11, 0.33),
        ];
        let mut s = *base;
        for (id, k) in moves {
            let slot = slot_of(id).expect("animated point");
            s.xy[2 * slot + 1] += k * amount;
        }
        s
    }

    /// `base` with the mouth `amount` narrower (positive) or wider (negative) at the corners.
    fn narrow(base: &FaceShape, amount: f32) -> FaceShape {
        let mut s = *base;
        for (id, dir) in [(48u8, 1.0f32), (60, 1.0), (54, -1.0), (64, -1.0)] {
            let slot = slot_of(id).expect("animated point");
            s.xy[2 * slot] += dir * amount / 2.0;
        }
        s
    }

    /// A speaker's model: openings up to 0.3, widths +-0.06 around the neutral face.
    fn rig() -> AvatarRig {
        let n = neutral();
        let mut shapes = vec![n];
        for i in 0..=10 {
            let o = open(&n, 0.03 * i as f32);
            for j in -2..=2 {
                shapes.push(narrow(&o, 0.03 * j as f32));
            }
        }
        AvatarRig::new(&n, &shapes)
    }

    fn weight(names: &[&str], values: &[f32], name: &str) -> f32 {
        values[names.iter().position(|n| *n == name).expect("known name")]
    }

    #[test]
    fn the_neutral_face_is_silence_with_every_blend_shape_at_zero() {
        let w = rig().weights(&neutral());
        assert_eq!(weight(&VISEMES, &w.visemes, "sil"), 1.0);
        assert!(
            w.blendshapes.iter().all(|&b| b == 0.0),
            "{:?}",
            w.blendshapes
        );
        assert!(w.vrm.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn a_wide_open_jaw_is_aa() {
        let w = rig().weights(&open(&neutral(), 0.3));
        assert!(weight(&BLENDSHAPES, &w.blendshapes, "jawOpen") > 0.9);
        assert!(weight(&BLENDSHAPES, &w.blendshapes, "mouthClose") < 0.1);
        assert!(weight(&VISEMES, &w.visemes, "aa") > 0.8, "{:?}", w.visemes);
        assert!(weight(&VRM_EXPRESSIONS, &w.vrm, "aa") > 0.8, "{:?}", w.vrm);
    }

    #[test]
    fn lips_closed_on_a_dropped_jaw_are_mouth_close_and_pp() {
        let n = neutral();
        let mut s = open(&n, 0.2);
        // Bring the lower lip back up to the upper one, jaw still down.
        for id in [55u8, 56, 57, 58, 59, 65, 66, 67] {
            let slot = slot_of(id).expect("animated point");
            s.xy[2 * slot + 1] -= 0.2;
        }
        let w = rig().weights(&s);
        assert!(weight(&BLENDSHAPES, &w.blendshapes, "mouthClose") > 0.6);
        assert!(weight(&VISEMES, &w.visemes, "PP") > 0.5, "{:?}", w.visemes);
    }

    #[test]
    fn a_narrow_small_mouth_is_puckered_u_and_ou() {
        let w = rig().weights(&narrow(&open(&neutral(), 0.03), 0.06));
        assert!(weight(&BLENDSHAPES, &w.blendshapes, "mouthPucker") > 0.6);
        assert!(weight(&VISEMES, &w.visemes, "U") > 0.4, "{:?}", w.visemes);
        assert!(weight(&VRM_EXPRESSIONS, &w.vrm, "ou") > 0.4, "{:?}", w.vrm);
    }

    #[test]
    fn a_direction_the_model_never_moves_in_stays_at_zero() {
        // The rig's shapes never thin the lower lip: a thin lower lip is no roll.
        let mut s = neutral();
        let slot = slot_of(57).expect("animated point");
        s.xy[2 * slot + 1] -= 0.05;
        let w = rig().weights(&s);
        assert_eq!(weight(&BLENDSHAPES, &w.blendshapes, "mouthRollLower"), 0.0);
    }

    #[test]
    fn weights_stay_in_range_and_visemes_sum_to_one_for_any_shape() {
        let rig = rig();
        let n = neutral();
        let mut state = 7u32;
        for _ in 0..2000 {
            let mut s = n;
            for v in s.xy.iter_mut() {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                *v += ((state >> 8) as f32 / (1 << 24) as f32 - 0.5) * 0.4;
            }
            let w = rig.weights(&s);
            for v in w.to_flat() {
                assert!((0.0..=1.0).contains(&v), "{v}");
            }
            let sum: f32 = w.visemes.iter().sum();
            assert!((sum - 1.0).abs() < 1e-5, "{sum}");
            assert!(w.vrm.iter().sum::<f32>() <= 1.0 + 1e-5);
        }
    }

    #[test]
    fn bad_input_gives_zero_weights_not_nan() {
        let rig = rig();
        let mut s = neutral();
        s.xy[0] = f32::NAN;
        for v in rig.weights(&s).to_flat() {
            assert!(v.is_finite());
        }
        let empty = AvatarRig::new(&neutral(), &[]);
        let w = empty.weights(&open(&neutral(), 0.3));
        assert_eq!(w.visemes[0], 1.0);
    }
}
