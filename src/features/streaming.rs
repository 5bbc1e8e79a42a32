//! Streaming front end: push sample blocks of any size, receive 10 ms feature frames.
//!
//! A frame is analysed as soon as its window is complete and emitted once the delta window has
//! its lookahead (`delta_window` frames, 0 with causal deltas). With [`Normalisation::Fixed`] the
//! output is bit-identical to [`analyse`](super::analyse) with the same means and threshold,
//! whatever the block sizes: both call the same frame analyser on the same window contents, the
//! same normalisation and the same delta kernel. Nothing is allocated after [`StreamingFrontEnd::new`].

use super::analyser::FrameAnalyser;
use super::config::{FrontEndConfig, MeanScope};
use super::deltas::DeltaKernel;
use super::error::FeatureError;
use super::normalise::{
    compute_means_with_threshold, compute_spread_with_threshold, normalise, scales_for,
    Normalisation, RunningMeans,
};
use super::priors::StreamPriors;
use super::silence::{db_to_log_energy, EnergyHistogram, FadingHistogram, LoneMode};
use super::timing::FrameTiming;
use super::vtln::check_warp;
use super::vtln_live::{LiveWarp, LiveWarpSettings, WarpReference};
use super::{FeatureFrame, RawFrame, RAW_DIMS};

/// Largest group for [`StreamingFrontEnd::set_emit_groups`].
const MAX_GROUP: usize = 8;

/// Time constant of the histogram of recent frames that notices a sudden change of level.
const RECENT_SECONDS: f64 = 0.3;
/// A learnt threshold this far (dB) above the one the recent frames' two modes give, with both
/// modes under it, is a drop of level (a microphone's gain, a speaker walking off), not speech
/// getting softer.
const LEVEL_CHANGE_DB: f32 = 20.0;
/// Frames between two looks at the recent histogram (the look costs a scan of its bins).
const LEVEL_CHECK_FRAMES: u64 = 10;
/// Voiced frames a stream must have heard before a drop of level can be told: without speech at
/// the old level there is nothing to drop from (a cold stream is left to its own rules).
const LEVEL_MIN_VOICED_FRAMES: u64 = 100;

/// One output frame of the streaming front end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamFrame {
    /// Frame number since the start of the stream (frame `k` is centred at `(10k + 5)` ms).
    pub index: u64,
    /// Normalised 27-D features.
    pub features: FeatureFrame,
    /// Raw (not normalised) log energy of the frame.
    pub log_energy: f32,
    /// `log_energy` is at or above the current silence threshold.
    pub voiced: bool,
    /// The frame lies in the calibration period: its normalisation is provisional (never set
    /// in the adaptive mode, which has no warm-up).
    pub calibrating: bool,
    /// The frame lies in a [`Normalisation::WaitingCalibration`] period: decoders show silence
    /// for it (the paper's real-time mode).
    pub muted: bool,
    /// A preview (see [`StreamingFrontEnd::set_previews`]): frame `index` as known before its
    /// group is complete, its deltas seeing it repeated. The same frame comes again, final,
    /// when the group is emitted.
    pub preview: bool,
}

#[derive(Clone, Copy)]
enum Mode {
    Fixed,
    Calibrate { frames: usize },
    Calibrated,
    Adaptive { decay: f32 },
}

/// Means and threshold, and how they are learnt. Buffers are allocated once in `new`;
/// `restart` reuses them.
struct NormState {
    initial: Normalisation,
    mode: Mode,
    /// What the provisional means lean on before the stream has heard speech.
    priors: Option<StreamPriors>,
    /// Calibration frames are muted (the paper's waiting calibration).
    waits: bool,
    scope: MeanScope,
    /// Divide by the standard deviations as well ([`FrontEndConfig::normalise_variance`]).
    normalise_variance: bool,
    means: RawFrame,
    /// Factors after the means are subtracted (ones without variance normalisation).
    scales: RawFrame,
    threshold: f32,
    /// The calibration's histogram (exactly the batch one).
    histogram: EnergyHistogram,
    /// The adaptive mode's fading histogram.
    fading: FadingHistogram,
    /// The last second or so of frames (adaptive and calibrated modes), to notice a sudden
    /// drop of level that the learnt threshold would take many seconds to follow.
    recent: FadingHistogram,
    recent_decay: f32,
    /// Frames at or above the threshold of their time, since the stream started.
    voiced_heard: u64,
    /// The quieter of the two modes the calibration's threshold lies between (the pauses).
    calibrated_floor: Option<f32>,
    calibration: Vec<RawFrame>,
    running: RunningMeans,
    warmup_frames: u64,
    frames_seen: u64,
    /// Frames of the current stream with a lower index are flagged `calibrating`.
    calibrating_until: u64,
}

