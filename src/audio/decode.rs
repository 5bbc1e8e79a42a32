//! Decoding audio files (WAV, MP3, OGG Vorbis, FLAC) to mono f32 samples.
//!
//! WAV (integer PCM of 8 to 32 bits, 32-bit float, also in WAVE_FORMAT_EXTENSIBLE) is the fast
//! path: `hound` checks the header strictly and the samples are converted straight from the data
//! chunk. Anything `hound` declines (64-bit float, A-law, odd headers) and every other container
//! (MP3, OGG Vorbis, FLAC) goes through `symphonia`. Streamed WAVs whose header gives the data
//! length as 0 or 0xFFFFFFFF are read to the end of the file.
//!
//! Policy decisions:
//! - A file whose header declares more audio than it holds is an error
//!   ([`AudioError::Truncated`]), not a silent partial decode: a corpus clip with missing audio
//!   would be out of step with its face track, and a user is better told than misled. This
//!   applies to WAV and FLAC, whose headers state an exact length; MP3 and Vorbis headers only
//!   estimate it, so those decode whatever is readable.
//! - Audio longer than [`MAX_SECONDS`] is refused before anything is allocated for it, so a bad
//!   or hostile header cannot make the decoder reserve unbounded memory.
//! - Channels are mixed to mono by averaging.

use std::io::Cursor;
use std::path::{Path, PathBuf};

#[cfg(not(target_arch = "wasm32"))]
use symphonia::core::audio::SampleBuffer;
#[cfg(not(target_arch = "wasm32"))]
use symphonia::core::codecs::{DecoderOptions, CODEC_TYPE_FLAC, CODEC_TYPE_NULL};
#[cfg(not(target_arch = "wasm32"))]
use symphonia::core::errors::Error as SymphoniaError;
#[cfg(not(target_arch = "wasm32"))]
use symphonia::core::formats::FormatOptions;
#[cfg(not(target_arch = "wasm32"))]
use symphonia::core::io::MediaSourceStream;
#[cfg(not(target_arch = "wasm32"))]
use symphonia::core::meta::MetadataOptions;
#[cfg(not(target_arch = "wasm32"))]
use symphonia::core::probe::Hint;

use super::Audio;

/// Longest audio accepted, in seconds (4 hours).
pub const MAX_SECONDS: u64 = 4 * 3600;

/// Why a file could not be decoded.
#[derive(Debug, thiserror::Error)]
pub enum AudioError {
    /// The file could not be read from disk.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file has no bytes at all.
    #[error("the file is empty")]
    Empty,
    /// No known audio container was recognised.
    #[error("not an audio file (no WAV, MP3, OGG or FLAC stream found)")]
    NotAudio,
    /// A recognised container holding a codec or feature this decoder does not handle.
    #[error("unsupported audio format: {0}")]
    Unsupported(String),
    /// The stream is damaged beyond decoding.
    #[error("malformed audio: {0}")]
    Malformed(String),
    /// The header declares zero channels.
    #[error("the header declares zero channels")]
    ZeroChannels,
    /// The header declares a sample rate of 0 Hz.
    #[error("the header declares a sample rate of 0 Hz")]
    ZeroSampleRate,
    /// The header declares more audio than the file holds.
    #[error(
        "truncated: the header declares {declared_frames} sample frames \
         but only {readable_frames} are present"
    )]
    Truncated {
        /// Sample frames (one sample per channel) the header promises.
        declared_frames: u64,
        /// Complete sample frames actually present.
        readable_frames: u64,
    },
    /// Longer than [`MAX_SECONDS`].
    #[error("too long: {seconds:.0} s of audio exceeds the limit of {MAX_SECONDS} s")]
    TooLong {
        /// The declared or decoded length in seconds.
        seconds: f64,
    },
    /// A floating-point sample is NaN or infinite.
    #[error("sample frame {frame}, channel {channel} is not a finite number")]
    NonFinite {
        /// Sample frame index (time / sample rate).
        frame: u64,
        /// Channel index.
        channel: u16,
    },
    /// The sample rate changes in the middle of the stream.
    #[error("the sample rate changes mid-stream from {from} Hz to {to} Hz")]
    RateChange {
        /// Rate of the first decoded block.
        from: u32,
        /// Rate of a later block.
        to: u32,
    },
}

