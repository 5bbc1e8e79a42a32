//! Decoding audio files (WAV, MP3, OGG Vorbis, FLAC) to mono f32 samples.
//!
//! WAV goes through `hound` first (integer PCM of 8 to 32 bits and 32-bit float), because it is
//! fast and strict about the header. Anything `hound` declines (64-bit float, odd headers) and
//! every other container goes through `symphonia`.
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
        if let Some(fmt) = wav_fmt_fields(bytes) {
            if fmt.channels == 0 {
                return Err(AudioError::ZeroChannels);
            }
            if fmt.sample_rate == 0 {
                return Err(AudioError::ZeroSampleRate);
            }
        }
        return match decode_wav_hound(bytes) {
            Ok(audio) => Ok(audio),
            Err(HoundFailure::Final(e)) => Err(e),
            // hound is strict; symphonia reads some headers and codecs it refuses.
            Err(HoundFailure::Declined(reason)) => decode_with_symphonia(bytes, Some("wav"))
                .map_err(|e| match e {
                    AudioError::NotAudio => AudioError::Malformed(reason),
                    other => other,
                }),
        };
    }
    decode_with_symphonia(bytes, hint_extension)
}

fn is_riff_wave(bytes: &[u8]) -> bool {
    bytes.len() >= 12 && &bytes[0..4] == b"RIFF" && &bytes[8..12] == b"WAVE"
}

struct WavFmt {
    channels: u16,
    sample_rate: u32,
}

/// Finds the `fmt ` chunk, so that zero channels and a zero rate get their own error instead
/// of hound's generic header message.
fn wav_fmt_fields(bytes: &[u8]) -> Option<WavFmt> {
    let mut pos = 12usize;
    while pos.checked_add(8)? <= bytes.len() {
        let id = &bytes[pos..pos + 4];
        let size = u32::from_le_bytes(bytes[pos + 4..pos + 8].try_into().ok()?) as usize;
        let body = pos + 8;
        if id == b"fmt " {
            let field = bytes.get(body..body.checked_add(8)?)?;
            return Some(WavFmt {
                channels: u16::from_le_bytes([field[2], field[3]]),
                sample_rate: u32::from_le_bytes([field[4], field[5], field[6], field[7]]),
            });
        }
        // Chunks are padded to an even size.
        pos = body.checked_add(size)?.checked_add(size & 1)?;
    }
    None
}

enum HoundFailure {
    /// hound does not handle this file; another decoder may.
    Declined(String),
    /// A definite answer: no other decoder would do better.
    Final(AudioError),
}

fn decode_wav_hound(bytes: &[u8]) -> Result<Audio, HoundFailure> {
    let mut reader = match hound::WavReader::new(Cursor::new(bytes)) {
        Ok(r) => r,
        Err(hound::Error::Unsupported) => {
            return Err(HoundFailure::Declined(
                "WAV encoding not handled by hound".into(),
            ))
        }
        Err(e) => return Err(HoundFailure::Declined(e.to_string())),
    };
    let spec = reader.spec();
    let channels = usize::from(spec.channels);
    let declared_frames = u64::from(reader.duration());
    check_length(declared_frames, spec.sample_rate).map_err(HoundFailure::Final)?;
    // Never trust the header for the allocation: the file size bounds what can be read.
    let bytes_per_frame = (usize::from(spec.bits_per_sample).div_ceil(8) * channels).max(1);
    let capacity = (declared_frames as usize).min(bytes.len() / bytes_per_frame);
    let mut mixer = Mixer::new(channels, capacity);

    match spec.sample_format {
        hound::SampleFormat::Float => {
            if spec.bits_per_sample != 32 {
                return Err(HoundFailure::Declined(format!(
                    "{}-bit float WAV",
                    spec.bits_per_sample
                )));
            }
            for sample in reader.samples::<f32>() {
                let value = sample.map_err(|e| hound_read_error(e, declared_frames, &mixer))?;
                mixer.push(value).map_err(HoundFailure::Final)?;
            }
        }
        hound::SampleFormat::Int => {
            let bits = u32::from(spec.bits_per_sample);
            if !(8..=32).contains(&bits) {
                return Err(HoundFailure::Declined(format!("{bits}-bit integer WAV")));
            }
            let scale = 1.0 / (1u64 << (bits - 1)) as f64;
            for sample in reader.samples::<i32>() {
                let value = sample.map_err(|e| hound_read_error(e, declared_frames, &mixer))?;
                mixer
                    .push((f64::from(value) * scale) as f32)
                    .map_err(HoundFailure::Final)?;
            }
        }
    }
    Ok(Audio {
        samples: mixer.finish(),
        sample_rate: spec.sample_rate,
    })
}

fn hound_read_error(e: hound::Error, declared_frames: u64, mixer: &Mixer) -> HoundFailure {
    match e {
        hound::Error::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            HoundFailure::Final(AudioError::Truncated {
                declared_frames,
                readable_frames: mixer.frames(),
            })
        }
        other => HoundFailure::Final(AudioError::Malformed(other.to_string())),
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
struct Mixer {
    channels: usize,
    channel: usize,
    sum: f64,
    out: Vec<f32>,
}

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
