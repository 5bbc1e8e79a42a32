//! The avatar case shared by the native and the wasm test: the weights of the default model's
//! silence shape, states and sequence frames, through the wasm layer's own function.

use lipsync_hmm::face::FaceShape;
use lipsync_hmm::model::from_bytes;
use lipsync_hmm::output::avatar_rig;
use lipsync_hmm::wasm::avatar::weights_of_shapes;

pub const MODEL: &[u8] = include_bytes!("../../models/default.lsm");

/// The shapes of the case: silence, every state, every sequence frame.
pub fn shapes() -> Vec<FaceShape> {
    let model = from_bytes(MODEL).expect("default model parses");
    std::iter::once(model.silence_shape)
        .chain(model.states.iter().copied())
        .chain(model.sequences.iter().flatten().copied())
        .collect()
}

/// The flat avatar weights of [`shapes`] under the default model's rig, each shape once as
/// speech and once as a face the decoder heard as silence.
pub fn avatar_values() -> Vec<f32> {
    let model = from_bytes(MODEL).expect("default model parses");
    let flat: Vec<f32> = shapes().iter().flat_map(|s| s.xy).collect();
    let count = flat.len() / lipsync_hmm::face::SHAPE_DIMS;
    let rig = avatar_rig(&model);
    let mut out = weights_of_shapes(&rig, &flat, &[]);
    out.extend(weights_of_shapes(&rig, &flat, &vec![1; count]));
    out
}
