//! Real-time synthesis: search range 1, one level, one face per 40 ms of input (section 3.5).

use super::fine::{FaceKind, FaceWindow, FineGrid, LiveFace, ProvisionalInputs};
use super::memo::{MemoUse, ScoreMemo};
use super::offline::FrameEncoder;
use super::process_path::{
    best_onset_start_by, continuation_score_by, decide_scored, soft_shapes_onset,
    soft_shapes_scored, window_best_scored_by, LineChoice, Prev, WindowScores,
};
use super::{DecodeSettings, FaceFrame, Source, FRAMES_PER_FACE};
use crate::features::{FeatureError, Normalisation, StreamFrame, StreamingFrontEnd, FEATURE_DIMS};
use crate::model::Model;
use crate::refine::{FaceFeatures, StreamingRefiner};
use crate::smoothing::{RealtimeSmoother, SmoothingSettings};

/// Time constant of the adaptive normalisation used when no calibration is given, in seconds.
pub const ADAPTIVE_SECONDS: f32 = 3.0;

/// The adaptive normalisation (running means, no calibration) with [`ADAPTIVE_SECONDS`].
pub fn adaptive() -> Normalisation {
    Normalisation::Adaptive {
        time_constant_s: ADAPTIVE_SECONDS,
    }
}

/// Options of the real-time decoder.
#[derive(Clone, Debug, PartialEq)]
pub struct RealtimeOptions {
    /// Smoothing with previous faces.
    pub smoothing: SmoothingSettings,
    /// A face frame is voiced when at least this many of its 4 acoustic frames are.
    pub voiced_min: usize,
    /// Soft output temperature (see [`DecodeSettings::soft_temperature`]); `None` = paper.
    pub soft_temperature: Option<f32>,
    /// Beyond the paper, for a faster onset: the first face after silence is decoded from its
    /// voiced frames only (the silent frames before the sound take the first voiced frame's
    /// symbols) and may start a sequence at any of its frames, not only the first
    /// ([`best_onset_start`]). Opens the mouth sooner with the hard output; with the soft
    /// output it was slower on "aah" bursts (`docs/architecture.md`). `false` = paper.
    pub onset_any_position: bool,
    /// Beyond the paper, for lower latency: a face is decoded as soon as its four frames are
    /// analysed; the deltas of its last two frames see its last frame repeated instead of
    /// waiting 20 ms for the next frames ([`StreamingFrontEnd::set_emit_groups`]). `false` =
    /// paper.
    pub early_faces: bool,
    /// Beyond the paper: after a voiced face, up to this many silent faces are still decoded as
    /// voice, the real-time counterpart of the offline gap bridging
    /// ([`DecodeSettings::bridge_faces`]): stop closures and weak consonants inside words do not
    /// snap the mouth shut, at the cost of closing this much later after speech. 0 = paper.
    pub hangover_faces: usize,
    /// Beyond the paper: correct each smoothed face with the model's real-time refiner
    /// (`crate::refine`, past context only), when it has one. `false` = paper.
    pub refine: bool,
    /// Beyond the paper, for the live path: between decisions, a provisional face after every
    /// 10 ms frame ([`RealtimeSynth::push_live`], `decoding::fine`), from the model's
    /// provisional-face maps when it has them and `refine` is on (else the last decision
    /// held). Decisions are unchanged. With `early_faces` the front end previews every frame
    /// ([`StreamingFrontEnd::set_previews`]). `false` = decisions only.
    pub fine_grid: bool,
    /// Beyond the paper, with `fine_grid`: the provisional face after the third frame of a face
    /// is the decision the decoder would make if the fourth frame repeated the third (the
    /// decoder's state left as it was), instead of the map's estimate: the decision 10 ms
    /// early, for a faster onset (`decoding::fine`). Costs one more decoding per 40 ms.
    /// `false` = the maps' estimate after every frame.
    pub tentative_decisions: bool,
}

impl Default for RealtimeOptions {
    /// The paper's real-time decoder (hard output, sequences start at their first frame, centred
    /// deltas) with the default smoothing.
    fn default() -> Self {
        Self {
            smoothing: SmoothingSettings::default(),
            voiced_min: 2,
            soft_temperature: None,
            onset_any_position: false,
            early_faces: false,
            hangover_faces: 0,
            refine: false,
            fine_grid: false,
            tentative_decisions: false,
        }
    }
}