impl NormState {
    fn new(norm: &Normalisation, cfg: &FrontEndConfig, priors: Option<StreamPriors>) -> Self {
        let frames_per_second = 1000.0 / f64::from(cfg.frame_ms);
        let to_frames = |seconds: f32| {
            (libm::floor(f64::from(seconds) * frames_per_second + 0.5) as u64).max(1)
        };
        let (mode, warmup_frames) = match *norm {
            Normalisation::Fixed { .. } => (Mode::Fixed, 0),
            Normalisation::Calibrate { seconds }
            | Normalisation::WaitingCalibration { seconds } => {
                let frames = to_frames(seconds);
                (
                    Mode::Calibrate {
                        frames: frames as usize,
                    },
                    frames,
                )
            }
            Normalisation::Adaptive { time_constant_s } => {
                let horizon = to_frames(time_constant_s);
                let decay = libm::expf(-1.0 / horizon as f32);
                (Mode::Adaptive { decay }, horizon)
            }
        };
        let lone_noise = priors.is_some();
        let calibration_capacity = match mode {
            Mode::Calibrate { frames } => frames,
            _ => 0,
        };
        let mut state = Self {
            initial: norm.clone(),
            mode,
            priors,
            waits: matches!(norm, Normalisation::WaitingCalibration { .. }),
            scope: cfg.mean_scope,
            normalise_variance: cfg.normalise_variance,
            means: [0.0; RAW_DIMS],
            scales: [1.0; RAW_DIMS],
            threshold: 0.0,
            histogram: EnergyHistogram::new(cfg),
            fading: {
                let mut fading = FadingHistogram::new(cfg);
                if lone_noise {
                    fading.set_lone_mode(LoneMode::Noise);
                }
                fading
            },
            recent: FadingHistogram::new(cfg),
            recent_decay: libm::expf(-1.0 / (RECENT_SECONDS * frames_per_second) as f32),
            voiced_heard: 0,
            calibrated_floor: None,
            calibration: Vec::with_capacity(calibration_capacity),
            running: RunningMeans::new(1),
            warmup_frames,
            frames_seen: 0,
            calibrating_until: 0,
        };
        state.restart();
        state
    }

    /// Forgets everything learnt; allocates nothing.
    fn restart(&mut self) {
        self.histogram.clear();
        self.fading.clear();
        self.recent.clear();
        self.voiced_heard = 0;
        self.calibrated_floor = None;
        self.calibration.clear();
        self.frames_seen = 0;
        self.calibrating_until = match self.mode {
            Mode::Adaptive { .. } => 0,
            _ => self.warmup_frames,
        };
        match self.initial {
            Normalisation::Fixed {
                means,
                threshold,
                scales,
            } => {
                self.means = means;
                self.threshold = threshold;
                self.scales = scales;
            }
            Normalisation::Calibrate { .. }
            | Normalisation::WaitingCalibration { .. }
            | Normalisation::Adaptive { .. } => {
                self.mode = match self.mode {
                    Mode::Calibrated => Mode::Calibrate {
                        frames: self.warmup_frames as usize,
                    },
                    other => other,
                };
                self.threshold = self.histogram.threshold();
                self.means = match &self.priors {
                    Some(p) => p.blend(&[0.0; RAW_DIMS], 0, self.threshold),
                    None => [0.0; RAW_DIMS],
                };
                self.scales = match &self.priors {
                    Some(p) if self.normalise_variance => p.blend_scales(&[0.0; RAW_DIMS], 0),
                    _ => [1.0; RAW_DIMS],
                };
                // Calibration averages plainly; adaptive switches to an exponential average
                // after its time constant.
                let horizon = match self.mode {
                    Mode::Adaptive { .. } => self.warmup_frames,
                    _ => u64::MAX,
                };
                self.running = RunningMeans::new(horizon);
            }
        }
    }

