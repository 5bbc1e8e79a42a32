//! Streaming RMS level of every 10 ms of input.
