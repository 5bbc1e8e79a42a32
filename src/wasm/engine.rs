//! The lip-sync engine for JavaScript: live synthesis in the AudioWorklet, offline synthesis in
//! a Web Worker.
//!
//! Faces cross the boundary as flat `f32` records of [`FACE_STRIDE`] numbers:
//! `[index, lip_height, lip_width, source, unit, position, log_prob, x48, y48, ..., x11, y11,
//! audio_end_ms, kind]`, where `source` is 0 (silence), 1 (sequence) or 2 (state), `unit` the
//! sequence or state number (-1 for silence), `position` the frame inside the sequence (-1
//! otherwise), `audio_end_ms` the stream time at which the audio the face has heard ends (live)
//! or the end of its 40 ms (offline), and `kind` 0 for a 40 ms decision (the 25 fps track) or 1
//! for a provisional face on the 10 ms grid between decisions (live only).

use wasm_bindgen::prelude::*;

use crate::audio::decode::decode_bytes;
use crate::audio::level::{LevelError, RmsMeter};
use crate::decoding::warp_search::{Vtln, WarpSearch, DEFAULT_VTLN, DEFAULT_WARP_PRIOR};
use crate::decoding::{
    realtime, run_realtime, search_warp, synthesize_analysis, synthesize_with_progress,
    DecodeSettings, FaceKind, LiveFace, RealtimeOptions, RealtimeSynth, SearchKind, SynthError,
    DEFAULT_SOFT_TEMPERATURE,
};
use crate::face::{FaceFrame, FaceShape, Source, FACE_FRAME_MS, SHAPE_DIMS};
use crate::features::{FeatureError, FrameTiming, Normalisation, CALIBRATION_SECONDS};
use crate::model::{from_bytes, Model, ModelError};
use crate::output;
use crate::smoothing::SmoothingSettings;

/// Numbers per face record.
pub const FACE_STRIDE: usize = 7 + SHAPE_DIMS + 2;
/// Record slot of `audio_end_ms`.
const AUDIO_END_SLOT: usize = 7 + SHAPE_DIMS;
/// Record slot of `kind`.
const KIND_SLOT: usize = AUDIO_END_SLOT + 1;
/// Samples the live input buffer holds (32 render quanta).
pub const LIVE_INPUT_CAPACITY: usize = 4096;
/// Faces one `process` call can return: 4096 samples at 8 kHz are 512 ms, 13 decisions and
/// 39 provisional faces.
const LIVE_FACE_CAPACITY: usize = 64;

fn js_err(e: impl std::fmt::Display) -> JsError {
    JsError::new(&e.to_string())
}

