//! Avatar weights for JavaScript: the page turns each face's shape into visemes, ARKit blend
//! shapes and VRM expressions with the same Rust code as `lipsync synth --format visemes`.

use wasm_bindgen::prelude::*;

use crate::face::avatar::{AvatarRig, AVATAR_WEIGHTS, BLENDSHAPES, VISEMES, VRM_EXPRESSIONS};
use crate::face::{FaceShape, SHAPE_DIMS};
use crate::model::from_bytes;
use crate::output::avatar_rig;

/// A model's avatar rig (its neutral face and ranges); the model itself is not kept.
#[wasm_bindgen]
pub struct AvatarMapper {
    rig: AvatarRig,
}

/// The weight names in the order of [`AvatarMapper::weights`]: the 15 visemes, the ARKit blend
/// shapes, then the VRM expressions.
#[wasm_bindgen(js_name = avatarNames)]
pub fn avatar_names() -> Vec<String> {
    VISEMES
        .iter()
        .chain(&BLENDSHAPES)
        .chain(&VRM_EXPRESSIONS)
        .map(|s| (*s).to_string())
        .collect()
}

/// Numbers per face in [`AvatarMapper::weights`].
#[wasm_bindgen(js_name = avatarWeightCount)]
pub fn avatar_weight_count() -> usize {
    AVATAR_WEIGHTS
}

#[wasm_bindgen]
impl AvatarMapper {
    /// Parses a model file and keeps its avatar rig; errors say what is wrong with the model.
    #[wasm_bindgen(constructor)]
    pub fn new(model_bytes: &[u8]) -> Result<AvatarMapper, JsError> {
        let model = from_bytes(model_bytes).map_err(|e| JsError::new(&e.to_string()))?;
        Ok(AvatarMapper {
            rig: avatar_rig(&model),
        })
    }

    /// Weights of consecutive shapes (54 numbers each, as in a face record): for each shape,
    /// [`avatar_weight_count`] numbers in [`avatar_names`] order. `silent` has one flag per
    /// shape (1: the decoder heard silence, see `AvatarRig::face_weights`), or is empty.
    pub fn weights(&self, shapes: &[f32], silent: &[u8]) -> Result<Vec<f32>, JsError> {
        let count = shapes.len() / SHAPE_DIMS;
        if shapes.len() % SHAPE_DIMS != 0 || !(silent.is_empty() || silent.len() == count) {
            return Err(JsError::new(&format!(
                "AvatarMapper.weights: {} numbers are not whole shapes of {SHAPE_DIMS}, or {} \
                 silence flags do not match them",
                shapes.len(),
                silent.len()
            )));
        }
        Ok(weights_of_shapes(&self.rig, shapes, silent))
    }
}

/// The flat weights of consecutive shapes (the core of [`AvatarMapper::weights`]).
pub fn weights_of_shapes(rig: &AvatarRig, shapes: &[f32], silent: &[u8]) -> Vec<f32> {
    let mut out = Vec::with_capacity(shapes.len() / SHAPE_DIMS * AVATAR_WEIGHTS);
    let mut shape = FaceShape::default();
    for (i, xy) in shapes.chunks_exact(SHAPE_DIMS).enumerate() {
        shape.xy.copy_from_slice(xy);
        let quiet = silent.get(i).is_some_and(|&s| s != 0);
        out.extend_from_slice(&rig.face_weights(&shape, quiet).to_flat());
    }
    out
}
