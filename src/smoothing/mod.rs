//! Smoothing across discontinuities (sections 4.1 and 4.2 of the paper).
//!
//! Consecutive frames of one training sequence are continuous video and are left alone. Where
//! two frames come from different places (silence and voice, two face states, a state and a
//! sequence, two sequences), each face is averaged with its neighbours, with a weight chosen by
//! the kind of boundary. Closed mouths (/p/, /b/, /m/) are protected so the lips really close.
//! Offline smoothing sees the previous and the next face; real-time smoothing only the previous.

use crate::face::FaceShape;
use crate::face::Source;
use serde::{Deserialize, Serialize};

/// Neighbour weights by boundary type (0 = no smoothing across that boundary).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmoothingSettings {
    /// Silence next to voice.
    pub silence_voice: f32,
    /// Two different face states.
    pub state_state: f32,
    /// A face state next to a sequence frame.
    pub state_sequence: f32,
    /// Frames of two different sequences (or non-consecutive frames of one).
    pub different_sequences: f32,
    /// Keep closed mouths unsmoothed.
    pub protect_closed: bool,
}

impl Default for SmoothingSettings {
    fn default() -> Self {
        Self {
            silence_voice: 0.5,
            state_state: 0.5,
            state_sequence: 0.5,
            different_sequences: 0.35,
            protect_closed: true,
        }
    }
}

impl SmoothingSettings {
    /// No smoothing at all.
    pub fn off() -> Self {
        Self {
            silence_voice: 0.0,
            state_state: 0.0,
            state_sequence: 0.0,
            different_sequences: 0.0,
            protect_closed: true,
        }
    }

    /// Weight of the boundary between an earlier frame from `a` and the next frame from `b`.
    pub fn weight(&self, a: Source, b: Source) -> f32 {
        use Source::*;
        match (a, b) {
            (Silence, Silence) => 0.0,
            (Silence, _) | (_, Silence) => self.silence_voice,
            (State { state: s }, State { state: t }) => {
                if s == t {
                    0.0
                } else {
                    self.state_state
                }
            }
            (State { .. }, Sequence { .. }) | (Sequence { .. }, State { .. }) => {
                self.state_sequence
            }
            (
                Sequence {
                    sequence: q,
                    position: p,
                },
                Sequence {
                    sequence: r,
                    position: o,
                },
            ) => {
                if q == r && o == p + 1 {
                    0.0
                } else {
                    self.different_sequences
                }
            }
        }
    }
}

fn weighted(centre: &FaceShape, neighbours: &[(&FaceShape, f32)]) -> FaceShape {
    let total: f32 = 1.0 + neighbours.iter().map(|(_, w)| w).sum::<f32>();
    let mut out = *centre;
    for (i, v) in out.xy.iter_mut().enumerate() {
        let mut acc = centre.xy[i];
        for (n, w) in neighbours {
            acc += w * n.xy[i];
        }
        *v = acc / total;
    }
    out
}

/// Offline smoothing of a whole track with previous and next faces.
pub fn smooth_offline(
    shapes: &[FaceShape],
    sources: &[Source],
    settings: &SmoothingSettings,
    closed_lip_height: f32,
) -> Vec<FaceShape> {
    let n = shapes.len().min(sources.len());
    (0..n)
        .map(|j| {
            let x = &shapes[j];
            if settings.protect_closed && x.lip_height() <= closed_lip_height {
                return *x;
            }
            let mut neighbours: [(&FaceShape, f32); 2] = [(x, 0.0), (x, 0.0)];
            if j > 0 {
                neighbours[0] = (&shapes[j - 1], settings.weight(sources[j - 1], sources[j]));
            }
            if j + 1 < n {
                neighbours[1] = (&shapes[j + 1], settings.weight(sources[j], sources[j + 1]));
            }
            weighted(x, &neighbours)
        })
        .collect()
}

/// Real-time smoothing: each face is averaged with the previous output face only.
#[derive(Clone, Debug)]
pub struct RealtimeSmoother {
    settings: SmoothingSettings,
    closed_lip_height: f32,
    last: Option<(FaceShape, Source)>,
}

impl RealtimeSmoother {
    /// A smoother with the given weights.
    pub fn new(settings: SmoothingSettings, closed_lip_height: f32) -> Self {
        Self {
            settings,
            closed_lip_height,
            last: None,
        }
    }

    /// Forgets the previous face.
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// Smooths `shape` (from `source`) against the previous output.
    pub fn push(&mut self, shape: FaceShape, source: Source) -> FaceShape {
        let out = match &self.last {
            Some((prev, prev_source))
                if !(self.settings.protect_closed
                    && shape.lip_height() <= self.closed_lip_height) =>
            {
                let w = self.settings.weight(*prev_source, source);
                weighted(&shape, &[(prev, w)])
            }
            _ => shape,
        };
        self.last = Some((out, source));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::slot_of;

    fn shape_with_opening(h: f32) -> FaceShape {
        let mut s = FaceShape::default();
        s.xy[2 * slot_of(66).expect("animated point") + 1] = h;
        s
    }

    #[test]
    fn continuous_sequence_frames_are_untouched_and_jumps_are_softened() {
        let shapes = [
            shape_with_opening(0.1),
            shape_with_opening(0.2),
            shape_with_opening(0.6),
        ];
        let sources = [
            Source::Sequence {
                sequence: 3,
                position: 0,
            },
            Source::Sequence {
                sequence: 3,
                position: 1,
            },
            Source::Sequence {
                sequence: 9,
                position: 0,
            },
        ];
        let s = SmoothingSettings::default();
        let out = smooth_offline(&shapes, &sources, &s, 0.0);
        assert_eq!(out[0], shapes[0]);
        assert!(out[1].lip_height() > 0.2 && out[1].lip_height() < 0.6);
        assert!(out[2].lip_height() < 0.6);
    }

    #[test]
    fn closed_mouths_stay_closed() {
        let shapes = [
            shape_with_opening(0.3),
            shape_with_opening(0.0),
            shape_with_opening(0.3),
        ];
        let sources = [
            Source::State { state: 1 },
            Source::State { state: 2 },
            Source::State { state: 1 },
        ];
        let out = smooth_offline(&shapes, &sources, &SmoothingSettings::default(), 0.02);
        assert_eq!(out[1].lip_height(), 0.0);
        let mut rt = RealtimeSmoother::new(SmoothingSettings::default(), 0.02);
        rt.push(shapes[0], sources[0]);
        assert_eq!(rt.push(shapes[1], sources[1]).lip_height(), 0.0);
    }
}
