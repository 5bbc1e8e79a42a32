//! The cross-speaker check of `lipsync eval --cross-corpus`: a model's scores on another
//! corpus's held-out clips, per speaker of its main language and per other language.
//!
//! Only Pearson r is reported: it is unchanged by the per-corpus face map of a mixed model
//! (`crate::training::face_map`, affine per coordinate), where a landmark RMSE would compare
//! faces in two different face spaces.

use super::metrics::{ClipScore, ModeSummary};
use super::runner::{EvalMode, EvalReport};
use crate::corpus::ClipInfo;
use serde::Serialize;
use std::collections::HashMap;

/// Scores of one group of clips (a speaker, a language, or all of them).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupScore {
    /// `en m20-x` (a speaker of the main language), `en` (all of it), `de` (another language),
    /// `de + fr + cmn` (all other languages).
    pub group: String,
    /// Clips in the group.
    pub clips: usize,
    /// Mean per-clip lip-height r, exact offline (NaN when the report has no such mode).
    pub exact_lip_height_r: f64,
    /// Mean per-clip lip-height r, real time (warm).
    pub realtime_lip_height_r: f64,
    /// Mean per-clip lip-width r, exact offline.
    pub exact_lip_width_r: f64,
}

/// The groups of a corpus's clips, as indices into `clips`: every speaker of the main language
/// (the one with most clips; ties go to the first seen), that language as a whole, every other
/// language, and the other languages together when there are several.
pub fn groups(clips: &[ClipInfo]) -> Vec<(String, Vec<usize>)> {
    let mut languages: Vec<(&str, Vec<usize>)> = Vec::new();
    for (i, c) in clips.iter().enumerate() {
        match languages.iter_mut().find(|(l, _)| *l == c.language) {
            Some((_, v)) => v.push(i),
            None => languages.push((&c.language, vec![i])),
        }
    }
    // Stable: equal counts keep their first-seen order.
    languages.sort_by_key(|(_, v)| std::cmp::Reverse(v.len()));
    let mut out = Vec::new();
    let Some(((main, main_clips), others)) = languages.split_first() else {
        return out;
    };
    let mut speakers: Vec<(&str, Vec<usize>)> = Vec::new();
    for &i in main_clips {
        match speakers.iter_mut().find(|(s, _)| *s == clips[i].speaker) {
            Some((_, v)) => v.push(i),
            None => speakers.push((&clips[i].speaker, vec![i])),
        }
    }
    if speakers.len() > 1 {
        out.extend(
            speakers
                .into_iter()
                .map(|(s, v)| (format!("{main} {s}"), v)),
        );
    }
    out.push((main.to_string(), main_clips.clone()));
    for (l, v) in others {
        out.push((l.to_string(), v.clone()));
    }
    if others.len() > 1 {
        let name = others
            .iter()
            .map(|(l, _)| *l)
            .collect::<Vec<_>>()
            .join(" + ");
        out.push((name, others.iter().flat_map(|(_, v)| v.clone()).collect()));
    }
    out
}

