//! The corpus reader on a synthetic corpus written by the tests, every kind of defect it must
//! report (with file and line), and, when present, the real GRID s1 corpus.
#![cfg(not(target_arch = "wasm32"))]

use std::f32::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use lipsync_hmm::corpus::{
    coordinate_columns, load_all, load_clip, open_corpus, validate_corpus, CorpusError, Split,
};
use lipsync_hmm::face::{FaceShape, SHAPE_POINT_IDS};

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("lipsync-corpus-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A plausible mouth: outer and inner lip ellipses around (2, 3) eye-corner units, a chin arc
/// below, the inner opening set by `open`.
fn mouth(open: f32) -> FaceShape {
    let mut shape = FaceShape::default();
    for (slot, &id) in SHAPE_POINT_IDS.iter().enumerate() {
        let (x, y) = match id {
            48..=59 => {
                // Outer lip: 48 left corner, 51 top, 54 right corner, 57 bottom.
                let a = PI + (f32::from(id - 48) / 12.0) * 2.0 * PI;
                let ry = if (49..=53).contains(&id) {
                    0.10
                } else {
                    0.12 + open / 2.0
                };
                (
                    2.0 + 0.30 * a.cos(),
                    3.0 + ry * a.sin().signum() * a.sin().abs().sqrt(),
                )
            }
            60..=67 => {
                let a = PI + (f32::from(id - 60) / 8.0) * 2.0 * PI;
                let half = if (61..=63).contains(&id) {
                    -open / 2.0
                } else {
                    open / 2.0
                };
                let y = if id == 60 || id == 64 { 0.0 } else { half };
                (2.0 + 0.22 * a.cos(), 3.0 + y)
            }
            _ => {
                let t = f32::from(id - 5) / 6.0; // 5..11 from left to right under the chin
                (1.6 + 0.8 * t, 3.5 + 0.1 * (PI * t).sin() + open / 2.0)
            }
        };
        shape.xy[2 * slot] = x;
        shape.xy[2 * slot + 1] = y;
    }
    shape
}

struct ClipSpec {
    id: &'static str,
    split: &'static str,
    rate: u32,
    channels: u16,
    seconds: f32,
    frames: usize,
    lost: Vec<usize>,
    nose: bool,
}

impl ClipSpec {
    fn new(id: &'static str, split: &'static str) -> Self {
        ClipSpec {
            id,
            split,
            rate: 16_000,
            channels: 1,
            seconds: 1.0,
            frames: 25,
            lost: Vec::new(),
            nose: false,
        }
    }
}

fn opening(k: usize) -> f32 {
    0.02 + 0.05 * (k as f32 * 0.7).sin().abs()
}

fn write_wav(path: &Path, rate: u32, channels: u16, seconds: f32) {
    let spec = hound::WavSpec {
        channels,
        sample_rate: rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(path, spec).unwrap();
    let n = (rate as f32 * seconds).round() as usize;
    for i in 0..n {
        let v = (0.3 * (2.0 * PI * 220.0 * i as f32 / rate as f32).sin() * 32767.0) as i16;
        for _ in 0..channels {
            w.write_sample(v).unwrap();
        }
    }
    w.finalize().unwrap();
}

/// The track CSV text: frame, found, (nose), an ignored extra column, then the coordinates in
/// reverse order (the reader must go by name, not position).
fn track_text(spec: &ClipSpec) -> String {
    let mut coords = coordinate_columns();
    coords.reverse();
    let mut header = vec!["frame".to_string(), "found".into(), "confidence".into()];
    if spec.nose {
        header.extend(["x30".into(), "y30".into()]);
    }
    header.extend(coords.iter().cloned());
    let mut out = header.join(",") + "\n";
    let names = coordinate_columns();
    for k in 0..spec.frames {
        let shape = mouth(opening(k));
        let found = if spec.lost.contains(&k) { "0" } else { "1" };
        let mut cells = vec![k.to_string(), found.to_string(), "0.97".into()];
        if spec.nose {
            cells.extend([format!("{}", 2.0 + 0.001 * k as f32), "2.4".into()]);
        }
        for name in &coords {
            let i = names.iter().position(|n| n == name).unwrap();
            cells.push(format!("{:.5}", shape.xy[i]));
        }
        out += &(cells.join(",") + "\n");
    }
    out
}

fn write_corpus(dir: &Path, clips: &[ClipSpec]) {
    let mut index = String::from("id,speaker,language,text,seconds,split\n");
    for c in clips {
        write_wav(
            &dir.join(format!("{}.wav", c.id)),
            c.rate,
            c.channels,
            c.seconds,
        );
        std::fs::write(dir.join(format!("{}.csv", c.id)), track_text(c)).unwrap();
        index += &format!(
            "{},spk1,en,\"bin blue, at f two now\",{:.3},{}\n",
            c.id, c.seconds, c.split
        );
    }
    std::fs::write(dir.join("index.csv"), index).unwrap();
}

fn standard_corpus(tag: &str) -> TempDir {
    let dir = TempDir::new(tag);
    let mut b = ClipSpec::new("clip_b", "test");
    b.rate = 44_100;
    b.channels = 2;
    b.seconds = 2.0;
    b.frames = 50;
    b.lost = vec![0, 7, 8];
    b.nose = true;
    let mut c = ClipSpec::new("clip_c", "train");
    c.seconds = 0.98; // 24.5 frames of audio against 25 rows: within one frame
    write_corpus(&dir.0, &[ClipSpec::new("clip_a", "train"), b, c]);
    dir
}

#[test]
fn a_clean_corpus_loads_with_every_field_as_written() {
    let dir = standard_corpus("clean");
    let corpus = open_corpus(&dir.0).unwrap();
    assert_eq!(corpus.clips.len(), 3);
    let b = &corpus.clips[1];
    assert_eq!(b.id, "clip_b");
    assert_eq!(b.speaker, "spk1");
    assert_eq!(b.language, "en");
    assert_eq!(b.text, "bin blue, at f two now");
    assert_eq!(b.split, Split::Test);
    assert!((b.seconds - 2.0).abs() < 1e-6);

    let clip = load_clip(&corpus, b).unwrap();
    assert_eq!(clip.audio.sample_rate, 44_100);
    assert_eq!(clip.audio.samples.len(), 88_200);
    assert_eq!(clip.faces.len(), 50);
    for (k, face) in clip.faces.iter().enumerate() {
        assert!(face.distance_sq(&mouth(opening(k))) < 1e-8, "frame {k}");
        assert!((face.lip_height() - opening(k)).abs() < 1e-4, "frame {k}");
    }
    let lost: Vec<usize> = (0..50).filter(|&k| !clip.found[k]).collect();
    assert_eq!(lost, vec![0, 7, 8]);
    let nose = clip.nose_tip.as_ref().unwrap();
    assert!((nose[10].0 - 2.01).abs() < 1e-5 && (nose[10].1 - 2.4).abs() < 1e-6);

    let a = load_clip(&corpus, &corpus.clips[0]).unwrap();
    assert!(a.nose_tip.is_none());
    assert!(a.found.iter().all(|&f| f));

    let report = validate_corpus(&dir.0).unwrap();
    assert!(report.is_valid(), "{:?}", report.problems);
    assert_eq!(report.clips, 3);
    assert_eq!(report.frames, 100);
    assert!((report.audio_seconds - 3.98).abs() < 1e-3);
}

#[test]
fn load_all_keeps_index_order_filters_by_split_and_reports_progress() {
    let dir = standard_corpus("all");
    let corpus = open_corpus(&dir.0).unwrap();
    let calls = AtomicUsize::new(0);
    let last = Mutex::new((0, 0));
    let clips = load_all(&corpus, None, |done, total| {
        calls.fetch_add(1, Ordering::Relaxed);
        let mut l = last.lock().unwrap();
        *l = (l.0.max(done), total);
    })
    .unwrap();
    let ids: Vec<&str> = clips.iter().map(|c| c.info.id.as_str()).collect();
    assert_eq!(ids, ["clip_a", "clip_b", "clip_c"]);
    assert_eq!(calls.load(Ordering::Relaxed), 3);
    assert_eq!(*last.lock().unwrap(), (3, 3));

    let train = load_all(&corpus, Some(Split::Train), |_, _| {}).unwrap();
    let ids: Vec<&str> = train.iter().map(|c| c.info.id.as_str()).collect();
    assert_eq!(ids, ["clip_a", "clip_c"]);
    let test = load_all(&corpus, Some(Split::Test), |_, _| {}).unwrap();
    assert_eq!(test.len(), 1);
    assert_eq!(test[0].info.id, "clip_b");
}

/// Builds the standard corpus, applies `edit`, and returns the validation problems as text.
fn problems_after(tag: &str, edit: impl FnOnce(&Path)) -> (TempDir, Vec<String>) {
    let dir = standard_corpus(tag);
    edit(&dir.0);
    let report = validate_corpus(&dir.0).unwrap();
    let lines = report.problems.iter().map(|p| p.to_string()).collect();
    (dir, lines)
}

fn replace_in(path: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{from:?} not in {}", path.display());
    std::fs::write(path, text.replacen(from, to, 1)).unwrap();
}

fn edit_row(path: &Path, row: usize, column: &str, value: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let col = lines[0].split(',').position(|c| c == column).unwrap();
    let mut cells: Vec<String> = lines[row].split(',').map(String::from).collect();
    cells[col] = value.to_string();
    lines[row] = cells.join(",");
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

fn assert_one_problem(problems: &[String], expect_prefix: &str, expect_words: &[&str]) {
    assert_eq!(problems.len(), 1, "{problems:#?}");
    let p = &problems[0];
    assert!(
        p.contains(expect_prefix),
        "{p:?} should contain {expect_prefix:?}"
    );
    for w in expect_words {
        assert!(p.contains(w), "{p:?} should mention {w:?}");
    }
}

#[test]
fn a_missing_coordinate_column_is_named_at_line_1() {
    let (_d, problems) = problems_after("nocol", |dir| {
        replace_in(&dir.join("clip_a.csv"), ",y66,", ",y66_typo,");
    });
    assert_one_problem(&problems, "clip_a.csv:1:", &["y66"]);
}

#[test]
fn nan_and_garbage_coordinates_are_named_with_their_line() {
    let (_d, problems) = problems_after("nan", |dir| {
        let track = dir.join("clip_a.csv");
        edit_row(&track, 4, "x50", "NaN"); // frame 3 is on line 5
        edit_row(&track, 11, "y8", "abc");
        edit_row(&track, 12, "x62", "");
    });
    assert_eq!(problems.len(), 3, "{problems:#?}");
    assert!(
        problems[0].contains("clip_a.csv:5:") && problems[0].contains("x50"),
        "{problems:?}"
    );
    assert!(problems[1].contains("clip_a.csv:12:") && problems[1].contains("y8"));
    assert!(problems[2].contains("clip_a.csv:13:") && problems[2].contains("x62 is empty"));

    let dir = standard_corpus("nan-load");
    edit_row(&dir.0.join("clip_a.csv"), 4, "x50", "inf");
    let corpus = open_corpus(&dir.0).unwrap();
    let err = load_clip(&corpus, &corpus.clips[0]).unwrap_err();
    assert!(matches!(err, CorpusError::Invalid(_)));
    assert!(err.to_string().contains("clip_a.csv:5: x50"), "{err}");
}

#[test]
fn frame_count_far_from_the_audio_length_is_a_problem() {
    let (_d, problems) = problems_after("count", |dir| {
        let mut c = ClipSpec::new("clip_a", "train");
        c.frames = 23; // 1 s of audio is 25 frames: two short
        std::fs::write(dir.join("clip_a.csv"), track_text(&c)).unwrap();
    });
    assert_one_problem(&problems, "clip_a.csv:", &["23 face frames", "25.0 frames"]);
}

#[test]
fn gaps_in_frame_numbers_and_bad_found_values_are_reported_once_each() {
    let (_d, problems) = problems_after("frames", |dir| {
        let track = dir.join("clip_b.csv");
        edit_row(&track, 20, "frame", "21"); // line 21, the row of frame 19, says 21
        edit_row(&track, 30, "found", "yes");
    });
    assert_eq!(problems.len(), 3, "{problems:#?}");
    assert!(
        problems[0].contains("clip_b.csv:21:") && problems[0].contains("frame 21 where frame 19")
    );
    // After resynchronising on 21, the next row (frame 20) is a problem too, then all is well.
    assert!(problems[1].contains("clip_b.csv:22:"));
    assert!(problems[2].contains("clip_b.csv:31:") && problems[2].contains("found"));
}

#[test]
fn index_problems_name_their_line() {
    let (_d, problems) = problems_after("index", |dir| {
        let index = dir.join("index.csv");
        replace_in(&index, ",test\n", ",dev\n");
        replace_in(&index, "clip_c,spk1,en,", "clip_a,spk1,english,");
    });
    assert_eq!(problems.len(), 3, "{problems:#?}");
    assert!(problems[0].contains("index.csv:3:") && problems[0].contains("\"dev\""));
    assert!(
        problems[1].contains("index.csv:4:")
            && problems[1].contains("duplicate id \"clip_a\" (first on line 2)")
    );
    assert!(problems[2].contains("index.csv:4:") && problems[2].contains("english"));

    let err = open_corpus(&_d.0).unwrap_err();
    assert!(err.to_string().contains("index.csv:3:"), "{err}");
}

#[test]
fn index_header_without_split_is_refused() {
    let dir = standard_corpus("index-header");
    replace_in(&dir.0.join("index.csv"), ",split\n", ",fold\n");
    let err = open_corpus(&dir.0).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("index.csv:1:") && text.contains("split"),
        "{text}"
    );
}

#[test]
fn ids_that_would_escape_the_corpus_directory_are_refused() {
    let (_d, problems) = problems_after("escape", |dir| {
        replace_in(&dir.join("index.csv"), "clip_c,", "sub/clip_c,");
    });
    assert_one_problem(&problems, "index.csv:4:", &["path separator"]);
}

#[test]
fn index_seconds_must_match_the_audio() {
    let (_d, problems) = problems_after("seconds", |dir| {
        replace_in(&dir.join("index.csv"), ",2.000,", ",2.500,");
    });
    assert_one_problem(&problems, "index.csv:3:", &["clip_b", "2.5", "2.000 s"]);
}

#[test]
fn missing_and_broken_audio_are_reported_per_file() {
    let (_d, problems) = problems_after("audio", |dir| {
        std::fs::remove_file(dir.join("clip_a.wav")).unwrap();
        std::fs::write(dir.join("clip_c.wav"), b"not audio at all").unwrap();
    });
    assert_eq!(problems.len(), 2, "{problems:#?}");
    assert!(problems[0].contains("clip_a.wav") && problems[0].contains("cannot read"));
    assert!(problems[1].contains("clip_c.wav") && problems[1].contains("not an audio file"));
}

#[test]
fn pixel_coordinates_are_caught_by_the_unit_check() {
    let (_d, problems) = problems_after("unit", |dir| {
        let c = ClipSpec::new("clip_a", "train");
        let text = track_text(&c);
        let mut out = String::new();
        for (i, line) in text.lines().enumerate() {
            if i == 0 {
                out += line;
            } else {
                let cells: Vec<String> = line
                    .split(',')
                    .enumerate()
                    .map(|(j, v)| {
                        if j >= 3 {
                            format!("{:.2}", v.parse::<f32>().unwrap() * 67.0)
                        } else {
                            v.into()
                        }
                    })
                    .collect();
                out += &cells.join(",");
            }
            out.push('\n');
        }
        std::fs::write(dir.join("clip_a.csv"), out).unwrap();
    });
    assert_one_problem(&problems, "clip_a.csv:", &["mouth width", "eye-corner"]);
}

#[test]
fn ids_starting_with_a_dot_are_refused() {
    let (_d, problems) = problems_after("dot", |dir| {
        replace_in(&dir.join("index.csv"), "clip_c,", "..clip_c,");
    });
    assert_one_problem(&problems, "index.csv:4:", &["starts with a dot"]);
}

#[test]
fn many_problems_in_one_file_are_capped_with_a_count() {
    let (_d, problems) = problems_after("flood", |dir| {
        let c = ClipSpec::new("clip_a", "train");
        let text = track_text(&c).replace("3.", "nan.");
        std::fs::write(dir.join("clip_a.csv"), text).unwrap();
    });
    assert_eq!(problems.len(), 51, "50 listed plus one summary");
    assert!(
        problems[50].contains("more problems in this file not listed"),
        "{}",
        problems[50]
    );
}

#[test]
fn load_all_returns_the_first_failing_clip_in_index_order() {
    let dir = standard_corpus("first-error");
    std::fs::remove_file(dir.0.join("clip_c.wav")).unwrap();
    edit_row(&dir.0.join("clip_b.csv"), 3, "y57", "nan");
    let corpus = open_corpus(&dir.0).unwrap();
    for _ in 0..5 {
        let err = load_all(&corpus, None, |_, _| {}).unwrap_err();
        assert!(err.to_string().contains("clip_b.csv:4: y57"), "{err}");
    }
}

/// The GRID s1 corpus built by `tools/import_grid/run.sh` (in `corpora/grid_s1`, or
/// `$LIPSYNC_GRID_CORPUS`).
fn grid_corpus() -> Option<PathBuf> {
    let dir = std::env::var_os("LIPSYNC_GRID_CORPUS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("corpora/grid_s1"));
    dir.join("index.csv").is_file().then_some(dir)
}

#[test]
fn the_imported_grid_corpus_is_valid_and_loads_in_seconds() {
    let Some(dir) = grid_corpus() else {
        eprintln!(
            "SKIP the_imported_grid_corpus_is_valid_and_loads_in_seconds: corpora/grid_s1 not \
             built (run tools/import_grid/run.sh, which reads ../shared/data/grid_s1)"
        );
        return;
    };
    let started = Instant::now();
    let report = validate_corpus(&dir).unwrap();
    assert!(
        report.is_valid(),
        "{:#?}",
        &report.problems[..report.problems.len().min(10)]
    );
    let corpus = open_corpus(&dir).unwrap();
    let clips = load_all(&corpus, None, |_, _| {}).unwrap();
    let elapsed = started.elapsed().as_secs_f64();
    eprintln!(
        "GRID corpus: {} clips, {} frames, {:.0} s of audio; validated and loaded in {elapsed:.2} s",
        clips.len(),
        report.frames,
        report.audio_seconds
    );
    assert!(clips.len() > 700);
    assert!(elapsed < 10.0, "took {elapsed:.1} s");
    let test = corpus.clips_in(Split::Test).count();
    assert!(
        test * 10 >= clips.len(),
        "held-out share below 10 %: {test}/{}",
        clips.len()
    );
    // Real mouths: the width is about 0.6 eye distances, the opening varies within a clip.
    let first = &clips[0];
    let width = first.faces[0].lip_width();
    assert!((0.4..0.8).contains(&width), "mouth width {width}");
    let heights: Vec<f32> = first.faces.iter().map(FaceShape::lip_height).collect();
    let spread = heights.iter().cloned().fold(f32::MIN, f32::max)
        - heights.iter().cloned().fold(f32::MAX, f32::min);
    assert!(spread > 0.03, "lip height spread {spread}");
    assert_eq!(
        first.nose_tip.as_ref().map(Vec::len),
        Some(first.faces.len())
    );
}