    /// Takes a new raw frame into account before frames are emitted.
    fn observe(&mut self, raw: &RawFrame) {
        self.frames_seen += 1;
        let calibration_done = match self.mode {
            Mode::Fixed => return,
            Mode::Calibrated => {
                self.count_recent(raw);
                if let Some(shift) = self.level_change() {
                    self.threshold += shift;
                    self.means[0] += shift;
                    self.calibrated_floor = self.calibrated_floor.map(|f| f + shift);
                }
                return;
            }
            Mode::Calibrate { frames } => {
                self.count_recent(raw);
                self.calibration.push(*raw);
                self.calibration.len() >= frames
            }
            Mode::Adaptive { decay } => {
                self.fading.decay(decay);
                self.fading.add(raw[0]);
                self.threshold = self.fading.threshold();
                self.count_recent(raw);
                if let Some(shift) = self.level_change() {
                    // Start over from what the recent frames say, without what is left of the
                    // louder level in them; the energy the running means have learnt moves
                    // with the level (the cepstra do not depend on it).
                    self.fading.copy_below(&self.recent, self.threshold);
                    self.threshold = self.fading.threshold();
                    self.running.shift(0, shift);
                }
                self.track_provisional(raw);
                return;
            }
        };
        self.histogram.add(raw[0]);
        // With priors the provisional threshold reads a lone mode as the room's noise, as the
        // adaptive mode does; the calibration's final threshold is the batch one.
        self.threshold = if self.priors.is_some() {
            self.histogram.threshold_lone_noise()
        } else {
            self.histogram.threshold()
        };
        self.track_provisional(raw);
        if calibration_done {
            self.finish_calibration();
        }
    }

    fn count_recent(&mut self, raw: &RawFrame) {
        self.recent.decay(self.recent_decay);
        self.recent.add(raw[0]);
        self.voiced_heard += u64::from(raw[0] >= self.threshold);
    }

    /// Every few frames, once the stream has heard [`LEVEL_MIN_VOICED_FRAMES`] voiced frames,
    /// looks for a sudden drop of level: the recent frames form two modes (speech and pauses)
    /// that both lie under the learnt threshold, the quieter one at least [`LEVEL_CHANGE_DB`]
    /// under the quieter mode the threshold was learnt from (the old pauses), and the threshold
    /// between them that far below the learnt one. Returns the shift of the threshold
    /// (log-energy units, negative). Speech that merely got softer keeps its louder mode above
    /// the threshold; a pause has one mode at the old floor or none; a threshold from the
    /// one-mode rule has no floor to drop from; a rise of level needs no help (the louder
    /// frames are voiced and the learnt statistics follow them).
    fn level_change(&self) -> Option<f32> {
        if self.frames_seen % LEVEL_CHECK_FRAMES != 0 || self.voiced_heard < LEVEL_MIN_VOICED_FRAMES
        {
            return None;
        }
        let floor = match self.mode {
            Mode::Adaptive { .. } => self.fading.two_modes()?.0,
            Mode::Calibrated => self.calibrated_floor?,
            Mode::Fixed | Mode::Calibrate { .. } => return None,
        };
        let (lower, upper) = self.recent.two_modes()?;
        let shift = 0.5 * (lower + upper) - self.threshold;
        let change = db_to_log_energy(LEVEL_CHANGE_DB);
        (upper < self.threshold && lower <= floor - change && shift <= -change).then_some(shift)
    }

