//! Training on several corpora at once: a weight per corpus, and one common face
//! ([`super::face_map`]) in the first corpus's face space.

use super::face_map::{FaceMap, FaceScale, FaceStats};
use super::prepare::PreparedClip;

/// One corpus of a training mix.
#[derive(Clone, Debug, PartialEq)]
pub struct MixPart {
    /// Corpus name (its directory's name).
    pub name: String,
    /// Share of its training clips used: see [`weighted_selection`].
    pub weight: f32,
    /// Training clips the corpus has.
    pub available: usize,
}

/// Checks a corpus weight: a finite number above 0.
pub fn check_weight(weight: f32) -> Result<(), String> {
    if weight.is_finite() && weight > 0.0 {
        Ok(())
    } else {
        Err(format!(
            "a corpus weight must be a number above 0, got {weight}"
        ))
    }
}

/// The clips (indices into a corpus's `n` training clips, in index order) a corpus contributes
/// at `weight`: `round(weight * n)` of them, at least one, evenly spaced through the index, so
/// 0.5 keeps every second clip and every speaker of an interleaved corpus keeps its share. A
/// weight above 1 repeats clips (2 = every clip twice), which counts them that much more in
/// every clustering and every HMM.
pub fn weighted_selection(n: usize, weight: f32) -> Vec<usize> {
    if n == 0 {
        return Vec::new();
    }
    let m = ((f64::from(weight) * n as f64).round() as usize).max(1);
    (0..m).map(|k| k * n / m).collect()
}

/// The provenance text of a mix: `a (590 clips) + b (180 of 360 clips, weight 0.5)`; a single
/// corpus of weight 1 reads as before mixes existed, `a (590 clips)`.
pub fn describe(parts: &[MixPart], used: &[usize]) -> String {
    parts
        .iter()
        .zip(used)
        .map(|(p, &n)| {
            if p.weight == 1.0 && n == p.available {
                format!("{} ({n} clips)", p.name)
            } else {
                format!(
                    "{} ({n} of {} clips, weight {})",
                    p.name, p.available, p.weight
                )
            }
        })
        .collect::<Vec<_>>()
        .join(" + ")
}

/// One face map per part: the identity for the first (the reference), the others onto it.
/// `origin[i]` is the part of `prepared[i]`. A part without clips gets the identity.
pub fn face_maps(
    prepared: &[PreparedClip],
    origin: &[usize],
    parts: &[MixPart],
    mode: FaceScale,
) -> Vec<FaceMap> {
    let of = |k: usize| {
        prepared
            .iter()
            .zip(origin)
            .filter(move |(_, &o)| o == k)
            .map(|(p, _)| p)
    };
    let count = |k: usize| origin.iter().filter(|&&o| o == k).count();
    let reference = FaceStats::of(of(0));
    parts
        .iter()
        .enumerate()
        .map(|(k, part)| {
            if k == 0 || count(k) == 0 {
                reference.identity(&part.name, part.weight, count(k))
            } else {
                FaceStats::of(of(k)).map_onto(&reference, mode, &part.name, part.weight, count(k))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_keep_their_share_evenly() {
        assert_eq!(weighted_selection(8, 1.0), (0..8).collect::<Vec<_>>());
        assert_eq!(weighted_selection(8, 0.5), vec![0, 2, 4, 6]);
        assert_eq!(weighted_selection(10, 0.25), vec![0, 3, 6]);
        assert_eq!(weighted_selection(3, 2.0), vec![0, 0, 1, 1, 2, 2]);
        assert_eq!(weighted_selection(100, 0.001), vec![0]);
        assert!(weighted_selection(0, 1.0).is_empty());
    }

    #[test]
    fn weights_must_be_positive_numbers() {
        assert!(check_weight(0.5).is_ok());
        for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert!(check_weight(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn description_names_each_part() {
        let parts = [
            MixPart {
                name: "grid".into(),
                weight: 1.0,
                available: 590,
            },
            MixPart {
                name: "vtl".into(),
                weight: 0.5,
                available: 360,
            },
        ];
        assert_eq!(describe(&parts[..1], &[590]), "grid (590 clips)");
        assert_eq!(
            describe(&parts, &[590, 180]),
            "grid (590 clips) + vtl (180 of 360 clips, weight 0.5)"
        );
    }
}