impl RealtimeOptions {
    /// What the command line's `--realtime` and the file mode's `realtime` run: soft output and
    /// the product's voicing ([`DEFAULT_VOICED_MIN`](super::DEFAULT_VOICED_MIN),
    /// [`DEFAULT_HANGOVER_FACES`](super::DEFAULT_HANGOVER_FACES)) with the paper's decoder timing.
    pub fn recommended() -> Self {
        Self {
            voiced_min: super::DEFAULT_VOICED_MIN,
            hangover_faces: super::DEFAULT_HANGOVER_FACES,
            soft_temperature: Some(super::DEFAULT_SOFT_TEMPERATURE),
            refine: true,
            ..Self::default()
        }
    }

    /// What the microphone demo runs (`LiveSynth`): [`recommended`](Self::recommended) with
    /// [`low_latency`](Self::low_latency) and the [`fine_grid`](Self::fine_grid).
    pub fn live() -> Self {
        Self {
            fine_grid: true,
            tentative_decisions: true,
            ..Self::recommended().low_latency()
        }
    }

    /// The live path's low-latency settings (the worklet's): [`early_faces`](Self::early_faces)
    /// on, the rest as `self`. On "aah" bursts the mouth reaches half its opening about 20 ms
    /// sooner; on GRID the lip-height correlation drops by about 0.005 (`docs/architecture.md`).
    pub fn low_latency(self) -> Self {
        Self {
            early_faces: true,
            ..self
        }
    }
}

/// Decodes a stream of feature frames, one face per four frames, carrying (PrevS, PrevT).
#[derive(Clone, Debug)]
pub struct RealtimeDecoder {
    settings: DecodeSettings,
    /// The model's codebooks, laid out for speed.
    encoder: FrameEncoder,
    prev: Prev,
    window: [[u8; 5]; FRAMES_PER_FACE],
    /// Index of the window's first voiced frame, `FRAMES_PER_FACE` while none is.
    first_voiced: usize,
    filled: usize,
    voiced: usize,
    next_index: u64,
    smoother: RealtimeSmoother,
    /// Every candidate's score on the current window, reused by the soft output.
    scores: WindowScores,
    onset_any_position: bool,
    hangover_faces: usize,
    /// Silent faces still decoded as voice before the mouth closes.
    hangover_left: usize,
    /// Sum of the current face's feature frames, for the refiner.
    face_sum: FaceFeatures,
    /// Mean features of the last face returned.
    last_features: FaceFeatures,
    refiner: Option<StreamingRefiner>,
    /// Provisional faces between decisions, when the options ask for them.
    fine: Option<FineGrid>,
    /// Frames come as previews first (early faces with the fine grid): only previews give
    /// provisional faces.
    previews: bool,
    /// The provisional face after a face's third frame is a tentative decision.
    tentative_decisions: bool,
    /// With tentative decisions: their units' recursions, which the decision reuses.
    memo: Option<ScoreMemo>,
}

impl RealtimeDecoder {
    /// A decoder for `model` with the paper's real-time settings (R = 1, one level).
    pub fn new(model: &Model, options: RealtimeOptions) -> Self {
        let settings = DecodeSettings {
            search_range: 1,
            max_levels: 1,
            part_frames: 1,
            voiced_min: options.voiced_min,
            soft_temperature: options.soft_temperature,
            ..DecodeSettings::default()
        };
        let smoothing = options.smoothing;
        Self {
            settings,
            encoder: FrameEncoder::new(model),
            prev: Prev::Silent,
            window: [[0; 5]; FRAMES_PER_FACE],
            first_voiced: FRAMES_PER_FACE,
            filled: 0,
            voiced: 0,
            next_index: 0,
            smoother: RealtimeSmoother::new(smoothing, model.layout.closed_lip_height),
            scores: WindowScores::new(model),
            onset_any_position: options.onset_any_position,
            hangover_faces: options.hangover_faces,
            hangover_left: 0,
            face_sum: [0.0; FEATURE_DIMS],
            last_features: [0.0; FEATURE_DIMS],
            refiner: model
                .refiners
                .realtime
                .clone()
                .filter(|_| options.refine)
                .and_then(StreamingRefiner::new),
            fine: options.fine_grid.then(|| {
                let maps = model.provisional.clone().filter(|_| options.refine);
                FineGrid::new(maps, model.silence_shape, options.tentative_decisions)
            }),
            previews: options.fine_grid && options.early_faces,
            tentative_decisions: options.fine_grid && options.tentative_decisions,
            memo: (options.fine_grid && options.tentative_decisions).then(|| ScoreMemo::new(model)),
        }
    }