    /// Updates the running means with `raw` (against the threshold just updated) and the
    /// provisional means and scales: the running ones, blended with the priors when there are
    /// priors. Without priors the first frame is taken whatever it is, so that there are means
    /// at all, and the scales wait for a second frame.
    fn track_provisional(&mut self, raw: &RawFrame) {
        let in_scope = self.scope == MeanScope::AllFrames || raw[0] >= self.threshold;
        match &self.priors {
            Some(p) => {
                if in_scope {
                    self.running.update(raw);
                }
                self.means = p.blend(&self.running.means(), self.running.count(), self.threshold);
                if self.normalise_variance {
                    self.scales = p.blend_scales(&self.running.variances(), self.running.count());
                }
            }
            None => {
                if in_scope || self.running.count() == 0 {
                    self.running.update(raw);
                    self.means = self.running.means();
                    if self.normalise_variance && self.running.count() >= 2 {
                        let spread = self.running.variances().map(libm::sqrtf);
                        self.scales = scales_for(&spread, true);
                    }
                }
            }
        }
    }

    /// Ends the calibration with the frames seen so far (all of them when it ran its course).
    fn finish_calibration(&mut self) {
        if matches!(self.mode, Mode::Calibrate { .. }) && !self.calibration.is_empty() {
            self.threshold = self.histogram.threshold();
            self.calibrated_floor = self.histogram.two_modes().map(|(lower, _)| lower);
            self.means =
                compute_means_with_threshold(&self.calibration, self.threshold, self.scope);
            let spread = compute_spread_with_threshold(
                &self.calibration,
                self.threshold,
                self.scope,
                &self.means,
            );
            self.scales = scales_for(&spread, self.normalise_variance);
            self.mode = Mode::Calibrated;
        }
    }

    fn progress(&self) -> f32 {
        match self.mode {
            Mode::Fixed | Mode::Calibrated | Mode::Adaptive { .. } => 1.0,
            Mode::Calibrate { .. } => {
                (self.frames_seen as f64 / self.warmup_frames as f64).min(1.0) as f32
            }
        }
    }

    fn is_calibrating(&self, index: u64) -> bool {
        index < self.calibrating_until
    }

    fn is_muted(&self, index: u64) -> bool {
        self.waits && self.is_calibrating(index)
    }

    /// A new stream starts: only the warm-up that is still missing is flagged in it.
    fn next_stream(&mut self) {
        self.calibrating_until = match self.mode {
            Mode::Fixed | Mode::Calibrated | Mode::Adaptive { .. } => 0,
            Mode::Calibrate { .. } => self.warmup_frames.saturating_sub(self.frames_seen),
        };
    }
}

/// The streaming front end. See the module documentation.
pub struct StreamingFrontEnd {
    cfg: FrontEndConfig,
    sample_rate: u32,
    timing: FrameTiming,
    analyser: FrameAnalyser,
    kernel: DeltaKernel,
    ring: Vec<f32>,
    written: u64,
    window: Vec<f32>,
    next_raw: u64,
    frames: Vec<RawFrame>,
    next_emit: u64,
    delta_window: Vec<RawFrame>,
    norm: NormState,
    non_finite: u64,
    /// Emit frames in aligned groups of this many, as soon as a group's last frame is analysed
    /// (see [`StreamingFrontEnd::set_emit_groups`]); 0 = each frame after its delta lookahead.
    group: u64,
    /// Emit every frame of a group as a preview as soon as it is analysed.
    previews: bool,
    /// The running warp estimate ([`StreamingFrontEnd::set_live_warp`]).
    live: Option<LiveWarp>,
}

impl StreamingFrontEnd {
    /// A front end for mono input at `sample_rate` without priors: until speech is heard the
    /// adaptive and calibrating modes subtract the first frames' means. All buffers are
    /// allocated here.
    pub fn new(
        sample_rate: u32,
        cfg: &FrontEndConfig,
        norm: Normalisation,
    ) -> Result<Self, FeatureError> {
        Self::with_priors(sample_rate, cfg, norm, None)
    }