/// Reads and decodes an audio file; the extension is used as a format hint.
pub fn decode_file(path: &Path) -> Result<Audio, AudioError> {
    let bytes = std::fs::read(path).map_err(|source| AudioError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    decode_bytes(&bytes, extension.as_deref())
}

/// Decodes an in-memory audio file. `hint_extension` (e.g. `"mp3"`) helps detect formats
/// without a clear signature; the content decides when the two disagree.
pub fn decode_bytes(bytes: &[u8], hint_extension: Option<&str>) -> Result<Audio, AudioError> {
    if bytes.is_empty() {
        return Err(AudioError::Empty);
    }
    if is_riff_wave(bytes) {
        let patched;
        let mut bytes = bytes;
        let mut layout = wav_layout(bytes);
        if let Some(found) = &layout {
            check_wav_layout(found, bytes.len())?;
            if found.length_unknown() {
                patched = with_data_length(bytes, found);
                bytes = &patched;
                layout = wav_layout(bytes);
            }
        }
        return match decode_wav_hound(bytes, layout.as_ref()) {
            Ok(audio) => Ok(audio),
            Err(HoundFailure::Final(e)) => Err(e),
            // hound refuses 64-bit floats, which symphonia (absent in WebAssembly) would read.
            Err(HoundFailure::Declined(_)) if layout.as_ref().is_some_and(is_float64) => {
                decode_float64(bytes, layout.as_ref().expect("checked above"))
            }
            // hound is strict; symphonia reads some headers and codecs it refuses.
            Err(HoundFailure::Declined(reason)) => decode_with_symphonia(bytes, Some("wav"))
                .map_err(|e| match e {
                    AudioError::NotAudio => AudioError::Malformed(reason),
                    #[cfg(target_arch = "wasm32")]
                    AudioError::Unsupported(_) => AudioError::Unsupported(format!(
                        "{} WAV is decoded natively only, not in WebAssembly",
                        layout.as_ref().map_or("this", WavLayout::encoding)
                    )),
                    other => other,
                }),
        };
    }
    decode_with_symphonia(bytes, hint_extension)
}

fn is_riff_wave(bytes: &[u8]) -> bool {
    bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WAVE"
}

/// What the RIFF chunks of a WAV declare, read without trusting any of it.
struct WavLayout {
    /// The fmt chunk's format tag (1 PCM, 3 IEEE float, 6 A-law, 7 mu-law, 0xFFFE extensible).
    format_tag: u16,
    channels: u16,
    sample_rate: u32,
    block_align: u16,
    bits_per_sample: u16,
    /// Offset of the first data byte and the data length the header declares, if there is a
    /// `data` chunk.
    data: Option<(usize, u32)>,
}

impl WavLayout {
    /// The sample encoding, as people name it.
    #[cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]
    fn encoding(&self) -> &'static str {
        match self.format_tag {
            1 => "integer PCM",
            3 => "IEEE float",
            6 => "A-law",
            7 => "mu-law",
            _ => "this encoding of",
        }
    }

    /// Writers that stream to a pipe cannot seek back, and leave the length 0 or 0xFFFFFFFF.
    fn length_unknown(&self) -> bool {
        matches!(self.data, Some((_, 0)) | Some((_, u32::MAX)))
    }
}