    /// Mean normalised features of the last face returned (what the refiner read).
    pub fn last_face_features(&self) -> &FaceFeatures {
        &self.last_features
    }

    /// Starts over (no previous line, no partial frame).
    pub fn reset(&mut self) {
        self.prev = Prev::Silent;
        self.filled = 0;
        self.voiced = 0;
        self.first_voiced = FRAMES_PER_FACE;
        self.next_index = 0;
        self.hangover_left = 0;
        self.face_sum = [0.0; FEATURE_DIMS];
        self.smoother.reset();
        if let Some(r) = &mut self.refiner {
            r.reset();
        }
        if let Some(f) = &mut self.fine {
            f.reset();
        }
    }

    /// Feeds one 10 ms feature frame; every fourth returns a face (the decision). Previews
    /// ([`StreamFrame::preview`]) are left to [`push_live`](Self::push_live).
    pub fn push(&mut self, model: &Model, frame: &StreamFrame) -> Option<FaceFrame> {
        if frame.preview {
            return None;
        }
        self.window[self.filled] = self.encoder.encode(&frame.features);
        for (s, v) in self.face_sum.iter_mut().zip(frame.features.iter()) {
            *s += v;
        }
        self.filled += 1;
        if frame.voiced && !frame.muted {
            self.voiced += 1;
            self.first_voiced = self.first_voiced.min(self.filled - 1);
        }
        if self.filled < FRAMES_PER_FACE {
            return None;
        }
        let window = FaceWindow {
            symbols: self.window,
            voiced: self.voiced,
            first_voiced: self.first_voiced,
        };
        self.filled = 0;
        self.voiced = 0;
        self.first_voiced = FRAMES_PER_FACE;
        self.last_features = self.face_sum.map(|s| s / FRAMES_PER_FACE as f32);
        self.face_sum = [0.0; FEATURE_DIMS];
        let features = self.last_features;
        let face = self.decide(model, window, &features, MemoUse::Reuse);
        if let Some(f) = &mut self.fine {
            f.decided(&face, &features);
        }
        Some(face)
    }

    /// The decision on a whole face's window: voicing (with the hangover), the line choice,
    /// the soft output, smoothing and refinement, advancing the decoder's state. `memo` says
    /// how the scores use the tentative decisions' memo, when there is one.
    fn decide(
        &mut self,
        model: &Model,
        window: FaceWindow,
        features: &FaceFeatures,
        memo: MemoUse,
    ) -> FaceFrame {
        let FaceWindow {
            symbols: mut obs,
            voiced,
            first_voiced,
        } = window;
        let sounding = voiced >= self.settings.voiced_min.max(1);
        let voiced = sounding || self.hangover_left > 0;
        self.hangover_left = if sounding {
            self.hangover_faces
        } else {
            self.hangover_left.saturating_sub(1)
        };
        let first_voiced = first_voiced.min(FRAMES_PER_FACE - 1);
        let (shape, source, log_prob) = if voiced {
            let onset = self.onset_any_position && self.prev == Prev::Silent;
            if onset {
                // The sound starts inside this face: decode it from its voiced part, as if it
                // had sounded all along, so that the face shows the sound and not the pause.
                let sound = obs[first_voiced];
                obs[..first_voiced].iter_mut().for_each(|o| *o = sound);
            }
            if let Some(m) = &mut self.memo {
                m.begin(memo, &obs);
            }
            let memo = &mut self.memo;
            let mut unit_score = |unit| match memo {
                Some(m) => m.score(model, unit, &obs),
                None => model.units.score(unit, &obs),
            };
            let best = window_best_scored_by(
                model,
                &self.settings,
                &obs,
                1,
                &mut self.scores,
                &mut unit_score,
            );
            let continuation = continuation_score_by(model, self.prev, 1, &mut unit_score);
            let mut choice = decide_scored(self.prev, 1, &best, continuation);
            if onset {
                let (seq, pos, p) =
                    best_onset_start_by(model, &obs, &mut self.scores, &mut unit_score);
                if p >= best.state.1 {
                    choice = LineChoice {
                        next: Prev::Sequence { seq, end: pos + 1 },
                        score: p,
                    };
                }
            }
            let mut soft = [crate::face::FaceShape::default(); 1];
            if let (Some(t), true) = (self.settings.soft_temperature, onset) {
                soft_shapes_onset(model, &self.scores, t, &mut soft);
            } else if let Some(t) = self.settings.soft_temperature {
                soft_shapes_scored(
                    model,
                    self.prev,
                    &self.scores,
                    continuation,
                    1,
                    t,
                    &mut soft,
                );
            }
            self.prev = choice.next;
            let (shape, source, score) = match choice.next {
                Prev::Sequence { seq, end } => {
                    let pos = end as usize - 1;
                    (
                        model.sequences[seq as usize][pos],
                        Source::Sequence {
                            sequence: seq,
                            position: pos as u8,
                        },
                        choice.score,
                    )
                }
                Prev::State(n) => (
                    model.states[n as usize],
                    Source::State { state: n },
                    choice.score,
                ),
                Prev::Silent => (model.silence_shape, Source::Silence, 0.0),
            };
            (
                if self.settings.soft_temperature.is_some() {
                    soft[0]
                } else {
                    shape
                },
                source,
                score,
            )
        } else {
            self.prev = Prev::Silent;
            (model.silence_shape, Source::Silence, 0.0)
        };
        let index = self.next_index;
        self.next_index += 1;
        let mut shape = self.smoother.push(shape, source);
        if let Some(r) = &mut self.refiner {
            r.push(features, source, &mut shape);
        }
        FaceFrame {
            index,
            shape,
            source,
            log_prob,
        }
    }

