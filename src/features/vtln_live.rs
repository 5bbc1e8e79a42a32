//! The live counterpart of the offline warp search: a running estimate of the frequency warp
//! that fits the model best, for a stream (`StreamingFrontEnd::set_live_warp`).
//!
//! The stream's normalisation (means, threshold, calibration, priors) keeps running on the
//! unwarped frames, exactly as without VTLN. For each candidate warp the estimator keeps the
//! running mean, over voiced frames, of the difference between that warp's cepstra and the
//! unwarped ones; a warped frame is normalised by the unwarped means plus that offset, which is
//! what the batch front end's own means over the same frames give. The fit criterion is the
//! offline distortion's on the static cepstra (c1..c5 and c6..c12, the codebooks of groups 1
//! and 2): deltas would need a window of every candidate's frames. The candidates take turns,
//! one per voiced frame (round robin), so the cost per frame is bounded: at most two filter
//! banks and one 12-D quantisation beyond the front end's own work. The estimate starts at no
//! warp and moves to the best candidate once every candidate has been scored on
//! [`LiveWarpSettings::min_frames`] voiced frames, and then whenever another candidate beats
//! the active one by [`LiveWarpSettings::margin`] (both with the prior towards no warp).

use super::error::FeatureError;
use super::vtln::check_warp;
use super::RawFrame;

/// Cepstra a live warp estimate compares (c1..c12).
const CEPSTRA: usize = 12;

/// How the running estimate decides.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveWarpSettings {
    /// Candidate warps; 1 must be among them.
    pub warps: Vec<f32>,
    /// Voiced frames each candidate must have been scored on before the estimate leaves no
    /// warp.
    pub min_frames: u32,
    /// Penalty per step of `ln(1.25) / 5` of `|ln warp|`, as a fraction of the unwarped
    /// frames' mean distortion.
    pub prior: f32,
    /// A candidate replaces the active warp when its penalised relative distortion is lower by
    /// this much.
    pub margin: f32,
}

impl LiveWarpSettings {
    /// 11 warps from 0.8 to 1.25, 20 voiced frames per candidate (2.2 s of speech) before the
    /// first move, the offline search's prior (2 % per step), a margin of 0.5 %.
    pub fn recommended() -> Self {
        Self {
            warps: super::vtln::default_warp_grid(),
            min_frames: 20,
            prior: 0.02,
            margin: 0.005,
        }
    }
}

/// The codewords the estimate measures distortion against: the model's codebooks of c1..c5
/// (5-D rows) and of c6..c12 (7-D rows), row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct WarpReference {
    /// Rows of 5 values: c1..c5.
    pub low: Vec<f32>,
    /// Rows of 7 values: c6..c12.
    pub high: Vec<f32>,
}

/// The running estimate. Buffers are allocated in `new` only.
pub(crate) struct LiveWarp {
    settings: LiveWarpSettings,
    reference: WarpReference,
    unwarped: usize,
    active: usize,
    /// Per candidate: sum over its scored voiced frames of (its cepstra - the unwarped ones).
    offset_sums: Vec<[f64; CEPSTRA]>,
    /// Per candidate: the offset (mean difference) in use.
    offsets: Vec<[f32; CEPSTRA]>,
    distortion_sums: Vec<f64>,
    counts: Vec<u32>,
    /// Voiced frames seen (drives the round robin).
    voiced: u64,
    switches: u32,
}

/// Which candidates a frame needs analysed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct FrameNeeds {
    /// The candidate scored on this frame, when it is voiced.
    pub scored: usize,
}

impl LiveWarp {
    pub(crate) fn new(
        settings: LiveWarpSettings,
        reference: WarpReference,
    ) -> Result<Self, FeatureError> {
        for &w in &settings.warps {
            check_warp(w)?;
        }
        let unwarped = settings
            .warps
            .iter()
            .position(|&w| w == 1.0)
            .ok_or_else(|| FeatureError::InvalidConfig {
                field: "warp",
                reason: "the live estimate's candidates must include 1 (no warp)".into(),
            })?;
        let bad = |what: &str| FeatureError::InvalidConfig {
            field: "warp",
            reason: format!("the live estimate's {what}"),
        };
        if reference.low.is_empty() || reference.low.len() % 5 != 0 {
            return Err(bad("c1..c5 codebook must hold rows of 5 values"));
        }
        if reference.high.is_empty() || reference.high.len() % 7 != 0 {
            return Err(bad("c6..c12 codebook must hold rows of 7 values"));
        }
        let usable = |x: f32| x.is_finite() && x >= 0.0;
        if !(usable(settings.prior) && usable(settings.margin)) {
            return Err(bad("prior and margin must be finite and at least 0"));
        }
        let n = settings.warps.len();
        Ok(Self {
            settings,
            reference,
            unwarped,
            active: unwarped,
            offset_sums: vec![[0.0; CEPSTRA]; n],
            offsets: vec![[0.0; CEPSTRA]; n],
            distortion_sums: vec![0.0; n],
            counts: vec![0; n],
            voiced: 0,
            switches: 0,
        })
    }