/// Walks the RIFF chunks up to `data`, so that broken headers get their own error instead of
/// hound's generic message, and a lying length is caught before anything is allocated.
fn wav_layout(bytes: &[u8]) -> Option<WavLayout> {
    let mut pos = 12usize;
    let mut layout: Option<WavLayout> = None;
    while pos.checked_add(8)? <= bytes.len() {
        let id = &bytes[pos..pos + 4];
        let size = u32::from_le_bytes(bytes[pos + 4..pos + 8].try_into().ok()?);
        let body = pos + 8;
        if id == b"fmt " {
            let field = bytes.get(body..body.checked_add(14)?)?;
            let bits = bytes
                .get(body + 14..body + 16)
                .map_or(0, |b| u16::from_le_bytes([b[0], b[1]]));
            let mut format_tag = u16::from_le_bytes([field[0], field[1]]);
            // WAVE_FORMAT_EXTENSIBLE: the sub-format GUID starts with the real tag.
            if format_tag == 0xFFFE && size >= 40 {
                if let Some(sub) = bytes.get(body + 24..body + 26) {
                    format_tag = u16::from_le_bytes([sub[0], sub[1]]);
                }
            }
            layout = Some(WavLayout {
                format_tag,
                channels: u16::from_le_bytes([field[2], field[3]]),
                sample_rate: u32::from_le_bytes([field[4], field[5], field[6], field[7]]),
                block_align: u16::from_le_bytes([field[12], field[13]]),
                bits_per_sample: bits,
                data: None,
            });
        } else if id == b"data" {
            let mut found = layout?;
            found.data = Some((body, size));
            return Some(found);
        }
        // Chunks are padded to an even size.
        pos = body
            .checked_add(size as usize)?
            .checked_add(size as usize & 1)?;
    }
    layout
}

fn check_wav_layout(layout: &WavLayout, file_len: usize) -> Result<(), AudioError> {
    if layout.channels == 0 {
        return Err(AudioError::ZeroChannels);
    }
    if layout.sample_rate == 0 {
        return Err(AudioError::ZeroSampleRate);
    }
    let (Some((offset, declared)), false, true) =
        (layout.data, layout.length_unknown(), layout.block_align > 0)
    else {
        return Ok(());
    };
    let block = u64::from(layout.block_align);
    let declared_frames = u64::from(declared) / block;
    check_length(declared_frames, layout.sample_rate)?;
    let available = file_len.saturating_sub(offset) as u64;
    if available < u64::from(declared) {
        return Err(AudioError::Truncated {
            declared_frames,
            readable_frames: available / block,
        });
    }
    Ok(())
}

/// A copy of the file whose data chunk length is what the file actually holds.
fn with_data_length(bytes: &[u8], layout: &WavLayout) -> Vec<u8> {
    let mut out = bytes.to_vec();
    if let Some((offset, _)) = layout.data {
        let block = usize::from(layout.block_align.max(1));
        let len = (bytes.len().saturating_sub(offset) / block * block).min(u32::MAX as usize - 64);
        out.truncate(offset + len);
        let len32 = len as u32;
        out[offset - 4..offset].copy_from_slice(&len32.to_le_bytes());
        let riff = (out.len() - 8).min(u32::MAX as usize) as u32;
        out[4..8].copy_from_slice(&riff.to_le_bytes());
    }
    out
}

enum HoundFailure {
    /// hound does not handle this file; another decoder may.
    Declined(String),
    /// A definite answer: no other decoder would do better.
    Final(AudioError),
}

