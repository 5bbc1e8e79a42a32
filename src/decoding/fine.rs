//! Beyond the paper: the live path's faces on the 10 ms grid.
//!
//! Between two 40 ms decisions of the real-time decoder, every acoustic frame gives a
//! provisional face: the last decision moved by the model's [`ProvisionalFaces`] map from what
//! the face being built has said so far. The decisions themselves are untouched (the 25 fps
//! track stays the paper's); a provisional face is never fed back into the decoder.

use crate::face::{FaceFrame, FaceShape, Source, FRAMES_PER_FACE};
use crate::features::{StreamFrame, FEATURE_DIMS};
use crate::refine::{FaceFeatures, ProvisionalFaces};

/// What a live face is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaceKind {
    /// A 40 ms decision: the face of the 25 fps track.
    Decision,
    /// An estimate after 1 to 3 frames of the face being built (its `index`), replaced by the
    /// decision when that comes.
    Provisional,
}

/// One face of the live stream.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveFace {
    /// The face; a provisional one carries the index of the face being built and the source
    /// and score of the last decision.
    pub face: FaceFrame,
    /// Decision or provisional estimate.
    pub kind: FaceKind,
    /// Stream time (ms since the start or the last reset) at which the audio this face has
    /// heard ends: the end of the newest analysis window.
    pub audio_end_ms: f64,
}

/// What a provisional face was estimated from (training fits the maps on exactly this).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProvisionalInputs {
    /// Frames heard of the face being built (1..FRAMES_PER_FACE).
    pub frames_heard: usize,
    /// Mean features of the last decided face.
    pub previous: FaceFeatures,
    /// Mean features of the frames heard of the face being built.
    pub partial: FaceFeatures,
    /// Features of the newest frame heard.
    pub newest: FaceFeatures,
    /// The last decided face (after smoothing and refinement).
    pub last: FaceShape,
    /// Voice has been heard in the stream (a decided face was voiced or a frame heard of the
    /// face being built is): before that the estimate is the last face.
    pub heard_voice: bool,
}

/// One face's acoustic frames as the decoder decides on them: their codebook symbols, how many
/// count as voice and the first that does (`FRAMES_PER_FACE` when none does).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct FaceWindow {
    pub(crate) symbols: [[u8; 5]; FRAMES_PER_FACE],
    pub(crate) voiced: usize,
    pub(crate) first_voiced: usize,
}

impl FaceWindow {
    /// No frame yet.
    const EMPTY: Self = Self {
        symbols: [[0; 5]; FRAMES_PER_FACE],
        voiced: 0,
        first_voiced: FRAMES_PER_FACE,
    };
}

/// The provisional-face state of a live decoder. Allocates nothing after construction.
#[derive(Clone, Debug)]
pub(crate) struct FineGrid {
    maps: Option<ProvisionalFaces>,
    silence: FaceShape,
    partial_sum: FaceFeatures,
    partial_frames: usize,
    partial_voiced: bool,
    /// The frames heard of the face being built, for a tentative decision.
    window: FaceWindow,
    /// The newest frame heard counts as voice.
    newest_voiced: bool,
    last: FaceFrame,
    previous: FaceFeatures,
    heard_voice: bool,
    /// A decision has been made since the start: provisional faces start from one.
    started: bool,
    /// The face after the last frame but one is a tentative decision (made by the decoder).
    tentative: bool,
    inputs: ProvisionalInputs,
}

impl FineGrid {
    /// `maps` may be `None` (a model without them): the provisional faces then hold the last
    /// decision. With `tentative` the decoder replaces the face after a face's last frame but
    /// one with a tentative decision ([`tentative_window`](Self::tentative_window)).
    pub(crate) fn new(maps: Option<ProvisionalFaces>, silence: FaceShape, tentative: bool) -> Self {
        let last = FaceFrame {
            index: 0,
            shape: silence,
            source: Source::Silence,
            log_prob: 0.0,
        };
        Self {
            maps,
            silence,
            partial_sum: [0.0; FEATURE_DIMS],
            partial_frames: 0,
            partial_voiced: false,
            window: FaceWindow::EMPTY,
            newest_voiced: false,
            last,
            previous: [0.0; FEATURE_DIMS],
            heard_voice: false,
            started: false,
            tentative,
            inputs: ProvisionalInputs {
                frames_heard: 0,
                previous: [0.0; FEATURE_DIMS],
                partial: [0.0; FEATURE_DIMS],
                newest: [0.0; FEATURE_DIMS],
                last: silence,
                heard_voice: false,
            },
        }
    }