    pub(crate) fn warps(&self) -> &[f32] {
        &self.settings.warps
    }

    pub(crate) fn unwarped(&self) -> usize {
        self.unwarped
    }

    pub(crate) fn active(&self) -> usize {
        self.active
    }

    /// Times the active warp changed since the start.
    pub(crate) fn switches(&self) -> u32 {
        self.switches
    }

    /// Back to no warp and nothing heard.
    pub(crate) fn restart(&mut self) {
        self.active = self.unwarped;
        self.offset_sums
            .iter_mut()
            .for_each(|s| *s = [0.0; CEPSTRA]);
        self.offsets.iter_mut().for_each(|s| *s = [0.0; CEPSTRA]);
        self.distortion_sums.iter_mut().for_each(|s| *s = 0.0);
        self.counts.iter_mut().for_each(|c| *c = 0);
        self.voiced = 0;
        self.switches = 0;
    }

    /// The candidate the next voiced frame scores (the round robin skips no warp's own turn
    /// only in name: the unwarped candidate is scored like the others).
    pub(crate) fn next_needs(&self) -> FrameNeeds {
        FrameNeeds {
            scored: (self.voiced % self.settings.warps.len() as u64) as usize,
        }
    }

    /// The active warp's frame as the stream stores it: its cepstra minus its offset, so the
    /// unwarped means normalise it.
    pub(crate) fn stored(&self, active_raw: &RawFrame) -> RawFrame {
        let mut out = *active_raw;
        for (c, o) in out[1..].iter_mut().zip(&self.offsets[self.active]) {
            *c -= o;
        }
        out
    }

    /// One voiced frame: `unwarped` and `scored` are its raw frames without warp and under
    /// candidate `needs.scored`; `means` and `scales` the stream's current (unwarped)
    /// normalisation. Updates the candidate's offset and distortion and, when the evidence is
    /// in, the active warp. Returns true when the active warp changed.
    pub(crate) fn observe_voiced(
        &mut self,
        needs: FrameNeeds,
        unwarped: &RawFrame,
        scored: &RawFrame,
        means: &RawFrame,
        scales: &RawFrame,
    ) -> bool {
        self.voiced += 1;
        let i = needs.scored;
        let count = self.counts[i] + 1;
        let mut features = [0.0f32; CEPSTRA];
        for d in 0..CEPSTRA {
            self.offset_sums[i][d] += f64::from(scored[d + 1] - unwarped[d + 1]);
            self.offsets[i][d] = (self.offset_sums[i][d] / f64::from(count)) as f32;
            features[d] = (scored[d + 1] - self.offsets[i][d] - means[d + 1]) * scales[d + 1];
        }
        self.counts[i] = count;
        self.distortion_sums[i] += f64::from(
            nearest_squared(&self.reference.low, 5, &features[..5])
                + nearest_squared(&self.reference.high, 7, &features[5..]),
        );
        self.decide()
    }

    /// Penalised mean distortion of candidate `i`.
    fn cost(&self, i: usize) -> f64 {
        let step = libm::log(1.25) / 5.0;
        let prior = f64::from(self.settings.prior)
            * libm::fabs(libm::log(f64::from(self.settings.warps[i])))
            / step;
        let mean = |j: usize| self.distortion_sums[j] / f64::from(self.counts[j].max(1));
        mean(i) / mean(self.unwarped).max(f64::MIN_POSITIVE) + prior
    }

    fn decide(&mut self) -> bool {
        let min = self.settings.min_frames.max(1);
        if self.counts.iter().any(|&c| c < min) {
            return false;
        }
        let mut best = self.active;
        for i in 0..self.counts.len() {
            if self.cost(i) < self.cost(best) {
                best = i;
            }
        }
        if best != self.active
            && self.cost(best) + f64::from(self.settings.margin) < self.cost(self.active)
        {
            self.active = best;
            self.switches += 1;
            return true;
        }
        false
    }
}

/// Squared distance from `v` to the nearest row of `rows` (`dims` values each).
fn nearest_squared(rows: &[f32], dims: usize, v: &[f32]) -> f32 {
    let mut best = f32::INFINITY;
    for row in rows.chunks_exact(dims) {
        let mut d = 0.0f32;
        for (a, b) in row.iter().zip(v) {
            let e = a - b;
            d += e * e;
        }
        best = best.min(d);
    }
    best
}