/// hound validates the header (format tag, sizes, bit depths); the samples are then converted
/// in one pass over the data chunk, because hound's per-sample reader costs about 50 ns a
/// sample and, for padded containers, reads the valid bits from the wrong end.
fn decode_wav_hound(bytes: &[u8], layout: Option<&WavLayout>) -> Result<Audio, HoundFailure> {
    let reader = match hound::WavReader::new(Cursor::new(bytes)) {
        Ok(r) => r,
        Err(hound::Error::Unsupported) => {
            return Err(HoundFailure::Declined(
                "WAV encoding not handled by hound".into(),
            ))
        }
        Err(e) => return Err(HoundFailure::Declined(e.to_string())),
    };
    let spec = reader.spec();
    check_length(u64::from(reader.duration()), spec.sample_rate).map_err(HoundFailure::Final)?;
    let Some(layout) = layout else {
        return Err(HoundFailure::Declined(
            "no data chunk after the fmt chunk".into(),
        ));
    };
    let format = PackedFormat::of(layout, spec).ok_or_else(|| {
        HoundFailure::Declined(format!(
            "{}-bit {:?} samples in {}-byte frames",
            spec.bits_per_sample, spec.sample_format, layout.block_align
        ))
    })?;
    let (offset, len) = layout.data.unwrap_or((0, 0));
    // check_wav_layout has made sure the declared data is present.
    let data = bytes
        .get(offset..offset.saturating_add(len as usize))
        .ok_or(HoundFailure::Final(AudioError::Malformed(
            "data chunk outside the file".into(),
        )))?;
    Ok(Audio {
        samples: format.convert(data).map_err(HoundFailure::Final)?,
        sample_rate: spec.sample_rate,
    })
}

/// IEEE float samples of 8 bytes each.
fn is_float64(layout: &WavLayout) -> bool {
    layout.format_tag == 3
        && layout.bits_per_sample == 64
        && layout.channels > 0
        && usize::from(layout.block_align) == 8 * usize::from(layout.channels)
}

/// 64-bit float samples, converted to f32 and mixed like every other WAV (symphonia, the
/// native decoder before this path existed, is the unit test's reference).
fn decode_float64(bytes: &[u8], layout: &WavLayout) -> Result<Audio, AudioError> {
    let Some((offset, len)) = layout.data else {
        return Err(AudioError::Malformed(
            "no data chunk after the fmt chunk".into(),
        ));
    };
    let frames = u64::from(len) / u64::from(layout.block_align);
    check_length(frames, layout.sample_rate)?;
    let data = bytes
        .get(offset..offset.saturating_add(len as usize))
        .ok_or(AudioError::Malformed("data chunk outside the file".into()))?;
    let format = PackedFormat {
        channels: usize::from(layout.channels),
        container: 8,
        float: true,
    };
    Ok(Audio {
        samples: format.convert(data)?,
        sample_rate: layout.sample_rate,
    })
}

/// How samples sit in the data chunk: little-endian, `container` bytes each, interleaved.
struct PackedFormat {
    channels: usize,
    container: usize,
    float: bool,
}

impl PackedFormat {
    fn of(layout: &WavLayout, spec: hound::WavSpec) -> Option<Self> {
        let channels = usize::from(spec.channels);
        if channels == 0 || usize::from(layout.block_align) % channels != 0 {
            return None;
        }
        let container = usize::from(layout.block_align) / channels;
        let float = spec.sample_format == hound::SampleFormat::Float;
        let supported = if float {
            container == 4 && spec.bits_per_sample == 32
        } else {
            (1..=4).contains(&container) && usize::from(spec.bits_per_sample) <= 8 * container
        };
        supported.then_some(Self {
            channels,
            container,
            float,
        })
    }