    /// Back to the start of a stream.
    pub(crate) fn reset(&mut self) {
        *self = Self::new(self.maps.take(), self.silence, self.tentative);
    }

    /// A decision was made: it becomes the face provisional estimates start from.
    pub(crate) fn decided(&mut self, face: &FaceFrame, features: &FaceFeatures) {
        self.last = *face;
        self.previous = *features;
        self.heard_voice |= face.source != Source::Silence;
        self.started = true;
        self.partial_sum = [0.0; FEATURE_DIMS];
        self.partial_frames = 0;
        self.partial_voiced = false;
        self.window = FaceWindow::EMPTY;
    }

    /// Takes one frame of the face being built (`symbols`: its codebook symbols; `voiced`: it
    /// counts as voice) and returns the provisional face after it, for face `index`.
    pub(crate) fn heard(
        &mut self,
        frame: &StreamFrame,
        symbols: [u8; 5],
        voiced: bool,
        index: u64,
    ) -> FaceFrame {
        self.newest_voiced = voiced;
        if let Some(slot) = self.window.symbols.get_mut(self.partial_frames) {
            *slot = symbols;
            if voiced {
                self.window.voiced += 1;
                self.window.first_voiced = self.window.first_voiced.min(self.partial_frames);
            }
        }
        for (s, v) in self.partial_sum.iter_mut().zip(frame.features.iter()) {
            *s += v;
        }
        self.partial_frames += 1;
        self.partial_voiced |= voiced;
        let n = self.partial_frames as f32;
        self.inputs = ProvisionalInputs {
            frames_heard: self.partial_frames,
            previous: self.previous,
            partial: self.partial_sum.map(|s| s / n),
            newest: frame.features,
            last: self.last.shape,
            heard_voice: self.heard_voice || self.partial_voiced,
        };
        // A tentative decision replaces the estimate after the face's last frame but one.
        let decided_instead = self.tentative && self.partial_frames == FRAMES_PER_FACE - 1;
        let shape = match (&self.maps, self.inputs.heard_voice && !decided_instead) {
            (Some(maps), true) => maps.estimate(
                self.inputs.frames_heard,
                &self.inputs.previous,
                &self.inputs.partial,
                &self.inputs.newest,
                &self.inputs.last,
            ),
            _ => self.last.shape,
        };
        FaceFrame {
            index,
            shape,
            ..self.last
        }
    }

    /// After all but the last frame of the face being built: the face's window with the newest
    /// frame standing in for the missing one (its symbols and voicing repeated, as the front
    /// end's previews repeat it for the deltas), and the mean features the decoder would read.
    /// `None` without tentative decisions.
    pub(crate) fn tentative_window(&self) -> Option<(FaceWindow, FaceFeatures)> {
        if !self.tentative || self.partial_frames != FRAMES_PER_FACE - 1 {
            return None;
        }
        let newest = self.partial_frames - 1;
        let mut window = self.window;
        window.symbols[FRAMES_PER_FACE - 1] = window.symbols[newest];
        if self.newest_voiced {
            window.voiced += 1;
        }
        let mut features = [0.0; FEATURE_DIMS];
        for ((f, s), v) in features
            .iter_mut()
            .zip(&self.partial_sum)
            .zip(&self.inputs.newest)
        {
            *f = (s + v) / FRAMES_PER_FACE as f32;
        }
        Some((window, features))
    }

    /// Whether a decision has been made: before the first one there is no face to start from,
    /// and no provisional face is shown.
    pub(crate) fn started(&self) -> bool {
        self.started
    }

    /// The inputs of the last provisional face.
    pub(crate) fn inputs(&self) -> &ProvisionalInputs {
        &self.inputs
    }
}