    /// [`new`](Self::new) with a model's stream priors (see [`StreamPriors`]): the adaptive
    /// and calibrating modes start from them and blend into the stream's own means as voiced
    /// frames arrive. Fixed normalisation ignores them.
    pub fn with_priors(
        sample_rate: u32,
        cfg: &FrontEndConfig,
        norm: Normalisation,
        priors: Option<StreamPriors>,
    ) -> Result<Self, FeatureError> {
        cfg.validate_for_rate(sample_rate)?;
        norm.validate()?;
        if let Some(p) = &priors {
            p.validate()?;
        }
        let timing = FrameTiming::new(sample_rate, cfg);
        let kernel = DeltaKernel::new(cfg);
        Ok(Self {
            analyser: FrameAnalyser::new(sample_rate, cfg),
            ring: vec![0.0; timing.buffer_len()],
            window: vec![0.0; timing.buffer_len()],
            // Room for a delta window that reaches back from the first frame of a group.
            frames: vec![[0.0; 13]; kernel.len() + MAX_GROUP - 1],
            delta_window: vec![[0.0; 13]; kernel.len()],
            norm: NormState::new(&norm, cfg, priors),
            kernel,
            timing,
            cfg: cfg.clone(),
            sample_rate,
            written: 0,
            next_raw: 0,
            next_emit: 0,
            non_finite: 0,
            group: 0,
            previews: false,
            live: None,
        })
    }

    /// Beyond the paper, for lower latency: emits frames in aligned groups of `frames` (frames
    /// `g*frames ..` of the stream, e.g. the 4 frames of one 40 ms face) as soon as the group's
    /// last frame is analysed, instead of waiting for each frame's delta lookahead. The deltas
    /// of the group's last `delta_window` frames then see the group's last frame repeated, as
    /// batch analysis does at the end of a recording; the others are unchanged. Saves the
    /// lookahead (20 ms with the defaults) for the group's last frame. `0` or `1` restores the
    /// default; values are capped at 8. No effect with causal deltas (no lookahead).
    pub fn set_emit_groups(&mut self, frames: usize) {
        self.group = if frames > 1 && self.lookahead_frames() > 0 {
            frames.min(MAX_GROUP) as u64
        } else {
            0
        };
    }

    /// Beyond the paper: analyses every frame from now on with the frequency axis warped by
    /// `warp` (vocal-tract-length normalisation, [`super::vtln`]); 1 = no warp. Rebuilds the
    /// filter bank, so it allocates: call it before streaming, not per block. With fixed
    /// normalisation the output then equals batch [`super::analyse_warped`] bit for bit.
    pub fn set_warp(&mut self, warp: f32) -> Result<(), FeatureError> {
        check_warp(warp)?;
        self.analyser = FrameAnalyser::with_warps(self.sample_rate, &self.cfg, &[warp], 0);
        self.live = None;
        Ok(())
    }

    /// Beyond the paper: a running estimate of the warp that fits the model best
    /// ([`super::vtln_live`]), starting at no warp; `reference` holds the model's codebooks of
    /// c1..c5 and c6..c12. Allocates (call it before streaming); afterwards nothing is allocated
    /// per block. [`reset`](Self::reset) starts the estimate over; [`finish`](Self::finish) keeps
    /// it.
    pub fn set_live_warp(
        &mut self,
        settings: LiveWarpSettings,
        reference: WarpReference,
    ) -> Result<(), FeatureError> {
        let live = LiveWarp::new(settings, reference)?;
        self.analyser =
            FrameAnalyser::with_warps(self.sample_rate, &self.cfg, live.warps(), live.unwarped());
        self.live = Some(live);
        Ok(())
    }

    /// With [`set_live_warp`](Self::set_live_warp): how often the estimate has changed the
    /// warp since the stream started; `None` without a live estimate.
    pub fn live_warp_switches(&self) -> Option<u32> {
        self.live.as_ref().map(LiveWarp::switches)
    }

    /// The frequency warp in use ([`set_warp`](Self::set_warp)).
    pub fn warp(&self) -> f32 {
        self.analyser.warps()[self.analyser.active_warp()]
    }

    /// With emit groups ([`set_emit_groups`](Self::set_emit_groups)), also hands every frame
    /// but a group's last to the sink as soon as it is analysed, flagged `preview`, its deltas
    /// seeing it repeated (what a group ending there would give). Lets a decoder show a
    /// provisional face every frame between its decisions; the final frames are unchanged.
    pub fn set_previews(&mut self, on: bool) {
        self.previews = on;
    }