    /// One sample as f32. Integer samples narrower than their container are left-justified
    /// (the WAVE_FORMAT_EXTENSIBLE rule), so the container is read as a whole and scaled by its
    /// own width; 8-bit samples are unsigned with 128 as zero.
    fn sample(&self, b: &[u8]) -> f32 {
        match (self.float, self.container) {
            (true, 8) => {
                f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32
            }
            (true, _) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            (false, 1) => (f32::from(b[0]) - 128.0) * (1.0 / 128.0),
            (false, 2) => f32::from(i16::from_le_bytes([b[0], b[1]])) * (1.0 / 32_768.0),
            (false, 3) => {
                (i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8) as f32 * (1.0 / 8_388_608.0)
            }
            (false, _) => {
                (f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])) / 2_147_483_648.0) as f32
            }
        }
    }

    fn convert(&self, data: &[u8]) -> Result<Vec<f32>, AudioError> {
        let frame_bytes = self.container * self.channels;
        let mut out = Vec::with_capacity(data.len() / frame_bytes);
        for (frame, bytes) in data.chunks_exact(frame_bytes).enumerate() {
            let mut sum = 0.0f64;
            for (channel, raw) in bytes.chunks_exact(self.container).enumerate() {
                let v = self.sample(raw);
                if !v.is_finite() {
                    return Err(AudioError::NonFinite {
                        frame: frame as u64,
                        channel: channel as u16,
                    });
                }
                sum += f64::from(v);
            }
            out.push((sum / self.channels as f64) as f32);
        }
        Ok(out)
    }
}

fn check_length(frames: u64, sample_rate: u32) -> Result<(), AudioError> {
    if sample_rate == 0 {
        return Err(AudioError::ZeroSampleRate);
    }
    if frames > MAX_SECONDS * u64::from(sample_rate) {
        return Err(AudioError::TooLong {
            seconds: frames as f64 / f64::from(sample_rate),
        });
    }
    Ok(())
}

/// Averages interleaved channels into mono, checking each sample is finite.
#[cfg(not(target_arch = "wasm32"))]
struct Mixer {
    channels: usize,
    channel: usize,
    sum: f64,
    out: Vec<f32>,
}

#[cfg(not(target_arch = "wasm32"))]
impl Mixer {
    fn new(channels: usize, capacity_frames: usize) -> Self {
        Self {
            channels: channels.max(1),
            channel: 0,
            sum: 0.0,
            out: Vec::with_capacity(capacity_frames),
        }
    }

    fn frames(&self) -> u64 {
        self.out.len() as u64
    }

    fn push(&mut self, value: f32) -> Result<(), AudioError> {
        if !value.is_finite() {
            return Err(AudioError::NonFinite {
                frame: self.frames(),
                channel: self.channel as u16,
            });
        }
        self.sum += f64::from(value);
        self.channel += 1;
        if self.channel == self.channels {
            self.out.push((self.sum / self.channels as f64) as f32);
            self.sum = 0.0;
            self.channel = 0;
        }
        Ok(())
    }

    fn finish(self) -> Vec<f32> {
        // A trailing partial frame (fewer samples than channels) is dropped.
        self.out
    }
}

/// In WebAssembly only WAV is decoded here: the browser's `decodeAudioData` handles the rest, and
/// leaving symphonia out keeps the module small.
#[cfg(target_arch = "wasm32")]
fn decode_with_symphonia(
    _bytes: &[u8],
    _hint_extension: Option<&str>,
) -> Result<Audio, AudioError> {
    Err(AudioError::Unsupported(
        "only WAV is decoded in WebAssembly; use the browser's decoder for other formats".into(),
    ))
}

#[cfg(not(target_arch = "wasm32"))]
fn decode_with_symphonia(bytes: &[u8], hint_extension: Option<&str>) -> Result<Audio, AudioError> {
    check_flac_metadata(bytes)?;
    quietly_catching_panics(|| symphonia_decode(bytes, hint_extension)).unwrap_or_else(|why| {
        Err(AudioError::Malformed(format!(
            "the decoder gave up on this stream ({why})"
        )))
    })
}