/// Why a [`LiveSynth`] could not be built.
#[derive(Debug, thiserror::Error)]
pub enum LiveSynthError {
    /// `calibrate_seconds` is neither 0 (adapt continuously) nor a calibration length.
    #[error(
        "LiveSynth: calibrate_seconds is {0}; it must be 0 (adapt continuously) or lie in {min}..={max} seconds",
        min = CALIBRATION_SECONDS.start(),
        max = CALIBRATION_SECONDS.end()
    )]
    CalibrationSeconds(f32),
    /// The waiting calibration was asked for without a calibration period.
    #[error(
        "LiveSynth: wait_for_calibration needs calibrate_seconds in {min}..={max} seconds, got 0 (nothing to wait for)",
        min = CALIBRATION_SECONDS.start(),
        max = CALIBRATION_SECONDS.end()
    )]
    NothingToWaitFor,
    /// The model bytes did not parse.
    #[error("LiveSynth: model: {0}")]
    Model(#[from] ModelError),
    /// The front end refused the sample rate or the normalisation.
    #[error("LiveSynth: {0}")]
    Features(#[from] FeatureError),
    /// The level meter refused the sample rate (below any rate the front end takes).
    #[error("LiveSynth: level meter: {0}")]
    Level(#[from] LevelError),
}

impl LiveSynthError {
    /// A JavaScript `RangeError` for a calibration value out of range, an `Error` otherwise.
    fn into_js(self) -> JsValue {
        let message = self.to_string();
        match self {
            Self::CalibrationSeconds(_) | Self::NothingToWaitFor => {
                js_sys::RangeError::new(&message).into()
            }
            Self::Model(_) | Self::Features(_) | Self::Level(_) => {
                js_sys::Error::new(&message).into()
            }
        }
    }
}

/// The live normalisation for the constructor's calibration arguments: 0 adapts continuously;
/// a length in [`CALIBRATION_SECONDS`] calibrates on that much input, the face moving meanwhile
/// or, with `wait`, closed until the calibration is over (the paper's real-time mode,
/// `lipsync synth --realtime --calibrate-wait`).
pub fn live_normalisation(
    calibrate_seconds: f32,
    wait: bool,
) -> Result<Normalisation, LiveSynthError> {
    if calibrate_seconds == 0.0 {
        return if wait {
            Err(LiveSynthError::NothingToWaitFor)
        } else {
            Ok(realtime::adaptive())
        };
    }
    if !CALIBRATION_SECONDS.contains(&calibrate_seconds) {
        return Err(LiveSynthError::CalibrationSeconds(calibrate_seconds));
    }
    let seconds = calibrate_seconds;
    Ok(if wait {
        Normalisation::WaitingCalibration { seconds }
    } else {
        Normalisation::Calibrate { seconds }
    })
}

/// Writes a live face: the record of [`write_face`] with its own time and kind.
fn write_live_face(out: &mut [f32], f: &LiveFace) {
    write_face(out, &f.face);
    out[AUDIO_END_SLOT] = f.audio_end_ms as f32;
    out[KIND_SLOT] = match f.kind {
        FaceKind::Decision => 0.0,
        FaceKind::Provisional => 1.0,
    };
}

/// Writes a decision; its audio ends with its 40 ms.
fn write_face(out: &mut [f32], f: &FaceFrame) {
    let (source, unit, position) = match f.source {
        Source::Silence => (0.0, -1.0, -1.0),
        Source::Sequence { sequence, position } => (1.0, sequence as f32, position as f32),
        Source::State { state } => (2.0, state as f32, -1.0),
    };
    out[0] = f.index as f32;
    out[1] = f.shape.lip_height();
    out[2] = f.shape.lip_width();
    out[3] = source;
    out[4] = unit;
    out[5] = position;
    out[6] = f.log_prob;
    out[7..AUDIO_END_SLOT].copy_from_slice(&f.shape.xy);
    out[AUDIO_END_SLOT] = ((f.index + 1) * u64::from(FACE_FRAME_MS)) as f32;
    out[KIND_SLOT] = 0.0;
}

fn read_face(rec: &[f32]) -> FaceFrame {
    let source = match rec[3] as i32 {
        1 => Source::Sequence {
            sequence: rec[4] as u16,
            position: rec[5] as u8,
        },
        2 => Source::State {
            state: rec[4] as u16,
        },
        _ => Source::Silence,
    };
    let mut shape = FaceShape::default();
    shape.xy.copy_from_slice(&rec[7..AUDIO_END_SLOT]);
    FaceFrame {
        index: rec[0] as u64,
        shape,
        source,
        log_prob: rec[6],
    }
}

fn flatten(frames: &[FaceFrame]) -> Vec<f32> {
    let mut out = vec![0.0f32; frames.len() * FACE_STRIDE];
    for (rec, f) in out.chunks_exact_mut(FACE_STRIDE).zip(frames) {
        write_face(rec, f);
    }
    out
}

fn unflatten(flat: &[f32]) -> Vec<FaceFrame> {
    flat.chunks_exact(FACE_STRIDE).map(read_face).collect()
}

/// Numbers per face record (see the module docs).
#[wasm_bindgen(js_name = faceStride)]
pub fn face_stride() -> usize {
    FACE_STRIDE
}

/// Where the front end's next acoustic frame completes: it is analysed as soon as the input
/// reaches the end of its window ([`FrameTiming::window_end`]), the moment a face can come.
struct FrameClock {
    timing: FrameTiming,
    /// Samples pushed since the start (or the last reset).
    written: u64,
    /// The next frame to be analysed.
    next_frame: u64,
}

impl FrameClock {
    fn advance(&mut self, samples: usize) {
        self.written += samples as u64;
        while self.timing.window_end(self.next_frame) <= self.written as i64 {
            self.next_frame += 1;
        }
    }

    /// Samples still missing before the next frame is analysed (at least 1).
    fn samples_needed(&self) -> usize {
        (self.timing.window_end(self.next_frame) - self.written as i64).max(1) as usize
    }

    fn reset(&mut self) {
        self.written = 0;
        self.next_frame = 0;
    }
}

/// Live lip sync: quanta in, faces and the 10 ms levels out: one decision per 40 ms and a
/// provisional face after every 10 ms frame in between (`kind` 1). One call does the engine
/// and the level meter on the same samples, and [`samples_needed`](Self::samples_needed) says
/// how many samples the next frame still needs, so the worklet gathers quanta in the input
/// buffer and calls once per 10 ms frame with no face later than quantum by quantum. Nothing is
/// allocated after construction, so wasm memory never grows and views of it stay valid.
#[wasm_bindgen]
pub struct LiveSynth {
    synth: RealtimeSynth,
    levels: super::StreamLevels,
    frames: FrameClock,
    input: Vec<f32>,
    faces: Vec<f32>,
    face_count: usize,
    dropped: u32,
    /// The calibration mutes the faces until it is over.
    waits: bool,
    panic_armed: bool,
}

#[wasm_bindgen]
impl LiveSynth {
    /// Parses `model_bytes` and prepares live synthesis at `sample_rate` Hz. With
    /// `calibrate_seconds` 0 running means adapt continuously from the model's stream priors;
    /// with a length in 0.1..=600 s the first seconds of input calibrate the silence threshold
    /// and the means while the face already moves, or, with `wait_for_calibration` true, while
    /// the mouth stays closed (the paper's real-time mode; `undefined` = false). Other values
    /// throw a `RangeError` naming the argument; a bad model or sample rate throws an `Error`.
    /// Faces are decoded with [`RealtimeOptions::live`] (early faces, 20 ms sooner than the
    /// paper's decoder, and the provisional faces on the 10 ms grid).
    #[wasm_bindgen(constructor)]
    pub fn new(
        model_bytes: &[u8],
        sample_rate: u32,
        calibrate_seconds: f32,
        smooth: bool,
        wait_for_calibration: Option<bool>,
    ) -> Result<LiveSynth, JsValue> {
        let wait = wait_for_calibration.unwrap_or(false);
        live_normalisation(calibrate_seconds, wait)
            .and_then(|norm| {
                let model = from_bytes(model_bytes)?;
                Self::with_model(model, sample_rate, norm, smooth)
            })
            .map_err(LiveSynthError::into_js)
    }

    fn with_model(
        model: Model,
        sample_rate: u32,
        norm: Normalisation,
        smooth: bool,
    ) -> Result<LiveSynth, LiveSynthError> {
        let waits = matches!(norm, Normalisation::WaitingCalibration { .. });
        let smoothing = if smooth {
            SmoothingSettings::default()
        } else {
            SmoothingSettings::off()
        };
        let options = RealtimeOptions {
            smoothing,
            ..RealtimeOptions::live()
        };
        let synth = RealtimeSynth::new(model, sample_rate, norm, options)?;
        let timing = FrameTiming::new(sample_rate, &synth.model().frontend);
        let meter = RmsMeter::new(sample_rate)?;
        Ok(LiveSynth {
            synth,
            levels: super::StreamLevels::new(meter, LIVE_INPUT_CAPACITY),
            frames: FrameClock {
                timing,
                written: 0,
                next_frame: 0,
            },
            input: vec![0.0; LIVE_INPUT_CAPACITY],
            faces: vec![0.0; LIVE_FACE_CAPACITY * FACE_STRIDE],
            face_count: 0,
            dropped: 0,
            waits,
            panic_armed: false,
        })
    }

    /// Whether the mouth stays closed during the calibration (`wait_for_calibration`).
    pub fn waits_for_calibration(&self) -> bool {
        self.waits
    }

    /// Byte address of the input buffer ([`input_capacity`](Self::input_capacity) samples).
    pub fn input_ptr(&mut self) -> *mut f32 {
        self.input.as_mut_ptr()
    }

    /// Samples the input buffer holds.
    pub fn input_capacity(&self) -> usize {
        self.input.len()
    }

    /// Consumes the first `len` input samples; returns the number of faces completed, readable
    /// at [`faces_ptr`](Self::faces_ptr); the 10 ms levels they completed are at
    /// [`levels_ptr`](Self::levels_ptr). A `len` beyond the buffer is clamped and counted in
    /// [`dropped`](Self::dropped), so the audio thread never sees an exception.
    pub fn process(&mut self, len: usize) -> usize {
        if std::mem::take(&mut self.panic_armed) {
            panic!("LiveSynth.process: panic requested by the test hook");
        }
        let len = super::clamp_to_buffer(len, self.input.len(), &mut self.dropped);
        self.levels.push(&self.input[..len]);
        self.frames.advance(len);
        self.face_count = 0;
        let faces = &mut self.faces;
        let count = &mut self.face_count;
        let dropped = &mut self.dropped;
        self.synth
            .push_live(&self.input[..len], &mut |f: &LiveFace| {
                if *count < LIVE_FACE_CAPACITY {
                    write_live_face(
                        &mut faces[*count * FACE_STRIDE..(*count + 1) * FACE_STRIDE],
                        f,
                    );
                    *count += 1;
                } else {
                    *dropped = dropped.saturating_add(1);
                }
            });
        self.face_count
    }

    /// Byte address of the face records completed by the last `process` call.
    pub fn faces_ptr(&self) -> *const f32 {
        self.faces.as_ptr()
    }

    /// Number of 10 ms levels (linear RMS, full scale 1) completed by the last `process` call.
    pub fn level_count(&self) -> usize {
        self.levels.completed().len()
    }

    /// Byte address of those levels; it never changes (allocated once at its full size).
    pub fn levels_ptr(&self) -> *const f32 {
        self.levels.ptr()
    }

    /// Samples still missing before the front end analyses its next 10 ms frame (at least 1),
    /// the only moment a face can come: a caller that gathers this many before calling
    /// [`process`](Self::process) gets every face at the same sample as one calling per
    /// quantum. The levels' own boundaries lie elsewhere; they come with the next frame.
    pub fn samples_needed(&self) -> usize {
        self.frames.samples_needed()
    }

    /// Test hook: the next [`process`](Self::process) call panics (see
    /// [`LevelMeter::panic_on_next_process`](super::LevelMeter::panic_on_next_process)).
    pub fn panic_on_next_process(&mut self) {
        self.panic_armed = true;
    }

    /// Calls that overflowed a buffer (input clamped or faces dropped); 0 in normal use.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }

    /// Calibration progress 0..1 (1 when adaptive or done).
    pub fn calibration_progress(&self) -> f32 {
        self.synth.calibration_progress()
    }

    /// Starts over: new calibration, no previous face, levels from frame 0.
    pub fn reset(&mut self) {
        self.synth.reset();
        self.levels.reset();
        self.frames.reset();
    }
}

/// A WAV file decoded by the command line's decoder and mixed to mono (for playing a file the
/// browser cannot decode, such as 64-bit float WAV).
#[wasm_bindgen]
pub struct DecodedWav {
    samples: Vec<f32>,
    sample_rate: u32,
}

#[wasm_bindgen]
impl DecodedWav {
    /// Decodes `wav_bytes`; a file the decoder declines rejects with an `AudioDecodeError`.
    #[wasm_bindgen(constructor)]
    pub fn new(wav_bytes: &[u8]) -> Result<DecodedWav, JsValue> {
        let audio = decode_bytes(wav_bytes, Some("wav")).map_err(audio_decode_error)?;
        Ok(DecodedWav {
            samples: audio.samples,
            sample_rate: audio.sample_rate,
        })
    }

    /// The mono samples (a copy).
    pub fn samples(&self) -> Vec<f32> {
        self.samples.clone()
    }

    /// Sample rate in Hz.
    pub fn sample_rate(&self) -> u32 {
        self.sample_rate
    }
}

/// A decoding error as a JS `Error` named `AudioDecodeError`, so callers can tell it from a
/// synthesis error and decode the file another way.
fn audio_decode_error(e: impl std::fmt::Display) -> JsValue {
    let error = js_sys::Error::new(&e.to_string());
    error.set_name("AudioDecodeError");
    JsValue::from(error)
}

/// Offline synthesis of whole recordings with one parsed model (for the Web Worker).
#[wasm_bindgen]
pub struct Synthesizer {
    model: Model,
    soft_temperature: f32,
    /// The warp search run before decoding (`None`: the paper's front end, no warp).
    vtln: Option<WarpSearch>,
}

/// The search of [`DEFAULT_VTLN`] with the default prior, as `lipsync synth` runs it.
fn default_vtln() -> Option<WarpSearch> {
    Vtln::parse(DEFAULT_VTLN)
        .ok()
        .and_then(|v| v.search(DEFAULT_WARP_PRIOR))
}

fn soft(t: f32) -> Option<f32> {
    (t > 0.0).then_some(t)
}

fn decode_settings(search: &str, soft_temperature: f32) -> Result<DecodeSettings, JsError> {
    let base = DecodeSettings {
        soft_temperature: soft(soft_temperature),
        ..DecodeSettings::recommended()
    };
    match search {
        "exact" => Ok(base),
        "paper" => Ok(DecodeSettings {
            search: SearchKind::Paper,
            ..base
        }),
        other => Err(JsError::new(&format!(
            "unknown search '{other}' (expected 'exact', 'paper' or 'realtime')"
        ))),
    }
}

#[wasm_bindgen]
impl Synthesizer {
    /// Parses a model file; errors say what is wrong (not a model, newer version, corrupted...).
    #[wasm_bindgen(constructor)]
    pub fn new(model_bytes: &[u8]) -> Result<Synthesizer, JsError> {
        Ok(Synthesizer {
            model: from_bytes(model_bytes).map_err(js_err)?,
            soft_temperature: DEFAULT_SOFT_TEMPERATURE,
            vtln: default_vtln(),
        })
    }

    /// Vocal-tract-length normalisation, as `lipsync synth --vtln`: `distortion` (the default:
    /// the front end's frequency warp that best fits the model's codebooks, searched over the
    /// recording), `likelihood`, a fixed warp factor such as `"1.1"`, or `off` (the paper's
    /// front end). A value it does not know throws a `RangeError` naming `vtln`.
    pub fn set_vtln(&mut self, mode: &str) -> Result<(), JsValue> {
        let vtln = Vtln::parse(mode)
            .map_err(|e| JsValue::from(js_sys::RangeError::new(&format!("vtln: {e}"))))?;
        self.vtln = vtln.search(DEFAULT_WARP_PRIOR);
        Ok(())
    }

    /// Sets the soft-output temperature (0 = the paper's hard decision).
    pub fn set_soft_temperature(&mut self, t: f32) {
        self.soft_temperature = t;
    }

    /// Face records for mono `samples` at `sample_rate`. `mode` is `exact`, `paper` (offline
    /// searches) or `realtime` (the live decoder with adaptive means, run over the file).
    /// `progress`, if given, is called with the fraction done.
    pub fn synthesize(
        &self,
        samples: &[f32],
        sample_rate: u32,
        mode: &str,
        smooth: bool,
        progress: Option<js_sys::Function>,
    ) -> Result<Vec<f32>, JsError> {
        let soft_temperature = self.soft_temperature;
        let smoothing = if smooth {
            SmoothingSettings::default()
        } else {
            SmoothingSettings::off()
        };
        let decode = if mode == "realtime" {
            DecodeSettings::recommended()
        } else {
            decode_settings(mode, soft_temperature)?
        };
        let warped = match &self.vtln {
            None => None,
            Some(search) => Some(
                search_warp(&self.model, samples, sample_rate, search, &decode).map_err(js_err)?,
            ),
        };
        let frames = if mode == "realtime" {
            run_realtime(
                &self.model,
                samples,
                sample_rate,
                realtime::adaptive(),
                RealtimeOptions {
                    smoothing,
                    soft_temperature: soft(soft_temperature),
                    warp: warped.as_ref().map_or(1.0, |(choice, _)| choice.warp),
                    ..RealtimeOptions::recommended()
                },
            )
            .map_err(js_err)?
        } else {
            let mut report = |fraction: f32| {
                if let Some(f) = &progress {
                    let _ = f.call1(&JsValue::NULL, &JsValue::from_f64(fraction as f64));
                }
            };
            match &warped {
                Some((_, analysis)) => {
                    synthesize_analysis(&self.model, analysis, &decode, &smoothing, &mut report)
                        .ok_or(SynthError::TooShort {
                            samples: samples.len(),
                            sample_rate,
                        })
                }
                None => synthesize_with_progress(
                    &self.model,
                    samples,
                    sample_rate,
                    &decode,
                    &smoothing,
                    &mut report,
                ),
            }
            .map_err(js_err)?
            .frames
        };
        Ok(flatten(&frames))
    }

    /// Decodes a WAV file with the same decoder as the command line, then synthesises it, so the
    /// track equals `lipsync synth` on the same file. A file the decoder declines (A-law, 64-bit
    /// float, an odd header...) rejects with an `Error` named `AudioDecodeError`, so the caller
    /// can tell it from a synthesis error and decode the file another way.
    pub fn synthesize_wav(
        &self,
        wav_bytes: &[u8],
        mode: &str,
        smooth: bool,
        progress: Option<js_sys::Function>,
    ) -> Result<Vec<f32>, JsValue> {
        let audio = decode_bytes(wav_bytes, Some("wav")).map_err(audio_decode_error)?;
        self.synthesize(&audio.samples, audio.sample_rate, mode, smooth, progress)
            .map_err(JsValue::from)
    }

    /// The face records as CSV, with the command line's columns and formatting.
    pub fn to_csv(&self, faces: &[f32]) -> String {
        output::to_csv(&unflatten(faces))
    }

    /// The closed-mouth shape used for silence (54 coordinates).
    pub fn silence_shape(&self) -> Vec<f32> {
        self.model.silence_shape.xy.to_vec()
    }

    /// Lip height at or below which the model counts a mouth as closed.
    pub fn closed_lip_height(&self) -> f32 {
        self.model.layout.closed_lip_height
    }

    /// Number of face states and sequences, as `[states, sequences]`.
    pub fn sizes(&self) -> Vec<u32> {
        vec![
            self.model.states.len() as u32,
            self.model.sequences.len() as u32,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::synthetic::speech_like;

    const RATE: u32 = 16_000;
    const QUANTUM: usize = 128;

    fn default_model() -> Model {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/default.lsm");
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
        from_bytes(&bytes).unwrap_or_else(|e| panic!("{path}: {e}"))
    }

    /// Every face record of `samples` streamed quantum by quantum through the input buffer, as
    /// the worklet does: (audio end in ms, source, lip height).
    fn stream(live: &mut LiveSynth, samples: &[f32]) -> Vec<(f32, f32, f32)> {
        let mut out = Vec::new();
        for block in samples.chunks(QUANTUM) {
            live.input[..block.len()].copy_from_slice(block);
            let n = live.process(block.len());
            for rec in live.faces[..n * FACE_STRIDE].chunks_exact(FACE_STRIDE) {
                out.push((rec[AUDIO_END_SLOT], rec[3], rec[1]));
            }
        }
        out
    }

    /// What the worklet gets from `samples`: every face record and level with the number of the
    /// quantum at which it came, calling [`LiveSynth::process`] for every quantum or, with
    /// `gather`, only once the input buffer holds [`LiveSynth::samples_needed`] samples.
    #[allow(clippy::type_complexity)]
    fn worklet_stream(
        live: &mut LiveSynth,
        samples: &[f32],
        gather: bool,
    ) -> (Vec<(usize, Vec<f32>)>, Vec<(usize, f32)>, usize) {
        let (mut faces, mut levels, mut calls) = (Vec::new(), Vec::new(), 0);
        let mut pending = 0;
        let quanta = samples.len().div_ceil(QUANTUM);
        for (q, block) in samples.chunks(QUANTUM).enumerate() {
            live.input[pending..pending + block.len()].copy_from_slice(block);
            pending += block.len();
            // The last quantum hands on what is left, as a stream that goes on would later.
            if gather && pending < live.samples_needed() && q + 1 < quanta {
                continue;
            }
            let n = live.process(pending);
            calls += 1;
            pending = 0;
            for rec in live.faces[..n * FACE_STRIDE].chunks_exact(FACE_STRIDE) {
                faces.push((q, rec.to_vec()));
            }
            let at = live.levels_ptr();
            assert_eq!(at, live.levels.completed().as_ptr());
            levels.extend(live.levels.completed().iter().map(|&l| (q, l)));
        }
        (faces, levels, calls)
    }

    #[test]
    fn gathering_quanta_until_a_frame_is_due_changes_no_face_and_delays_none() {
        let model = default_model();
        for rate in [16_000, 44_100] {
            let samples = speech_like(rate, 2.0, 3);
            let build = || {
                let norm = live_normalisation(0.0, false).expect("adaptive");
                LiveSynth::with_model(model.clone(), rate, norm, true).expect("live synthesiser")
            };
            let mut each = build();
            let mut gathered = build();
            for round in 0..2 {
                let (faces, levels, calls) = worklet_stream(&mut each, &samples, false);
                let (faces_g, levels_g, calls_g) = worklet_stream(&mut gathered, &samples, true);
                assert!(faces.len() > 150, "{rate} Hz: {} faces", faces.len());
                // The same records, bit for bit, at the same quanta.
                assert_eq!(faces, faces_g, "{rate} Hz, round {round}");
                // Levels: the same values, each at most one 10 ms frame (and a quantum) later.
                assert_eq!(levels.len(), levels_g.len());
                let frame_quanta = (rate as usize / 100).div_ceil(QUANTUM) + 1;
                for ((q, level), (q_g, level_g)) in levels.iter().zip(&levels_g) {
                    assert_eq!(level.to_bits(), level_g.to_bits());
                    assert!(
                        q_g >= q && q_g - q <= frame_quanta,
                        "{rate} Hz: quantum {q} -> {q_g}"
                    );
                }
                // One call per 10 ms frame instead of one per quantum.
                let frames = samples.len() * 100 / rate as usize;
                assert!(calls_g <= frames + 2, "{rate} Hz: {calls_g} calls");
                assert_eq!(calls, samples.len().div_ceil(QUANTUM));
                each.reset();
                gathered.reset();
            }
        }
    }

    #[test]
    fn calibration_arguments_map_to_the_front_ends_normalisations() {
        assert_eq!(
            live_normalisation(0.0, false).expect("adaptive"),
            realtime::adaptive()
        );
        assert_eq!(
            live_normalisation(3.0, false).expect("calibration"),
            Normalisation::Calibrate { seconds: 3.0 }
        );
        assert_eq!(
            live_normalisation(3.0, true).expect("waiting calibration"),
            Normalisation::WaitingCalibration { seconds: 3.0 }
        );
        for bad in [f32::NAN, -1.0, 0.05, 601.0, f32::INFINITY] {
            for wait in [false, true] {
                let e = live_normalisation(bad, wait).expect_err("out of range");
                assert!(matches!(e, LiveSynthError::CalibrationSeconds(_)), "{e}");
                assert!(e.to_string().contains("calibrate_seconds"), "{e}");
            }
        }
        let e = live_normalisation(0.0, true).expect_err("nothing to wait for");
        assert!(matches!(e, LiveSynthError::NothingToWaitFor));
        assert!(e.to_string().contains("wait_for_calibration"), "{e}");
    }

    #[test]
    fn the_waiting_calibration_keeps_the_mouth_closed_until_it_is_over() {
        let model = default_model();
        let samples = speech_like(RATE, 3.0, 5);
        let seconds = 1.5;
        let build = |wait| {
            let norm = live_normalisation(seconds, wait).expect("valid calibration");
            LiveSynth::with_model(model.clone(), RATE, norm, true).expect("live synthesiser")
        };
        let first_voiced = |faces: &[(f32, f32, f32)]| {
            faces
                .iter()
                .find(|f| f.1 != 0.0)
                .map(|f| f.0)
                .expect("the speech-like signal voices a face")
        };
        let calibration_ms = seconds * 1000.0;

        let mut waiting = build(true);
        assert!(waiting.waits_for_calibration());
        for _ in 0..2 {
            // After a reset the calibration starts over and the mouth waits again.
            let faces = stream(&mut waiting, &samples);
            let during: Vec<_> = faces.iter().filter(|f| f.0 <= calibration_ms).collect();
            assert!(during.len() > 100, "{} faces in the period", during.len());
            assert!(
                during.iter().all(|f| f.1 == 0.0),
                "a face voiced while waiting"
            );
            let shut = during[0].2;
            assert!(
                during.iter().all(|f| f.2 == shut),
                "the mouth moved while waiting"
            );
            let voiced = first_voiced(&faces);
            assert!(
                voiced > calibration_ms && voiced < calibration_ms + 500.0,
                "first voiced face at {voiced} ms"
            );
            waiting.reset();
        }

        // Without the wait the same calibration lets the face move from the first syllable.
        let mut moving = build(false);
        assert!(!moving.waits_for_calibration());
        let voiced = first_voiced(&stream(&mut moving, &samples));
        assert!(voiced < 600.0, "first voiced face at {voiced} ms");
        assert_eq!(moving.dropped(), 0);
    }

    // The transforms and the file reader are native-only; the wasm half of this equality is
    // tests/wasm_synth.rs.
    #[cfg(not(target_arch = "wasm32"))]
    #[test]
    fn file_synthesis_searches_the_warp_as_the_command_line_does() {
        let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/models/default.lsm"))
            .expect("default model");
        let model = default_model();
        // A recorded voice with its formants lowered by a fifth: the search warps it back.
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/frontend/reference_16k.wav"
        );
        let voice = crate::audio::decode::decode_file(std::path::Path::new(path)).expect("voice");
        assert_eq!(voice.sample_rate, RATE);
        let samples = crate::audio::transform::warp_formants(&voice.samples, RATE, 0.8);
        let decode = DecodeSettings {
            soft_temperature: Some(DEFAULT_SOFT_TEMPERATURE),
            ..DecodeSettings::recommended()
        };
        let smoothing = SmoothingSettings::default();
        let track = |warp: crate::decoding::WarpMode| {
            crate::decoding::synthesize_warped(&model, &samples, RATE, warp, &decode, &smoothing)
                .expect("synthesis")
        };
        let mut synth = Synthesizer::new(&bytes).expect("model parses");
        let searched = track(crate::decoding::WarpMode::Search(&WarpSearch::recommended()));
        assert_ne!(searched.1, 1.0, "the search keeps the unwarped front end");
        let by_default = synth
            .synthesize(&samples, RATE, "exact", true, None)
            .expect("default synthesis");
        assert_eq!(by_default, flatten(&searched.0.frames));
        synth.set_vtln("off").expect("off is a mode");
        let off = synth
            .synthesize(&samples, RATE, "exact", true, None)
            .expect("synthesis");
        assert_eq!(
            off,
            flatten(&track(crate::decoding::WarpMode::Fixed(1.0)).0.frames)
        );
        assert_ne!(off, by_default);
        synth.set_vtln("1.1").expect("a warp factor is a mode");
        let fixed = synth
            .synthesize(&samples, RATE, "exact", true, None)
            .expect("synthesis");
        assert_eq!(
            fixed,
            flatten(&track(crate::decoding::WarpMode::Fixed(1.1)).0.frames)
        );
    }
}