    /// Feeds a block of samples (any length, including 0) and hands every completed frame to
    /// `sink`, in order. NaN and infinite samples are replaced by 0 and counted
    /// ([`non_finite_samples`](Self::non_finite_samples)). Allocates nothing.
    pub fn push(&mut self, block: &[f32], sink: &mut impl FnMut(&StreamFrame)) {
        let ring_len = self.ring.len();
        let mut rest = block;
        while !rest.is_empty() {
            let needed = (self.timing.window_end(self.next_raw) - self.written as i64).max(1);
            let pos = (self.written % ring_len as u64) as usize;
            let take = rest.len().min(ring_len - pos).min(needed as usize);
            for (dst, &x) in self.ring[pos..pos + take].iter_mut().zip(&rest[..take]) {
                *dst = if x.is_finite() {
                    x
                } else {
                    self.non_finite += 1;
                    0.0
                };
            }
            self.written += take as u64;
            rest = &rest[take..];
            while self.timing.window_end(self.next_raw) <= self.written as i64 {
                self.analyse_next(sink);
            }
        }
    }

    /// Ends the stream: analyses the frames whose centre lies inside the input (their windows
    /// zero-padded past the end, as in batch), emits every pending frame (the last frame repeated
    /// for the delta window, as in batch) and makes the front end ready for a new stream. What
    /// the normalisation has learnt (calibration, running means) is kept; a calibration that has
    /// not run its course is completed with the frames it has.
    pub fn finish(&mut self, sink: &mut impl FnMut(&StreamFrame)) {
        let total = self.timing.frame_count(self.written);
        while self.next_raw < total {
            self.analyse_next(sink);
        }
        self.norm.finish_calibration();
        while self.next_emit < total {
            self.emit(self.next_emit, total - 1, sink);
        }
        self.norm.next_stream();
        self.restart_signal();
    }

    /// Back to the state right after [`new`](Self::new): signal, normalisation and counters.
    pub fn reset(&mut self) {
        self.restart_signal();
        self.norm.restart();
        if let Some(live) = &mut self.live {
            live.restart();
            self.analyser.set_active_warp(live.active());
        }
        self.non_finite = 0;
    }

    /// How far the calibration has come, 0..=1; 1 for fixed and adaptive normalisation (the
    /// adaptive mode has no warm-up).
    pub fn calibration_progress(&self) -> f32 {
        self.norm.progress()
    }

    /// Frames of lookahead the delta window costs (`delta_window`, or 0 with causal deltas).
    pub fn lookahead_frames(&self) -> usize {
        self.cfg.lookahead_frames()
    }

    /// Delay from the end of a frame's step to the moment it is emitted: the half window that
    /// reaches past the step plus the delta lookahead (27.5 ms with the defaults, 7.5 ms with
    /// causal deltas). With [`set_emit_groups`](Self::set_emit_groups) a group's last frame
    /// comes 7.5 ms after its step and the earlier ones wait for it.
    pub fn latency_ms(&self) -> f32 {
        self.lookahead_frames() as f32 * self.cfg.frame_ms
            + 0.5 * (self.cfg.window_ms - self.cfg.frame_ms)
    }

    /// Samples that were NaN or infinite and were replaced by 0 since construction or `reset`.
    pub fn non_finite_samples(&self) -> u64 {
        self.non_finite
    }

    /// The means currently subtracted.
    pub fn means(&self) -> RawFrame {
        self.norm.means
    }

    /// The factors the mean-free features are currently multiplied by (ones without variance
    /// normalisation).
    pub fn scales(&self) -> RawFrame {
        self.norm.scales
    }

    /// The current silence threshold on log energy.
    pub fn threshold(&self) -> f32 {
        self.norm.threshold
    }

    /// Input sample rate.
    pub fn sample_rate(&self) -> u32 {
        self.sample_rate
    }

    /// The configuration in use.
    pub fn config(&self) -> &FrontEndConfig {
        &self.cfg
    }