#[cfg(not(target_arch = "wasm32"))]
thread_local! {
    static CATCHING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f`, turning a panic into `Err(message)` without printing it. symphonia panics on some
/// malformed streams (found by fuzzing: a WAV with a sample rate of 0 behind a few junk bytes
/// makes `TimeBase::new` panic), and a bad file must give an error, not a crash. The panic hook
/// is wrapped once: it stays silent only while this thread is inside `f`, and otherwise hands
/// every panic to the hook that was there before.
#[cfg(not(target_arch = "wasm32"))]
fn quietly_catching_panics<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    static WRAP_HOOK: std::sync::Once = std::sync::Once::new();
    WRAP_HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !CATCHING.with(|c| c.get()) {
                previous(info);
            }
        }));
    });
    let outer = CATCHING.with(|c| c.replace(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    CATCHING.with(|c| c.set(outer));
    result.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "internal error".into())
    })
}

#[cfg(not(target_arch = "wasm32"))]
fn symphonia_decode(bytes: &[u8], hint_extension: Option<&str>) -> Result<Audio, AudioError> {
    let source = MediaSourceStream::new(Box::new(Cursor::new(bytes.to_vec())), Default::default());
    let mut hint = Hint::new();
    if let Some(ext) = hint_extension {
        hint.with_extension(ext);
    }
    let probed = symphonia::default::get_probe()
        .format(
            &hint,
            source,
            &FormatOptions::default(),
            &MetadataOptions::default(),
        )
        .map_err(|e| match e {
            SymphoniaError::Unsupported(_) => AudioError::NotAudio,
            other => AudioError::Malformed(other.to_string()),
        })?;
    let mut format = probed.format;
    let track = format
        .tracks()
        .iter()
        .find(|t| t.codec_params.codec != CODEC_TYPE_NULL)
        .ok_or(AudioError::NotAudio)?;
    let track_id = track.id;
    let params = track.codec_params.clone();
    if params.channels.is_some_and(|c| c.count() == 0) {
        return Err(AudioError::ZeroChannels);
    }
    if let Some(rate) = params.sample_rate {
        check_length(params.n_frames.unwrap_or(0), rate)?;
    }
    // Only FLAC and PCM state an exact length; MP3/Vorbis give estimates.
    let exact_length = params.codec == CODEC_TYPE_FLAC || is_pcm(params.codec);
    let mut decoder = symphonia::default::get_codecs()
        .make(&params, &DecoderOptions::default())
        .map_err(|e| AudioError::Unsupported(e.to_string()))?;

    let mut rate: Option<u32> = params.sample_rate;
    let mut mixer: Option<Mixer> = None;
    let mut buffer: Option<SampleBuffer<f32>> = None;
    let mut skipped_packets = 0usize;
    loop {
        let packet = match format.next_packet() {
            Ok(p) => p,
            Err(SymphoniaError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                break
            }
            Err(SymphoniaError::ResetRequired) => break,
            Err(e) => return Err(AudioError::Malformed(e.to_string())),
        };
        if packet.track_id() != track_id {
            continue;
        }
        let decoded = match decoder.decode(&packet) {
            Ok(d) => d,
            // A damaged packet in a lossy stream costs a few milliseconds, not the file.
            Err(SymphoniaError::DecodeError(_)) => {
                skipped_packets += 1;
                continue;
            }
            Err(SymphoniaError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                break
            }
            Err(e) => return Err(AudioError::Malformed(e.to_string())),
        };
        let spec = *decoded.spec();
        if spec.rate == 0 {
            return Err(AudioError::ZeroSampleRate);
        }
        match rate {
            Some(r) if r != spec.rate => {
                return Err(AudioError::RateChange {
                    from: r,
                    to: spec.rate,
                })
            }
            _ => rate = Some(spec.rate),
        }
        let channels = spec.channels.count();
        if channels == 0 {
            return Err(AudioError::ZeroChannels);
        }
        let mix = mixer.get_or_insert_with(|| Mixer::new(channels, 0));
        if mix.channels != channels {
            return Err(AudioError::Unsupported(
                "the channel count changes mid-stream".into(),
            ));
        }
        let needed = decoded.capacity() as u64;
        let buf = match &mut buffer {
            Some(b) if b.capacity() as u64 >= needed * channels as u64 => b,
            _ => buffer.insert(SampleBuffer::<f32>::new(needed, spec)),
        };
        buf.copy_interleaved_ref(decoded);
        for &value in buf.samples() {
            mix.push(value)?;
        }
        check_length(mix.frames(), spec.rate)?;
    }
    let sample_rate = rate.ok_or_else(|| {
        AudioError::Malformed("no sample rate in the header and no decodable audio".into())
    })?;
    let samples = mixer.map(Mixer::finish).unwrap_or_default();
    if samples.is_empty() && skipped_packets > 0 {
        return Err(AudioError::Malformed(format!(
            "none of {skipped_packets} packets could be decoded"
        )));
    }
    if exact_length {
        if let Some(declared) = params.n_frames {
            if (samples.len() as u64) < declared {
                return Err(AudioError::Truncated {
                    declared_frames: declared,
                    readable_frames: samples.len() as u64,
                });
            }
        }
    }
    Ok(Audio {
        samples,
        sample_rate,
    })
}

/// symphonia's FLAC reader allocates whatever a picture or comment length field claims before
/// reading it: up to 4 GB each, from a file of a few bytes (found by fuzzing). Its probe looks for
/// the `fLaC` marker anywhere in the data, so every marker's metadata chain is checked here, and
/// a claim larger than what its block holds is refused.
#[cfg(not(target_arch = "wasm32"))]
fn check_flac_metadata(bytes: &[u8]) -> Result<(), AudioError> {
    let mut from = 0;
    while let Some(found) = bytes[from..].windows(4).position(|w| w == b"fLaC") {
        let marker = from + found;
        check_flac_blocks(&bytes[marker + 4..])?;
        from = marker + 1;
    }
    Ok(())
}

#[cfg(not(target_arch = "wasm32"))]
fn check_flac_blocks(data: &[u8]) -> Result<(), AudioError> {
    let mut pos = 0usize;
    for block in 0usize.. {
        let Some(header) = data.get(pos..pos + 4) else {
            return Ok(());
        };
        let last = header[0] & 0x80 != 0;
        let kind = header[0] & 0x7f;
        let len =
            usize::from(header[1]) << 16 | usize::from(header[2]) << 8 | usize::from(header[3]);
        let start = pos + 4;
        let body = &data[start.min(data.len())..(start + len).min(data.len())];
        let claims = match kind {
            4 => vorbis_comment_fits(body),
            6 => picture_fits(body),
            _ => Ok(()),
        };
        claims.map_err(|(claim, holds)| {
            AudioError::Malformed(format!(
                "FLAC metadata block {block} claims a {claim}-byte field but holds {holds} bytes"
            ))
        })?;
        if last {
            return Ok(());
        }
        pos = start + len;
    }
    Ok(())
}

/// Walks length-prefixed fields; `Err((claimed, available))` when one claims more than is left.
#[cfg(not(target_arch = "wasm32"))]
struct Fields<'a> {
    data: &'a [u8],
    pos: usize,
}

#[cfg(not(target_arch = "wasm32"))]
impl Fields<'_> {
    fn u32(&mut self, big_endian: bool) -> Option<usize> {
        let b: [u8; 4] = self.data.get(self.pos..self.pos + 4)?.try_into().ok()?;
        self.pos += 4;
        Some(if big_endian {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        } as usize)
    }

    /// Reads a length and skips that many bytes; `Ok(false)` when the data ends first.
    fn skip_field(&mut self, big_endian: bool) -> Result<bool, (usize, usize)> {
        let Some(len) = self.u32(big_endian) else {
            return Ok(false);
        };
        let left = self.data.len() - self.pos;
        if len > left {
            return Err((len, left));
        }
        self.pos += len;
        Ok(true)
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn vorbis_comment_fits(body: &[u8]) -> Result<(), (usize, usize)> {
    let mut f = Fields { data: body, pos: 0 };
    if !f.skip_field(false)? {
        return Ok(());
    }
    let Some(count) = f.u32(false) else {
        return Ok(());
    };
    for _ in 0..count.min(body.len() / 4) {
        if !f.skip_field(false)? {
            return Ok(());
        }
    }
    Ok(())
}

#[cfg(not(target_arch = "wasm32"))]
fn picture_fits(body: &[u8]) -> Result<(), (usize, usize)> {
    let mut f = Fields { data: body, pos: 0 };
    // Picture type, then the media type and the description.
    if f.u32(true).is_none() || !f.skip_field(true)? || !f.skip_field(true)? {
        return Ok(());
    }
    // Width, height, depth, colours, then the image data.
    for _ in 0..4 {
        if f.u32(true).is_none() {
            return Ok(());
        }
    }
    f.skip_field(true).map(|_| ())
}

#[cfg(not(target_arch = "wasm32"))]
fn is_pcm(codec: symphonia::core::codecs::CodecType) -> bool {
    use symphonia::core::codecs::*;
    [
        CODEC_TYPE_PCM_S8,
        CODEC_TYPE_PCM_U8,
        CODEC_TYPE_PCM_S16LE,
        CODEC_TYPE_PCM_S24LE,
        CODEC_TYPE_PCM_S32LE,
        CODEC_TYPE_PCM_F32LE,
        CODEC_TYPE_PCM_F64LE,
        CODEC_TYPE_PCM_S16BE,
        CODEC_TYPE_PCM_S24BE,
        CODEC_TYPE_PCM_S32BE,
        CODEC_TYPE_PCM_F32BE,
        CODEC_TYPE_PCM_F64BE,
        CODEC_TYPE_PCM_ALAW,
        CODEC_TYPE_PCM_MULAW,
    ]
    .contains(&codec)
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    /// A WAV of 64-bit float stereo samples (hound cannot write these).
    fn float64_wav(frames: &[[f64; 2]], rate: u32) -> Vec<u8> {
        let data: Vec<u8> = frames
            .iter()
            .flat_map(|f| f.iter().flat_map(|v| v.to_le_bytes()))
            .collect();
        let mut b = Vec::new();
        b.extend_from_slice(b"RIFF");
        b.extend_from_slice(&(36 + data.len() as u32).to_le_bytes());
        b.extend_from_slice(b"WAVEfmt ");
        b.extend_from_slice(&16u32.to_le_bytes());
        for v in [3u16, 2] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&rate.to_le_bytes());
        b.extend_from_slice(&(rate * 16).to_le_bytes());
        for v in [16u16, 64] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(b"data");
        b.extend_from_slice(&(data.len() as u32).to_le_bytes());
        b.extend_from_slice(&data);
        b
    }

    #[test]
    fn float64_samples_decode_exactly_as_symphonia_decodes_them() {
        let frames: Vec<[f64; 2]> = (0..4000)
            .map(|i| {
                let t = f64::from(i) / 8000.0;
                [
                    0.6 * (2.0 * std::f64::consts::PI * 440.0 * t).sin(),
                    0.3 * (2.0 * std::f64::consts::PI * 97.0 * t).cos(),
                ]
            })
            .collect();
        let bytes = float64_wav(&frames, 8000);
        let layout = wav_layout(&bytes).expect("layout");
        assert!(is_float64(&layout));
        let ours = decode_bytes(&bytes, Some("wav")).expect("decodes");
        let reference = decode_with_symphonia(&bytes, Some("wav")).expect("symphonia decodes");
        assert_eq!(ours.sample_rate, reference.sample_rate);
        assert_eq!(ours.samples, reference.samples);
    }

    #[test]
    fn non_finite_float64_samples_are_named() {
        let mut frames = vec![[0.0f64; 2]; 10];
        frames[7][1] = f64::NAN;
        let err = decode_bytes(&float64_wav(&frames, 8000), Some("wav")).unwrap_err();
        assert!(matches!(
            err,
            AudioError::NonFinite {
                frame: 7,
                channel: 1
            }
        ));
    }
}
