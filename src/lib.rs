//! lipsync-hmm: voice-driven lip sync after Huang et al., "Real-time Lip Synchronization Based on
//! Hidden Markov Models".
//!
//! The modules follow the pipeline, in order:
//! audio in ([`audio`]) -> acoustic features ([`features`]) -> vector quantisation ([`quantise`])
//! -> discrete HMMs ([`hmm`]) -> training from a corpus ([`corpus`], [`training`]) -> decoding,
//! real-time and offline ([`decoding`]) -> smoothing ([`smoothing`]) -> refinement from context ([`refine`], beyond the paper) -> face shapes ([`face`]),
//! stored in the model file ([`model`]); results are written by [`output`] and scored by
//! [`eval`]. The bindings sit on top: the command line ([`cli`], native only) and the
//! WebAssembly adapter ([`wasm`]). [`kernels`] holds the numeric kernels the stages share.

pub mod audio;
pub mod corpus;
pub mod decoding;
pub mod eval;
pub mod face;
pub mod features;
pub mod hmm;
pub mod kernels;
pub mod model;
pub mod output;
pub mod quantise;
pub mod refine;
pub mod smoothing;
pub mod training;
pub mod wasm;

#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