    /// What [`decide`](Self::decide) would give for `window` now, leaving the decoder's
    /// state as it was. Allocates nothing.
    fn decide_tentatively(
        &mut self,
        model: &Model,
        window: FaceWindow,
        features: &FaceFeatures,
    ) -> FaceFrame {
        let (prev, hangover_left, next_index) = (self.prev, self.hangover_left, self.next_index);
        let smoother = self.smoother.clone();
        let face = match self.refiner.as_ref().map(StreamingRefiner::checkpoint) {
            Some(checkpoint) => {
                let face = self.decide(model, window, features, MemoUse::Record);
                if let Some(r) = &mut self.refiner {
                    r.rewind(checkpoint);
                }
                face
            }
            None => self.decide(model, window, features, MemoUse::Record),
        };
        self.prev = prev;
        self.hangover_left = hangover_left;
        self.next_index = next_index;
        self.smoother = smoother;
        face
    }

    /// [`push`](Self::push) for the live stream: the decision every fourth frame and, with
    /// [`RealtimeOptions::fine_grid`], a provisional face after each frame in between.
    pub fn push_live(
        &mut self,
        model: &Model,
        frame: &StreamFrame,
    ) -> Option<(FaceFrame, FaceKind)> {
        if let Some(face) = self.push(model, frame) {
            return Some((face, FaceKind::Decision));
        }
        let fine = self.fine.as_mut()?;
        if frame.preview != self.previews || !fine.started() {
            return None;
        }
        let symbols = if self.tentative_decisions {
            self.encoder.encode(&frame.features)
        } else {
            [0; 5]
        };
        let voiced = frame.voiced && !frame.muted;
        let mut face = fine.heard(frame, symbols, voiced, self.next_index);
        if let Some((window, features)) = fine.tentative_window() {
            face.shape = self.decide_tentatively(model, window, &features).shape;
        }
        Some((face, FaceKind::Provisional))
    }

    /// What the last provisional face was estimated from (`None` without the fine grid).
    pub fn provisional_inputs(&self) -> Option<&ProvisionalInputs> {
        self.fine.as_ref().map(FineGrid::inputs)
    }
}

/// Audio in, faces out: the streaming front end and the real-time decoder together.
///
/// Allocates nothing after construction.
pub struct RealtimeSynth {
    model: Model,
    frontend: StreamingFrontEnd,
    decoder: RealtimeDecoder,
    /// From the end of the step of the frame that completes a face to the end of the audio it
    /// has heard, in ms.
    heard_past_step_ms: f64,
}