    fn restart_signal(&mut self) {
        self.ring.iter_mut().for_each(|x| *x = 0.0);
        self.written = 0;
        self.next_raw = 0;
        self.next_emit = 0;
    }

    /// Analyses frame `next_raw` from the ring (zero outside the samples received so far) and
    /// emits the frame whose lookahead it completes.
    fn analyse_next(&mut self, sink: &mut impl FnMut(&StreamFrame)) {
        let k = self.next_raw;
        self.fill_window(self.timing.window_start(k));
        let raw = self.analyser.analyse(&self.window, self.timing.phase(k));
        let slots = self.frames.len() as u64;
        self.next_raw += 1;
        match &mut self.live {
            None => {
                self.frames[(k % slots) as usize] = raw;
                self.norm.observe(&raw);
            }
            Some(live) => {
                // The normalisation learns from the unwarped frames; the stored frame is the
                // active warp's, moved onto the unwarped means by its offset.
                let unwarped = if live.active() == live.unwarped() {
                    raw
                } else {
                    self.analyser.candidate_frame(live.unwarped())
                };
                self.frames[(k % slots) as usize] = live.stored(&raw);
                self.norm.observe(&unwarped);
                if unwarped[0] >= self.norm.threshold {
                    let needs = live.next_needs();
                    let scored = self.analyser.candidate_frame(needs.scored);
                    let norm = &self.norm;
                    if live.observe_voiced(needs, &unwarped, &scored, &norm.means, &norm.scales) {
                        self.analyser.set_active_warp(live.active());
                    }
                }
            }
        }

        if self.group > 0 {
            if (k + 1) % self.group == 0 {
                while self.next_emit <= k {
                    self.emit(self.next_emit, k, sink);
                }
            } else if self.previews {
                let mut frame = self.frame_at(k, k);
                frame.preview = true;
                sink(&frame);
            }
            return;
        }
        let lookahead = self.lookahead_frames() as u64;
        if k >= lookahead {
            self.emit(k - lookahead, k, sink);
        }
    }

    /// Copies input samples `start ..` into the analysis window, zero where there is no sample
    /// (before the stream or past what was received). The ring holds the newest `ring.len()`
    /// samples, which cover every window, so the copy is at most two contiguous runs.
    fn fill_window(&mut self, start: i64) {
        let ring_len = self.ring.len() as i64;
        let written = self.written as i64;
        let len = self.window.len() as i64;
        // Window positions [lo, hi) have samples; the rest are zero.
        let lo = (-start).clamp(0, len);
        let hi = (written - start).clamp(lo, len);
        self.window[..lo as usize].fill(0.0);
        self.window[hi as usize..].fill(0.0);
        let mut j = lo;
        while j < hi {
            let at = (start + j).rem_euclid(ring_len);
            let run = (hi - j).min(ring_len - at);
            self.window[j as usize..(j + run) as usize]
                .copy_from_slice(&self.ring[at as usize..(at + run) as usize]);
            j += run;
        }
    }

    /// Emits frame `index`; `last` is the newest frame the delta window may use.
    fn emit(&mut self, index: u64, last: u64, sink: &mut impl FnMut(&StreamFrame)) {
        let frame = self.frame_at(index, last);
        self.next_emit = index + 1;
        sink(&frame);
    }

    /// Frame `index` normalised and expanded with the delta window ending at `last`.
    fn frame_at(&mut self, index: u64, last: u64) -> StreamFrame {
        let slots = self.frames.len() as u64;
        let back = self.kernel.static_index() as u64;
        for (i, slot) in self.delta_window.iter_mut().enumerate() {
            let source = (index + i as u64).saturating_sub(back).min(last);
            *slot = normalise(
                &self.frames[(source % slots) as usize],
                &self.norm.means,
                &self.norm.scales,
            );
        }
        let log_energy = self.frames[(index % slots) as usize][0];
        StreamFrame {
            index,
            features: self.kernel.expand_window(&self.delta_window),
            log_energy,
            voiced: log_energy >= self.norm.threshold,
            calibrating: self.norm.is_calibrating(index),
            muted: self.norm.is_muted(index),
            preview: false,
        }
    }
}
