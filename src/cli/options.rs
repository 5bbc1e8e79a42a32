//! Parsers for option values that clap's built-in ones cannot check: each refuses a value that
//! would otherwise be ignored or give a meaningless result, and says what it accepts. clap turns
//! the returned message into `error: invalid value 'X' for '--opt <..>': MESSAGE` and exit 2.

pub(crate) use crate::decoding::warp_search::{Vtln, DEFAULT_VTLN};
#[cfg(test)]
use crate::decoding::WarpCriterion;
use crate::smoothing::SmoothingSettings;

/// `off`, `likelihood`, `distortion`, or a fixed warp factor in the front end's range.
pub(crate) fn vtln(text: &str) -> Result<Vtln, String> {
    Vtln::parse(text)
}

/// A finite number of at least 0 (soft-output temperatures, weights, thresholds).
pub(crate) fn non_negative(text: &str) -> Result<f32, String> {
    let v = finite(text)?;
    if v < 0.0 {
        return Err(format!("{v} is negative; a value of at least 0 is needed"));
    }
    Ok(v)
}

/// A calibration length in seconds, in the range the front end takes.
pub(crate) fn calibration_seconds(text: &str) -> Result<f32, String> {
    let v = finite(text)?;
    let range = crate::features::CALIBRATION_SECONDS;
    if !range.contains(&v) {
        return Err(format!(
            "{v} s is outside {}..={} seconds",
            range.start(),
            range.end()
        ));
    }
    Ok(v)
}

/// Any finite number (offsets in dB).
pub(crate) fn finite(text: &str) -> Result<f32, String> {
    let v: f32 = text
        .trim()
        .parse()
        .map_err(|_| format!("'{text}' is not a number"))?;
    if !v.is_finite() {
        return Err(format!("{v} is not a finite number"));
    }
    Ok(v)
}

/// How many of a face frame's 4 acoustic frames must be voiced: 1..=4.
pub(crate) fn voiced_min(text: &str) -> Result<usize, String> {
    let v: usize = text
        .trim()
        .parse()
        .map_err(|_| format!("'{text}' is not a whole number"))?;
    if !(1..=4).contains(&v) {
        return Err(format!(
            "{v} is outside 1..=4 (a face frame has 4 acoustic frames)"
        ));
    }
    Ok(v)
}

/// Smoothing weights `silence_voice,state_state,state_sequence,different_sequences`: four finite
/// numbers of at least 0, each named when it is wrong.
pub(crate) fn smoothing_weights(text: &str) -> Result<SmoothingSettings, String> {
    const NAMES: [&str; 4] = [
        "silence_voice",
        "state_state",
        "state_sequence",
        "different_sequences",
    ];
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != NAMES.len() {
        return Err(format!(
            "{} comma-separated values given, 4 needed ({})",
            parts.len(),
            NAMES.join(",")
        ));
    }
    let mut w = [0.0f32; 4];
    for (i, (part, name)) in parts.iter().zip(NAMES).enumerate() {
        w[i] = non_negative(part).map_err(|e| format!("{name} (value {}): {e}", i + 1))?;
    }
    Ok(SmoothingSettings {
        silence_voice: w[0],
        state_state: w[1],
        state_sequence: w[2],
        different_sequences: w[3],
        protect_closed: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_checked_for_range_and_finiteness() {
        assert_eq!(non_negative("0.3"), Ok(0.3));
        assert_eq!(non_negative("0"), Ok(0.0));
        assert!(non_negative("-0.1").unwrap_err().contains("negative"));
        assert!(non_negative("NaN").unwrap_err().contains("not a finite"));
        assert!(non_negative("inf").unwrap_err().contains("not a finite"));
        assert!(non_negative("x").unwrap_err().contains("not a number"));
        assert_eq!(finite("-6"), Ok(-6.0));
        assert!(calibration_seconds("0").unwrap_err().contains("0.1..=600"));
        assert_eq!(calibration_seconds("3"), Ok(3.0));
    }

    #[test]
    fn vtln_takes_a_criterion_or_a_warp() {
        assert_eq!(vtln("off"), Ok(Vtln::Off));
        assert_eq!(
            vtln("likelihood"),
            Ok(Vtln::Search(WarpCriterion::Likelihood))
        );
        assert_eq!(
            vtln("distortion"),
            Ok(Vtln::Search(WarpCriterion::Distortion))
        );
        assert_eq!(vtln("1.1"), Ok(Vtln::Fixed(1.1)));
        assert!(vtln("fast").unwrap_err().contains("none of off"));
        assert!(vtln("9").unwrap_err().contains("warp"));
        assert!(vtln("NaN").unwrap_err().contains("warp"));
    }

    #[test]
    fn voiced_min_takes_one_to_four() {
        for v in 1..=4 {
            assert_eq!(voiced_min(&v.to_string()), Ok(v));
        }
        assert!(voiced_min("0").unwrap_err().contains("outside 1..=4"));
        assert!(voiced_min("5").unwrap_err().contains("outside 1..=4"));
        assert!(voiced_min("-1").unwrap_err().contains("not a whole number"));
    }

    #[test]
    fn smoothing_weights_name_the_bad_value() {
        let s = smoothing_weights("1, 2,3,4").expect("the test's input is valid");
        assert_eq!(
            (
                s.silence_voice,
                s.state_state,
                s.state_sequence,
                s.different_sequences
            ),
            (1.0, 2.0, 3.0, 4.0)
        );
        let e = smoothing_weights("1,2,x,4").unwrap_err();
        assert!(e.contains("state_sequence (value 3)"), "{e}");
        assert!(smoothing_weights("1,2,3")
            .unwrap_err()
            .contains("3 comma-separated values given"));
        assert!(smoothing_weights("1,2,3,4,5").is_err());
        assert!(smoothing_weights("1,NaN,3,4")
            .unwrap_err()
            .contains("state_state"));
    }
}