impl RealtimeSynth {
    /// A real-time synthesiser for input at `sample_rate` with the given normalisation
    /// (calibration, adaptive or fixed means and threshold). The model's stream priors, when it
    /// has them, are what the calibrating and adaptive modes assume before speech.
    pub fn new(
        model: Model,
        sample_rate: u32,
        normalisation: Normalisation,
        options: RealtimeOptions,
    ) -> Result<Self, FeatureError> {
        let mut frontend = StreamingFrontEnd::with_priors(
            sample_rate,
            &model.frontend,
            normalisation,
            model.priors.clone(),
        )?;
        let cfg = &model.frontend;
        let heard_past_step_ms = if options.early_faces {
            frontend.set_emit_groups(FRAMES_PER_FACE);
            frontend.set_previews(options.fine_grid);
            0.5 * f64::from(cfg.window_ms - cfg.frame_ms)
        } else {
            f64::from(frontend.latency_ms())
        };
        let decoder = RealtimeDecoder::new(&model, options);
        Ok(Self {
            model,
            frontend,
            decoder,
            heard_past_step_ms,
        })
    }

    /// The model in use.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Progress of the calibration period, 0..1 (1 when not calibrating).
    pub fn calibration_progress(&self) -> f32 {
        self.frontend.calibration_progress()
    }

    /// Pushes samples; `sink` receives every completed face.
    pub fn push(&mut self, samples: &[f32], sink: &mut impl FnMut(&FaceFrame)) {
        self.push_with_features(samples, &mut |face, _| sink(face));
    }

    /// [`push`](Self::push), `sink` also receiving the face's mean features.
    pub fn push_with_features(
        &mut self,
        samples: &[f32],
        sink: &mut impl FnMut(&FaceFrame, &FaceFeatures),
    ) {
        let model = &self.model;
        let decoder = &mut self.decoder;
        self.frontend.push(samples, &mut |frame: &StreamFrame| {
            if let Some(face) = decoder.push(model, frame) {
                sink(&face, decoder.last_face_features());
            }
        });
    }

    /// Pushes samples; `sink` receives every live face in order: the decisions and, with
    /// [`RealtimeOptions::fine_grid`], the provisional faces between them. Allocates nothing.
    pub fn push_live(&mut self, samples: &[f32], sink: &mut impl FnMut(&LiveFace)) {
        self.push_live_with_inputs(samples, &mut |face, _| sink(face));
    }

    /// [`push_live`](Self::push_live), `sink` also receiving what each provisional face was
    /// estimated from (to fit the provisional-face maps on exactly what they will see).
    pub fn push_live_with_inputs(
        &mut self,
        samples: &[f32],
        sink: &mut impl FnMut(&LiveFace, Option<&ProvisionalInputs>),
    ) {
        let model = &self.model;
        let decoder = &mut self.decoder;
        let frame_ms = f64::from(model.frontend.frame_ms);
        let heard_past_step_ms = self.heard_past_step_ms;
        self.frontend.push(samples, &mut |frame: &StreamFrame| {
            if let Some((face, kind)) = decoder.push_live(model, frame) {
                let live = LiveFace {
                    face,
                    kind,
                    audio_end_ms: (frame.index + 1) as f64 * frame_ms + heard_past_step_ms,
                };
                let inputs = match kind {
                    FaceKind::Provisional => decoder.provisional_inputs(),
                    FaceKind::Decision => None,
                };
                sink(&live, inputs);
            }
        });
    }

    /// Starts over with the same calibration settings.
    pub fn reset(&mut self) {
        self.frontend.reset();
        self.decoder.reset();
    }
}

/// Runs the real-time synthesiser over a whole recording, in 128-sample blocks as an
/// AudioWorklet would, and returns one face per 40 ms of input (the CLI's `--realtime`).
pub fn run_realtime(
    model: &Model,
    samples: &[f32],
    sample_rate: u32,
    normalisation: Normalisation,
    options: RealtimeOptions,
) -> Result<Vec<FaceFrame>, FeatureError> {
    run_realtime_with_features(model, samples, sample_rate, normalisation, options)
        .map(|faces| faces.into_iter().map(|(f, _)| f).collect())
}

