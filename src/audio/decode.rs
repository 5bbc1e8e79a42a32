//! Decoding audio files (WAV, MP3, OGG, FLAC) to mono f32 samples.
