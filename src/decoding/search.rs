//! Splitting a sound segment into lines: the paper's bounded level building and an exact search.
//!
//! ProcessPath's decision for a line depends only on the previous line's end state (PrevS, PrevT)
//! and the line itself, so the best path over all splits is a dynamic programme over
//! (frame, PrevS, PrevT). The paper bounds the search instead: at most `max_levels` lines per part,
//! segments cut into parts, each part's best path committed before the next is searched.

use super::process_path::{decide, window_best, LineChoice, Prev, WindowBest};
use super::{DecodeSettings, SearchKind, FRAMES_PER_FACE};
use crate::model::Model;

/// One line of the chosen path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// First face frame of the line, relative to the segment.
    pub start: usize,
    /// Length in face frames.
    pub len: usize,
    /// ProcessPath's decision.
    pub choice: LineChoice,
}

#[derive(Clone, Copy)]
struct Entry {
    prev: Prev,
    levels: usize,
    score: f64,
    /// (frame, index in that frame's entries) of the predecessor, and the line that led here.
    back: Option<(usize, usize, LineChoice)>,
}

/// Finds the lines covering `obs` (4 symbols per face frame) starting from `start`.
pub fn search_segment(
    model: &Model,
    settings: &DecodeSettings,
    obs: &[[u8; 5]],
    start: Prev,
) -> Vec<Line> {
    let frames = obs.len() / FRAMES_PER_FACE;
    let range = settings.search_range.clamp(1, crate::model::SEQUENCE_LEN);
    match settings.search {
        SearchKind::Exact => best_path(model, settings, obs, 0, frames, start, range, usize::MAX),
        SearchKind::Paper => {
            let part = settings.part_frames.max(1);
            let mut lines = Vec::new();
            let mut prev = start;
            let mut from = 0;
            while from < frames {
                let to = (from + part).min(frames);
                let part_lines = best_path(
                    model,
                    settings,
                    obs,
                    from,
                    to,
                    prev,
                    range,
                    settings.max_levels.max(1),
                );
                if let Some(last) = part_lines.last() {
                    prev = last.choice.next;
                }
                lines.extend(part_lines);
                from = to;
            }
            lines
        }
    }
}

/// Best path over frames `[from, to)` with at most `max_levels` lines.
#[allow(clippy::too_many_arguments)]
fn best_path(
    model: &Model,
    settings: &DecodeSettings,
    obs: &[[u8; 5]],
    from: usize,
    to: usize,
    start: Prev,
    range: usize,
    max_levels: usize,
) -> Vec<Line> {
    let n = to - from;
    if n == 0 {
        return Vec::new();
    }
    // The level limit must still allow covering the part: levels * range >= n.
    let max_levels = max_levels.max(n.div_ceil(range));
    let mut entries: Vec<Vec<Entry>> = vec![Vec::new(); n + 1];
    entries[0].push(Entry {
        prev: start,
        levels: 0,
        score: 0.0,
        back: None,
    });
    let mut cache: Vec<[Option<WindowBest>; 5]> = vec![[None; 5]; n];
    for f in 0..n {
        for i in 0..entries[f].len() {
            let e = entries[f][i];
            if e.levels >= max_levels {
                continue;
            }
            for len in 1..=range.min(n - f) {
                let a = (from + f) * FRAMES_PER_FACE;
                let window = &obs[a..a + len * FRAMES_PER_FACE];
                let best = *cache[f][len - 1]
                    .get_or_insert_with(|| window_best(model, settings, window, len));
                let choice = decide(model, e.prev, window, len, &best);
                let cand = Entry {
                    prev: choice.next,
                    levels: e.levels + 1,
                    score: e.score + choice.score as f64,
                    back: Some((f, i, choice)),
                };
                let slot = &mut entries[f + len];
                // Paths whose level count differs are kept apart only when the limit can bind.
                let same =
                    |x: &Entry| x.prev == cand.prev && (max_levels >= n || x.levels == cand.levels);
                match slot.iter_mut().find(|x| same(x)) {
                    Some(x) if x.score >= cand.score => {}
                    Some(x) => *x = cand,
                    None => slot.push(cand),
                }
            }
        }
    }
    let mut best = None;
    for (i, e) in entries[n].iter().enumerate() {
        if best.is_none_or(|(_, s)| e.score > s) {
            best = Some((i, e.score));
        }
    }
    let mut lines = Vec::new();
    let (mut f, mut i) = (n, best.map_or(0, |b| b.0));
    while let Some((pf, pi, choice)) = entries[f].get(i).and_then(|e| e.back) {
        lines.push(Line {
            start: from + pf,
            len: f - pf,
            choice,
        });
        f = pf;
        i = pi;
    }
    lines.reverse();
    lines
}