/// [`run_realtime`], each face with the mean features the decoder read for it (to fit the
/// real-time refiner on exactly what it will see).
pub fn run_realtime_with_features(
    model: &Model,
    samples: &[f32],
    sample_rate: u32,
    normalisation: Normalisation,
    options: RealtimeOptions,
) -> Result<Vec<(FaceFrame, FaceFeatures)>, FeatureError> {
    let mut synth = RealtimeSynth::new(model.clone(), sample_rate, normalisation, options)?;
    let faces = (samples.len() as u64 * crate::face::FACE_FPS as u64)
        .div_ceil(sample_rate.max(1) as u64) as usize;
    let mut frames = Vec::with_capacity(faces + 4);
    let mut keep = |f: &FaceFrame, x: &FaceFeatures| frames.push((*f, *x));
    for block in samples.chunks(128) {
        synth.push_with_features(block, &mut keep);
    }
    // Trailing silence flushes the front end's lookahead so the last faces come out.
    let flush = vec![0.0f32; 128];
    let mut guard = 0;
    while frames.len() < faces && guard < 64 {
        synth.push_with_features(&flush, &mut |f: &FaceFrame, x: &FaceFeatures| {
            frames.push((*f, *x))
        });
        guard += 1;
    }
    frames.truncate(faces);
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::analyse;
    use crate::features::synthetic::speech_like;
    use crate::model::from_bytes;

    fn default_model() -> Model {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/default.lsm");
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
        from_bytes(&bytes).unwrap_or_else(|e| panic!("{path}: {e}"))
    }

    /// Feature frames of a speech-like signal, each face's fourth frame a copy of its third:
    /// then a tentative decision after the third frame sees exactly the face's window.
    fn frames(model: &Model) -> Vec<StreamFrame> {
        let rate = 16_000;
        let a = analyse(&speech_like(rate, 4.0, 3), rate, &model.frontend).expect("analysis");
        let mut out: Vec<StreamFrame> = a
            .features
            .iter()
            .zip(&a.voiced)
            .enumerate()
            .map(|(k, (f, &voiced))| StreamFrame {
                index: k as u64,
                features: *f,
                log_energy: 0.0,
                voiced,
                calibrating: false,
                muted: false,
                preview: false,
            })
            .collect();
        out.truncate(out.len() / FRAMES_PER_FACE * FRAMES_PER_FACE);
        for face in out.chunks_exact_mut(FRAMES_PER_FACE) {
            let third = face[FRAMES_PER_FACE - 2];
            face[FRAMES_PER_FACE - 1] = StreamFrame {
                index: third.index + 1,
                ..third
            };
        }
        out
    }

    /// The live stream of `frames` as the front end delivers it with previews: each face's
    /// first three frames as previews when analysed, then its four frames final.
    fn live(model: &Model, options: RealtimeOptions, frames: &[StreamFrame]) -> Vec<FaceFrame> {
        let mut decoder = RealtimeDecoder::new(model, options);
        let mut out = Vec::new();
        for face in frames.chunks_exact(FRAMES_PER_FACE) {
            for f in &face[..FRAMES_PER_FACE - 1] {
                let preview = StreamFrame {
                    preview: true,
                    ..*f
                };
                out.extend(decoder.push_live(model, &preview).map(|(face, _)| face));
            }
            for f in face {
                out.extend(decoder.push_live(model, f).map(|(face, _)| face));
            }
        }
        out
    }

    #[test]
    fn a_tentative_decision_is_the_decision_early_and_leaves_the_decoder_as_it_was() {
        let model = default_model();
        let frames = frames(&model);
        let tentative = live(&model, RealtimeOptions::live(), &frames);
        let maps_only = live(
            &model,
            RealtimeOptions {
                tentative_decisions: false,
                ..RealtimeOptions::live()
            },
            &frames,
        );
        assert_eq!(tentative.len(), maps_only.len());
        // Per face: three provisional faces, then the decision (none before the first one).
        let (first, rest) = tentative.split_at(1);
        let mut voiced = 0;
        for (face, maps) in rest
            .chunks_exact(FRAMES_PER_FACE)
            .zip(maps_only[1..].chunks_exact(FRAMES_PER_FACE))
        {
            let decision = face[FRAMES_PER_FACE - 1];
            assert_eq!(decision, maps[FRAMES_PER_FACE - 1], "decisions untouched");
            assert_eq!(
                face[FRAMES_PER_FACE - 2].shape,
                decision.shape,
                "face {}: the tentative decision saw the whole window",
                decision.index
            );
            assert_eq!(
                face[..2],
                maps[..2],
                "the first two estimates are the maps'"
            );
            voiced += usize::from(decision.source != Source::Silence);
        }
        assert_eq!(first, &maps_only[..1]);
        assert!(voiced > 20, "{voiced} voiced decisions");
    }
}