/// Mean scores of every group of [`groups`], from a report on `clips` (matched by clip id).
pub fn group_scores(report: &EvalReport, clips: &[ClipInfo]) -> Vec<GroupScore> {
    let mode_scores = |mode: EvalMode| -> HashMap<&str, &ClipScore> {
        report
            .clips
            .iter()
            .find(|(m, _)| m == mode.name())
            .map(|(_, s)| s.iter().map(|c| (c.clip.as_str(), c)).collect())
            .unwrap_or_default()
    };
    let exact = mode_scores(EvalMode::ExactOffline);
    let realtime = mode_scores(EvalMode::Realtime);
    let summary = |scores: &HashMap<&str, &ClipScore>, members: &[usize]| {
        let picked: Vec<ClipScore> = members
            .iter()
            .filter_map(|&i| scores.get(clips[i].id.as_str()).map(|c| (*c).clone()))
            .collect();
        if picked.is_empty() {
            None
        } else {
            Some(ModeSummary::of("", &picked))
        }
    };
    groups(clips)
        .into_iter()
        .map(|(group, members)| {
            let e = summary(&exact, &members);
            let r = summary(&realtime, &members);
            GroupScore {
                group,
                clips: members.len(),
                exact_lip_height_r: e.as_ref().map_or(f64::NAN, |s| s.lip_height_r),
                realtime_lip_height_r: r.as_ref().map_or(f64::NAN, |s| s.lip_height_r),
                exact_lip_width_r: e.as_ref().map_or(f64::NAN, |s| s.lip_width_r),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corpus::Split;
    use crate::eval::runner::ColdStart;

    fn info(id: &str, speaker: &str, language: &str) -> ClipInfo {
        ClipInfo {
            id: id.into(),
            speaker: speaker.into(),
            language: language.into(),
            text: String::new(),
            seconds: 1.0,
            split: Split::Test,
        }
    }

    fn corpus() -> Vec<ClipInfo> {
        vec![
            info("a1", "m20-x", "en"),
            info("d1", "m20-x", "de"),
            info("b1", "f20-x", "en"),
            info("a2", "m20-x", "en"),
            info("f1", "f20-x", "fr"),
            info("b2", "f20-x", "en"),
            info("d2", "f20-x", "de"),
        ]
    }

    fn score(clip: &str, height: f64, width: f64) -> ClipScore {
        ClipScore {
            clip: clip.into(),
            frames: 10,
            lip_height_r: height,
            lip_width_r: width,
            rmse: 0.0,
            sources: [0.0; 3],
        }
    }

    #[test]
    fn main_language_by_speaker_then_other_languages() {
        let g = groups(&corpus());
        let names: Vec<&str> = g.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["en m20-x", "en f20-x", "en", "de", "fr", "de + fr"]);
        assert_eq!(g[0].1, vec![0, 3]);
        assert_eq!(g[2].1, vec![0, 2, 3, 5]);
        assert_eq!(g[5].1, vec![1, 6, 4]);
    }

    #[test]
    fn one_speaker_one_language_is_one_row() {
        let clips = [info("a", "s1", "en"), info("b", "s1", "en")];
        let g = groups(&clips);
        assert_eq!(g, vec![("en".to_string(), vec![0, 1])]);
        assert!(groups(&[]).is_empty());
    }

    #[test]
    fn group_means_are_per_clip_means_of_each_mode() {
        let clips = corpus();
        let exact = vec![
            score("a1", 0.9, 0.5),
            score("d1", 0.4, 0.1),
            score("b1", 0.7, 0.3),
            score("a2", 0.5, f64::NAN),
            score("f1", 0.6, 0.2),
            score("b2", 0.3, 0.1),
            score("d2", 0.2, 0.3),
        ];
        // Real-time scores in another order: matched by id, not position.
        let mut realtime: Vec<ClipScore> = exact
            .iter()
            .map(|s| score(&s.clip, s.lip_height_r - 0.1, 0.0))
            .collect();
        realtime.reverse();
        let report = EvalReport {
            summary: Vec::new(),
            clips: vec![
                ("exact-offline".into(), exact),
                ("real-time".into(), realtime),
            ],
            cold_start: ColdStart::default(),
            warps: Vec::new(),
            warp_search_seconds: 0.0,
            exact_decode_seconds: 0.0,
        };
        let rows = group_scores(&report, &clips);
        let row = |name: &str| rows.iter().find(|r| r.group == name).expect(name);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(row("en m20-x").exact_lip_height_r, 0.7));
        assert!(close(row("en m20-x").realtime_lip_height_r, 0.6));
        // A flat width track (NaN) is left out of the mean, as in the main report.
        assert!(close(row("en m20-x").exact_lip_width_r, 0.5));
        assert!(close(
            row("en").exact_lip_height_r,
            (0.9 + 0.7 + 0.5 + 0.3) / 4.0
        ));
        assert!(close(
            row("de + fr").exact_lip_height_r,
            (0.4 + 0.6 + 0.2) / 3.0
        ));
        assert_eq!(row("de").clips, 2);
    }

    #[test]
    fn a_missing_mode_reads_as_nan() {
        let clips = [info("a", "s1", "en")];
        let report = EvalReport {
            summary: Vec::new(),
            clips: vec![("exact-offline".into(), vec![score("a", 0.5, 0.5)])],
            cold_start: ColdStart::default(),
            warps: Vec::new(),
            warp_search_seconds: 0.0,
            exact_decode_seconds: 0.0,
        };
        let rows = group_scores(&report, &clips);
        assert!(rows[0].realtime_lip_height_r.is_nan());
        assert!((rows[0].exact_lip_height_r - 0.5).abs() < 1e-12);
    }
}
