//! The synthesis case shared by the native and the wasm test: the default model on a fixed
//! speech-like signal, in the three modes, the file decoder with its warp search (VTLN, as
//! `lipsync synth` and the wasm `Synthesizer` run it) and the live stream with its provisional
//! faces, flattened to f32 values.

use lipsync_hmm::decoding::{
    realtime, run_realtime, synthesize, synthesize_warped, DecodeSettings, FaceFrame, FaceKind,
    LiveFace, RealtimeOptions, RealtimeSynth, SearchKind, WarpMode, WarpSearch,
};
use lipsync_hmm::features::synthetic::speech_like;
use lipsync_hmm::model::from_bytes;
use lipsync_hmm::smoothing::SmoothingSettings;

pub const MODEL: &[u8] = include_bytes!("../../models/default.lsm");

fn flatten(frames: &[FaceFrame], out: &mut Vec<f32>) {
    for f in frames {
        out.push(f.index as f32);
        out.push(f.log_prob);
        out.extend_from_slice(&f.shape.xy);
    }
}

/// Exact, paper and real-time tracks of 3 s of a speech-like signal at 22.05 kHz, with the
/// paper's settings and then with the product's (soft output, voicing, refiners).
pub fn synth_values() -> Vec<f32> {
    let model = from_bytes(MODEL).expect("default model parses");
    let rate = 22_050;
    let samples = speech_like(rate, 3.0, 11);
    let mut out = Vec::new();
    for search in [SearchKind::Exact, SearchKind::Paper] {
        let d = DecodeSettings {
            search,
            ..DecodeSettings::default()
        };
        let t = synthesize(&model, &samples, rate, &d, &SmoothingSettings::default())
            .expect("synthesis");
        flatten(&t.frames, &mut out);
    }
    let rt = run_realtime(
        &model,
        &samples,
        rate,
        realtime::adaptive(),
        RealtimeOptions::default(),
    )
    .expect("real time");
    flatten(&rt, &mut out);
    let t = synthesize(
        &model,
        &samples,
        rate,
        &DecodeSettings::recommended(),
        &SmoothingSettings::default(),
    )
    .expect("recommended synthesis");
    flatten(&t.frames, &mut out);
    let live = run_realtime(
        &model,
        &samples,
        rate,
        realtime::adaptive(),
        RealtimeOptions::live(),
    )
    .expect("live real time");
    flatten(&live, &mut out);
    // The worklet's stream: decisions and the provisional faces between them, cold start.
    let mut synth = RealtimeSynth::new(model, rate, realtime::adaptive(), RealtimeOptions::live())
        .expect("live synthesiser");
    let mut fine = Vec::new();
    for block in samples.chunks(128) {
        synth.push_live(block, &mut |f: &LiveFace| fine.push(*f));
    }
    for f in &fine {
        out.push(match f.kind {
            FaceKind::Decision => 0.0,
            FaceKind::Provisional => 1.0,
        });
        out.push(f.audio_end_ms as f32);
    }
    let faces: Vec<FaceFrame> = fine.iter().map(|f| f.face).collect();
    flatten(&faces, &mut out);
    let (warped, warp) = synthesize_warped(
        &synth_model(),
        &samples,
        rate,
        WarpMode::Search(&WarpSearch::recommended()),
        &DecodeSettings::recommended(),
        &SmoothingSettings::default(),
    )
    .expect("synthesis with the warp search");
    out.push(warp);
    flatten(&warped.frames, &mut out);
    out
}

fn synth_model() -> lipsync_hmm::model::Model {
    from_bytes(MODEL).expect("default model parses")
}
